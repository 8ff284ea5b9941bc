"""``movement_primitives.base``: the base class of point-to-point movements."""

from mp_gym.policies._base import PointToPointMovement

__all__ = ["PointToPointMovement"]
