"""``movement_primitives.dmp._state_following_dmp``."""

from mp_gym.policies._state_following_dmp import StateFollowingDMP, StateFollowingForcingTerm

__all__ = ["StateFollowingDMP", "StateFollowingForcingTerm"]
