"""``movement_primitives.dmp._dual_cartesian_dmp``."""

from mp_gym.policies._dual_cartesian_dmp import DualCartesianDMP
from mp_gym.policies._pose_dmp import CARTESIAN_STEP_FUNCTIONS

#: The step-function names a DualCartesianDMP accepts (every one runs compiled code).
DUAL_CARTESIAN_DMP_STEP_FUNCTIONS = CARTESIAN_STEP_FUNCTIONS

__all__ = ["DUAL_CARTESIAN_DMP_STEP_FUNCTIONS", "DualCartesianDMP"]
