"""``movement_primitives.dmp._coupling_terms``: every coupling term of the peer's module."""

from mp_gym.policies import _coupling, _dual_coupling
from mp_gym.policies._coupling import *  # noqa: F403 - the peer's names, listed in _coupling
from mp_gym.policies._dual_coupling import *  # noqa: F403 - likewise

#: The peer's guard against division by zero (mp_gym's kernels guard the same cases).
EPSILON = 1e-10

__all__ = ["EPSILON", *_coupling.__all__, *_dual_coupling.__all__]
