"""``movement_primitives.dmp._cartesian_dmp``."""

from mp_gym.policies._cartesian_dmp import CartesianDMP, dmp_quaternion_imitation
from mp_gym.policies._pose_dmp import CARTESIAN_STEP_FUNCTIONS as CARTESIAN_DMP_STEP_FUNCTIONS

__all__ = ["CARTESIAN_DMP_STEP_FUNCTIONS", "CartesianDMP", "dmp_quaternion_imitation"]
