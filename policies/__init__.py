"""Movement primitives as parametric policies.

The API matches the ``movement_primitives`` library (0.9.1) so its users can switch by changing
imports; see ``docs/compatibility.md`` for the deliberate differences. This package imports
only numpy, scipy and pytransform3d (never mujoco, gymnasium, torch or cma).
"""

from mp_gym.policies._base import DMP_STEP_FUNCTIONS
from mp_gym.policies._canonical_system import canonical_system_alpha, phase
from mp_gym.policies._cartesian_dmp import CartesianDMP, dmp_quaternion_imitation
from mp_gym.policies._compat_utils import check_1d_array_length, ensure_1d_array
from mp_gym.policies._contextual_promp import ContextualProMP
from mp_gym.policies._coupling import (
    CouplingTermObstacleAvoidance2D,
    CouplingTermObstacleAvoidance3D,
    CouplingTermPos1DToPos1D,
    CouplingTermPos3DToPos3D,
    obstacle_avoidance_acceleration_2d,
    obstacle_avoidance_acceleration_3d,
)
from mp_gym.policies._data import generate_1d_trajectory_distribution
from mp_gym.policies._demo_preprocessing import (
    align_demonstrations,
    make_quaternions_continuous,
    resample_poses,
    smooth_poses,
    trim_still_segments,
)
from mp_gym.policies._dmp import DMP, dmp_transformation_system
from mp_gym.policies._dmp_family import quintic_goal_coefficients
from mp_gym.policies._dmp_with_final_velocity import DMPWithFinalVelocity
from mp_gym.policies._dual_cartesian_dmp import DualCartesianDMP
from mp_gym.policies._dual_coupling import (
    CouplingTermDualCartesianDistance,
    CouplingTermDualCartesianPose,
    CouplingTermDualCartesianTrajectory,
)
from mp_gym.policies._forcing_term import ForcingTerm
from mp_gym.policies._gmm import GaussianMixture
from mp_gym.policies._imitation import ridge_regression
from mp_gym.policies._minimum_jerk import (
    MinimumJerkTrajectory,
    generate_minimum_jerk,
    replanned_minimum_jerk,
)
from mp_gym.policies._parameters import PARAMETER_PARTS, ParameterSpace, PrimitiveConfig
from mp_gym.policies._persistence import Persistent, from_dict, register_persistent
from mp_gym.policies._persistence_files import (
    read_json,
    read_pickle,
    read_yaml,
    write_json,
    write_pickle,
    write_yaml,
)
from mp_gym.policies._pose import (
    angular_velocities,
    minimum_jerk_pose_trajectory,
    object_frame_grasp_trajectories,
    panel_grasp_poses,
    panel_rotation_demo,
    poses_to_transforms,
    relative_pose,
    transforms_to_poses,
)
from mp_gym.policies._pose_dmp import CARTESIAN_STEP_FUNCTIONS
from mp_gym.policies._potential_field import plot_potential_field_2d, potential_field_2d
from mp_gym.policies._prodmp import ProDMP
from mp_gym.policies._promp import ProMP
from mp_gym.policies._promp_tools import blend_promps, via_points
from mp_gym.policies._spring_damper import SpringDamper, SpringDamperOrientation
from mp_gym.policies._state_following_dmp import StateFollowingDMP, StateFollowingForcingTerm
from mp_gym.policies._state_space import StateDistribution, propagate_weight_distribution
from mp_gym.policies._time_grid import time_grid

__all__ = [
    "CARTESIAN_STEP_FUNCTIONS",
    "DMP",
    "DMP_STEP_FUNCTIONS",
    "PARAMETER_PARTS",
    "CartesianDMP",
    "ContextualProMP",
    "CouplingTermDualCartesianDistance",
    "CouplingTermDualCartesianPose",
    "CouplingTermDualCartesianTrajectory",
    "CouplingTermObstacleAvoidance2D",
    "CouplingTermObstacleAvoidance3D",
    "CouplingTermPos1DToPos1D",
    "CouplingTermPos3DToPos3D",
    "DMPWithFinalVelocity",
    "DualCartesianDMP",
    "ForcingTerm",
    "GaussianMixture",
    "MinimumJerkTrajectory",
    "ParameterSpace",
    "Persistent",
    "PrimitiveConfig",
    "ProDMP",
    "ProMP",
    "SpringDamper",
    "SpringDamperOrientation",
    "StateDistribution",
    "StateFollowingDMP",
    "StateFollowingForcingTerm",
    "align_demonstrations",
    "angular_velocities",
    "blend_promps",
    "canonical_system_alpha",
    "check_1d_array_length",
    "dmp_quaternion_imitation",
    "dmp_transformation_system",
    "ensure_1d_array",
    "from_dict",
    "generate_1d_trajectory_distribution",
    "generate_minimum_jerk",
    "make_quaternions_continuous",
    "minimum_jerk_pose_trajectory",
    "object_frame_grasp_trajectories",
    "obstacle_avoidance_acceleration_2d",
    "obstacle_avoidance_acceleration_3d",
    "panel_grasp_poses",
    "panel_rotation_demo",
    "phase",
    "plot_potential_field_2d",
    "poses_to_transforms",
    "potential_field_2d",
    "propagate_weight_distribution",
    "quintic_goal_coefficients",
    "read_json",
    "read_pickle",
    "read_yaml",
    "register_persistent",
    "relative_pose",
    "replanned_minimum_jerk",
    "resample_poses",
    "ridge_regression",
    "smooth_poses",
    "time_grid",
    "transforms_to_poses",
    "trim_still_segments",
    "via_points",
    "write_json",
    "write_pickle",
    "write_yaml",
]
