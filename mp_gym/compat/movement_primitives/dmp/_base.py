"""``movement_primitives.dmp._base``: the abstract bases of the DMP family.

mp_gym's DMP classes do not share one concrete base, so ``DMPBase`` is an abstract class
with every DMP class registered as a virtual subclass (``isinstance`` works), and
``WeightParametersMixin`` is mp_gym's weight mixin.
"""

import abc

from mp_gym.policies._base import WeightsMixin as WeightParametersMixin
from mp_gym.policies._cartesian_dmp import CartesianDMP
from mp_gym.policies._dmp import DMP
from mp_gym.policies._dmp_with_final_velocity import DMPWithFinalVelocity
from mp_gym.policies._dual_cartesian_dmp import DualCartesianDMP
from mp_gym.policies._state_following_dmp import StateFollowingDMP

__all__ = ["DMPBase", "WeightParametersMixin"]


class DMPBase(abc.ABC):  # noqa: B024 (a marker: the registered classes implement it)
    """Virtual base of every DMP class (``isinstance(dmp, DMPBase)``)."""


for _cls in (DMP, DMPWithFinalVelocity, CartesianDMP, DualCartesianDMP, StateFollowingDMP):
    DMPBase.register(_cls)
