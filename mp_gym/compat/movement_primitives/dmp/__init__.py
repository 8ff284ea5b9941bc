"""``movement_primitives.dmp``: the dynamical movement primitives and coupling terms.

The private sub-modules of the peer (``_dmp``, ``_cartesian_dmp``, ...) exist too, for the
code that imports from them.
"""

from mp_gym.compat.movement_primitives.dmp._base import DMPBase, WeightParametersMixin
from mp_gym.compat.movement_primitives.dmp._canonical_system import canonical_system_alpha, phase
from mp_gym.compat.movement_primitives.dmp._cartesian_dmp import CartesianDMP
from mp_gym.compat.movement_primitives.dmp._coupling_terms import (
    CouplingTermDualCartesianDistance,
    CouplingTermDualCartesianPose,
    CouplingTermDualCartesianTrajectory,
    CouplingTermObstacleAvoidance2D,
    CouplingTermObstacleAvoidance3D,
    CouplingTermPos1DToPos1D,
    CouplingTermPos3DToPos3D,
    obstacle_avoidance_acceleration_2d,
    obstacle_avoidance_acceleration_3d,
)
from mp_gym.compat.movement_primitives.dmp._dmp import DMP, dmp_transformation_system
from mp_gym.compat.movement_primitives.dmp._dmp_with_final_velocity import DMPWithFinalVelocity
from mp_gym.compat.movement_primitives.dmp._dual_cartesian_dmp import DualCartesianDMP
from mp_gym.compat.movement_primitives.dmp._state_following_dmp import StateFollowingDMP

__all__ = [
    "DMP",
    "CartesianDMP",
    "CouplingTermDualCartesianDistance",
    "CouplingTermDualCartesianPose",
    "CouplingTermDualCartesianTrajectory",
    "CouplingTermObstacleAvoidance2D",
    "CouplingTermObstacleAvoidance3D",
    "CouplingTermPos1DToPos1D",
    "CouplingTermPos3DToPos3D",
    "DMPBase",
    "DMPWithFinalVelocity",
    "DualCartesianDMP",
    "StateFollowingDMP",
    "WeightParametersMixin",
    "canonical_system_alpha",
    "dmp_transformation_system",
    "obstacle_avoidance_acceleration_2d",
    "obstacle_avoidance_acceleration_3d",
    "phase",
]
