"""MuJoCo Gymnasium environments of mp_gym: robots, the Cartesian controller and the tasks.

Foundations: :class:`SceneBuilder` (scene composition with ``mujoco.MjSpec``), the arm
descriptions (:func:`panda`, :func:`ur5e_like`, :func:`robot_from_mjcf`),
:class:`CartesianController` (compiled DLS reference + servo feed-forward),
:func:`check_trajectory` (kinematic feasibility) and :class:`MPGymEnv` (task base class; one
episode loop: ``step`` and ``run_targets`` -> :class:`EpisodeOutcome`; the actions that
follow a pose trajectory: :func:`poses_to_actions`).
Tasks are registered as Gymnasium ids by ``import mp_gym`` (e.g. ``mp_gym/PandaReach-v0``).
"""

from mp_gym.envs._actions import poses_to_actions
from mp_gym.envs._base import REWARD_VARIANTS, MPGymEnv
from mp_gym.envs._controller import CartesianController, TrackResult
from mp_gym.envs._episode import BatchTerms, EpisodeOutcome, EpisodeRecord
from mp_gym.envs._feasibility import FeasibilityReport, check_trajectory
from mp_gym.envs._robots import RobotConfig, panda, robot_from_mjcf, ur5e_like
from mp_gym.envs._scene import DUAL_ARM_Y, ArmInfo, Scene, SceneBuilder
from mp_gym.envs.dual_panda_panel_rotate import DualPandaPanelRotate
from mp_gym.envs.panda_box_push import PandaBoxPush
from mp_gym.envs.panda_door_open import PandaDoorOpen
from mp_gym.envs.panda_pick_place import PandaPickPlace
from mp_gym.envs.panda_reach import PandaReach

__all__ = [
    "DUAL_ARM_Y",
    "REWARD_VARIANTS",
    "ArmInfo",
    "BatchTerms",
    "CartesianController",
    "DualPandaPanelRotate",
    "EpisodeOutcome",
    "EpisodeRecord",
    "FeasibilityReport",
    "MPGymEnv",
    "PandaBoxPush",
    "PandaDoorOpen",
    "PandaPickPlace",
    "PandaReach",
    "RobotConfig",
    "Scene",
    "SceneBuilder",
    "TrackResult",
    "check_trajectory",
    "panda",
    "poses_to_actions",
    "robot_from_mjcf",
    "ur5e_like",
]
