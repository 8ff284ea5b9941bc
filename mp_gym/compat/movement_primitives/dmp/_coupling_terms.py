"""``movement_primitives.dmp._coupling_terms``."""

from mp_gym.policies._coupling import (
    CouplingTermObstacleAvoidance2D,
    CouplingTermObstacleAvoidance3D,
    CouplingTermPos1DToPos1D,
    CouplingTermPos3DToPos3D,
    obstacle_avoidance_acceleration_2d,
    obstacle_avoidance_acceleration_3d,
)
from mp_gym.policies._dual_coupling import (
    CouplingTermDualCartesianDistance,
    CouplingTermDualCartesianPose,
    CouplingTermDualCartesianTrajectory,
)

#: The peer's guard against division by zero (mp_gym's kernels guard the same cases).
EPSILON = 1e-10

__all__ = [
    "EPSILON",
    "CouplingTermDualCartesianDistance",
    "CouplingTermDualCartesianPose",
    "CouplingTermDualCartesianTrajectory",
    "CouplingTermObstacleAvoidance2D",
    "CouplingTermObstacleAvoidance3D",
    "CouplingTermPos1DToPos1D",
    "CouplingTermPos3DToPos3D",
    "obstacle_avoidance_acceleration_2d",
    "obstacle_avoidance_acceleration_3d",
]
