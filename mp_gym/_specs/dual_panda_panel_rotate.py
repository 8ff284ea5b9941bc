"""Task spec and episodic adapter of DualPandaPanelRotate."""

from __future__ import annotations

from typing import Any

import numpy as np

from mp_gym._specs._task import TaskAdapter, TaskSpec

__all__ = ["SPEC", "DualPandaPanelRotateAdapter"]


class DualPandaPanelRotateAdapter(TaskAdapter):
    """DualPandaPanelRotate: the panel-frame rotation demonstrator of both grasps.

    The coupling term :class:`~mp_gym.policies.CouplingTermDualCartesianPose` holds the
    right-in-left hand pose of the panel width (both grasps are fixed in the panel frame); the
    contextual goal is the demonstrator's final grasp pose pair for the context.
    """

    coupling_lf = (0.5, 0.5)
    """Leader/follower weights of the coupling (both arms share the correction)."""

    def reference_context(self, env: Any) -> np.ndarray:
        return np.array([0.40, np.deg2rad(75.0), 1.0])

    def contextual_reference(self, env: Any, context: np.ndarray) -> np.ndarray:
        """One imitation per direction: a ccw forcing term cannot turn the panel cw."""
        return np.array([0.40, np.deg2rad(75.0), 1.0 if context[2] > 0 else -1.0])

    def _poses(self, context: np.ndarray, times: np.ndarray) -> np.ndarray:
        from mp_gym.envs import dual_panda_panel_rotate as task
        from mp_gym.envs._demo_tools import canonical_quaternions, mat_to_quat
        from mp_gym.envs._panel import panel_grasp_frames, panel_rotation_trajectory

        width, angle, direction = (float(v) for v in context)
        frames, _, _ = panel_rotation_trajectory(
            task._panel_pose0(), panel_grasp_frames(width, task.GRASP_YAW), direction * angle,
            task.ROTATION_TIME, times)
        out = np.zeros((len(times), 2, 7))
        out[..., :3] = frames[..., :3, 3]
        for i in range(len(times)):
            for k in range(2):
                out[i, k, 3:] = mat_to_quat(frames[i, k, :3, :3])
        for k in range(2):
            out[:, k, 3:] = canonical_quaternions(out[:, k, 3:])
        return out

    def demonstration(self, env: Any, context: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        from mp_gym.envs.dual_panda_panel_rotate import ROTATION_TIME

        T = env.dt * np.arange(round(ROTATION_TIME / env.dt) + 1)
        return T, self._poses(context, T).reshape(len(T), 14)

    def goal(self, env: Any, context: np.ndarray) -> np.ndarray:
        from mp_gym.envs.dual_panda_panel_rotate import ROTATION_TIME

        return self._poses(context, np.array([ROTATION_TIME]))[0].reshape(14)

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


SPEC = TaskSpec(
    name="DualPandaPanelRotate",
    entry_point="mp_gym.envs.dual_panda_panel_rotate:DualPandaPanelRotate",
    adapter=DualPandaPanelRotateAdapter,
    primitives=("DualCartesianDMP",),
    demo_file="dual_panda_panel_rotate.npz",
    search_scales={"goal_position": 0.004, "goal_rotation": 0.01, "weights": 0.05,
                   "duration": 0.03},
)
"""DualPandaPanelRotate: two arms turn a panel they hold (context: width, angle, direction)."""
