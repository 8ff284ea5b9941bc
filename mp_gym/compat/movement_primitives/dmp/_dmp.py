"""``movement_primitives.dmp._dmp``."""

from mp_gym.policies._base import DMP_STEP_FUNCTIONS
from mp_gym.policies._dmp import DMP, dmp_transformation_system
from mp_gym.policies._imitation import ridge_regression

DEFAULT_DMP_STEP_FUNCTION = "rk4"

__all__ = [
    "DEFAULT_DMP_STEP_FUNCTION",
    "DMP",
    "DMP_STEP_FUNCTIONS",
    "dmp_transformation_system",
    "ridge_regression",
]
