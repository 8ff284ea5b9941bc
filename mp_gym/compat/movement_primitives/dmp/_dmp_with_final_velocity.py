"""``movement_primitives.dmp._dmp_with_final_velocity``."""

from mp_gym.policies._dmp_with_final_velocity import DMPWithFinalVelocity

__all__ = ["DMPWithFinalVelocity"]
