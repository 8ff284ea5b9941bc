"""Task spec and episodic adapter of DualPandaPanelRotate."""

from __future__ import annotations

from typing import Any

import numpy as np

from mp_gym._specs._task import TaskAdapter, TaskSpec

__all__ = ["SPEC", "DualPandaPanelRotateAdapter"]


class DualPandaPanelRotateAdapter(TaskAdapter):
    """DualPandaPanelRotate: close, lift and rotate; both grasps fixed in the panel frame.

    The grippers are closed from the first step (the movement holds still while they close);
    the coupling term :class:`~mp_gym.policies.CouplingTermDualCartesianPose` holds the
    right-in-left hand pose of the panel width; the contextual goal is the demonstrator's final
    grasp pose pair for the context.
    """

    coupling_lf = (0.5, 0.5)
    """Leader/follower weights of the coupling (both arms share the correction)."""

    def reference_context(self, env: Any) -> np.ndarray:
        return np.array([0.40, np.deg2rad(75.0), 1.0])

    def contextual_reference(self, env: Any, context: np.ndarray) -> np.ndarray:
        """One imitation per direction: a ccw forcing term cannot turn the panel cw."""
        return np.array([0.40, np.deg2rad(75.0), 1.0 if context[2] > 0 else -1.0])

    def _poses(self, context: np.ndarray, times: np.ndarray) -> np.ndarray:
        from mp_gym.envs.dual_panda_panel_rotate import grasp_pose_trajectory

        return grasp_pose_trajectory(context, times)

    def demonstration(self, env: Any, context: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        from mp_gym.envs.dual_panda_panel_rotate import MOVE_TIME

        T = env.dt * np.arange(round(MOVE_TIME / env.dt) + 1)
        return T, self._poses(context, T).reshape(len(T), 14)

    def goal(self, env: Any, context: np.ndarray) -> np.ndarray:
        from mp_gym.envs.dual_panda_panel_rotate import MOVE_TIME

        return self._poses(context, np.array([MOVE_TIME]))[0].reshape(14)

    def start(self, env: Any, context: np.ndarray) -> np.ndarray:
        return self._poses(context, np.array([0.0]))[0].reshape(14)

    def coupling(self, env: Any, context: np.ndarray) -> Any:
        from mp_gym.policies import (
            CouplingTermDualCartesianPose,
            poses_to_transforms,
            relative_pose,
        )

        start = self._poses(context, np.array([0.0]))[0]
        desired = poses_to_transforms(relative_pose(start[0], start[1]))
        return CouplingTermDualCartesianPose(desired, self.coupling_lf)


# 20 basis functions for the hold-close, lift, rotate sequence (10: 4.8 mm fit error); the
# grippers stay closed: the friction grasp
SPEC = TaskSpec.conventional(
    "DualPandaPanelRotate", DualPandaPanelRotateAdapter,
    ("DualCartesianDMP", "DualProMP", "DualProDMP", "DualProDMP-Replan"),
    n_weights_per_dim=20, gripper=-1.0,
    search_scales=dict(goal_position=0.004, goal_rotation=0.01, weights=0.05, duration=0.03))
"""DualPandaPanelRotate: two arms turn a panel they hold (context: width, angle, direction)."""
