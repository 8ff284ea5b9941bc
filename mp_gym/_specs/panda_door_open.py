"""Task spec and episodic adapter of PandaDoorOpen."""

from __future__ import annotations

from typing import Any

import numpy as np

from mp_gym._specs._task import TaskAdapter, TaskSpec

__all__ = ["SPEC", "PandaDoorOpenAdapter"]


class PandaDoorOpenAdapter(TaskAdapter):
    """PandaDoorOpen: imitate the lever-and-arc demonstration; the gripper is a timed event.

    As for :class:`PandaPickPlaceAdapter`, the gripper is not a primitive dimension: it is
    pre-opened to 3.5 cm and closes at :data:`~mp_gym.envs.panda_door_open.CLOSE_TIME`
    × θ's duration scale. Contextual mode: one reference demonstration per hinge side (the
    box centre: door at (0.60, 0.00), width 0.325 m) mapped to the context by the similarity
    about the hinge axis that takes the reference lever grasp point onto the context's (a
    rotation and a scaling in the horizontal plane; heights and orientations unchanged), so
    the arc about the hinge maps exactly onto the context's arc; blended in during the
    approach so that the start stays the home pose.
    """

    def demonstration(self, env: Any, context: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        from mp_gym.envs.panda_door_open import demonstration

        # the whole episode (the primitive then holds still: no extrapolation past its end)
        return self.episode_demonstration(env, context, demonstration)

    def goal(self, env: Any, context: np.ndarray) -> np.ndarray:
        return self.contextual_demonstration(env, context)[1][-1]

    def reference_context(self, env: Any) -> np.ndarray:
        return np.array([0.60, 0.0, 1.0, 0.325])

    def contextual_reference(self, env: Any, context: np.ndarray) -> np.ndarray:
        """The reference of the context's hinge side."""
        return np.array([0.60, 0.0, 1.0 if context[2] > 0 else -1.0, 0.325])

    @staticmethod
    def _hinge_and_grasp(context: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        from mp_gym.envs._door import HANDLE_HEIGHT, door_geometry, grasp_pose

        x, y, side, width = (float(v) for v in context)
        frame = np.array([x, y, HANDLE_HEIGHT])
        hinge = frame + door_geometry(width, side)["hinge"]
        return hinge[:2], grasp_pose(frame, width, side, 0.0, 0.0)[0][:2]

    def contextual_demonstration(self, env: Any, context: np.ndarray
                                 ) -> tuple[np.ndarray, np.ndarray]:
        """The side's reference demonstration mapped to ``context`` (class docstring)."""
        from mp_gym.envs.panda_door_open import PHASES
        from mp_gym.policies._rotations import minimum_jerk

        reference, T, Y = self.reference_demonstration(env, context)
        h_ref, g_ref = self._hinge_and_grasp(reference)
        h_ctx, g_ctx = self._hinge_and_grasp(np.asarray(context, dtype=float))
        a, b = g_ref - h_ref, g_ctx - h_ctx
        scale = np.linalg.norm(b) / np.linalg.norm(a)
        angle = np.arctan2(a[0] * b[1] - a[1] * b[0], a @ b)
        c, s = np.cos(angle), np.sin(angle)
        mapped = h_ctx + scale * (Y[:, :2] - h_ref) @ np.array([[c, s], [-s, c]])
        blend = minimum_jerk(T / PHASES["approach"])[0][:, None]
        Y[:, :2] = (1.0 - blend) * Y[:, :2] + blend * mapped
        return T, Y

    def gripper_commands(self, env: Any, context: np.ndarray, times: np.ndarray,
                         time_scale: float) -> np.ndarray:
        from mp_gym.envs.panda_door_open import gripper_schedule

        return gripper_schedule(times, time_scale)

    def invalid(self, contexts: np.ndarray) -> tuple[np.ndarray, str]:
        return ~np.isin(contexts[:, 2], (-1.0, 1.0)), "the context `side` must be -1 or +1"


# the gripper is open, except where the timed events (gripper_commands) close it
SPEC = TaskSpec.conventional(
    "PandaDoorOpen", PandaDoorOpenAdapter,
    ("CartesianDMP", "ProMP", "ProDMP"), n_weights_per_dim=30,
    search_scales=dict(goal_position=0.004, goal_rotation=0.02, weights=0.05, duration=0.01))
"""PandaDoorOpen: unlatch a door by its lever and open it (context: door x, y, hinge side,
width)."""
