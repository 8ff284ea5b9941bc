"""``movement_primitives.dmp``: the dynamical movement primitives and coupling terms.

The private sub-modules of the peer (``_dmp``, ``_cartesian_dmp``, ...) exist too, for the
code that imports from them.
"""

from mp_gym.compat.movement_primitives.dmp import _coupling_terms
from mp_gym.compat.movement_primitives.dmp._base import DMPBase, WeightParametersMixin
from mp_gym.compat.movement_primitives.dmp._canonical_system import canonical_system_alpha, phase
from mp_gym.compat.movement_primitives.dmp._cartesian_dmp import CartesianDMP
from mp_gym.compat.movement_primitives.dmp._coupling_terms import *  # noqa: F403 - see __all__
from mp_gym.compat.movement_primitives.dmp._dmp import DMP, dmp_transformation_system
from mp_gym.compat.movement_primitives.dmp._dmp_with_final_velocity import DMPWithFinalVelocity
from mp_gym.compat.movement_primitives.dmp._dual_cartesian_dmp import DualCartesianDMP
from mp_gym.compat.movement_primitives.dmp._state_following_dmp import StateFollowingDMP

__all__ = [
    "DMP",
    "CartesianDMP",
    "DMPBase",
    "DMPWithFinalVelocity",
    "DualCartesianDMP",
    "StateFollowingDMP",
    "WeightParametersMixin",
    "canonical_system_alpha",
    "dmp_transformation_system",
    "phase",
    # every coupling term (the peer's package exports them all, without EPSILON)
    *(name for name in _coupling_terms.__all__ if name != "EPSILON"),
]
