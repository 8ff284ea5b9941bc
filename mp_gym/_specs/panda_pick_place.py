"""Task spec and episodic adapter of PandaPickPlace."""

from __future__ import annotations

from typing import Any

import numpy as np

from mp_gym._specs._task import TaskAdapter, TaskSpec

__all__ = ["SPEC", "PandaPickPlaceAdapter"]


class PandaPickPlaceAdapter(TaskAdapter):
    """PandaPickPlace: imitate the waypoint demonstration; the gripper is a timed event.

    The primitive (CartesianDMP or the ProMP mean) moves the TCP pose only; the gripper is a
    timed open/close event at fixed times of the movement (close at
    :data:`~mp_gym.envs._pick_planner.CLOSE_TIME`, open at
    :data:`~mp_gym.envs._pick_planner.OPEN_TIME` on table goals), stretched with θ's
    duration scale, so θ's ``duration`` entry times the events together with the motion.
    Why not one more primitive dimension: the Cartesian primitives' state is a pose (position
    and unit quaternion); an 8th "opening" dimension would need a new primitive type, and a
    smoothed opening would close slowly and late (the grasp needs a step). Contextual mode:
    two reference demonstrations (a table goal and an air goal) moved to the context: before
    the grasp by the cube's offset and yaw, after the lift by the goal's offset, blended
    during the lift and carry (:meth:`contextual_demonstration`).
    """

    def demonstration(self, env: Any, context: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        from mp_gym.envs.panda_pick_place import demonstration

        # the whole episode, holding after the movement: past its execution time a DMP's
        # forcing term (normalised basis functions) keeps the last weight's push (measured:
        # imitating only the 3.9 s movement, the TCP rose 28 cm in the last 0.5 s)
        return self.episode_demonstration(env, context, demonstration)

    def goal(self, env: Any, context: np.ndarray) -> np.ndarray:
        return self.contextual_demonstration(env, context)[1][-1]

    def reference_context(self, env: Any) -> np.ndarray:
        return np.array([0.5, 0.0, 0.0, 0.5, 0.1, 0.025])

    def contextual_reference(self, env: Any, context: np.ndarray) -> np.ndarray:
        """The table reference for table goals, the air reference (goal 0.175 m up) else."""
        from mp_gym.envs._pick_planner import is_table_goal

        if is_table_goal(context[5]):
            return self.reference_context(env)
        return np.array([0.5, 0.0, 0.0, 0.5, 0.1, 0.175])

    def contextual_demonstration(self, env: Any, context: np.ndarray
                                 ) -> tuple[np.ndarray, np.ndarray]:
        """The reference demonstration moved to ``context`` (see the class docstring)."""
        from mp_gym.envs._pick_planner import PHASES, grasp_yaw
        from mp_gym.policies._rotations import minimum_jerk, quaternion_product

        reference, T, Y = self.reference_demonstration(env, context)
        context = np.asarray(context, dtype=float)
        blend = minimum_jerk((T - PHASES["close"]) / (PHASES["carry"] - PHASES["close"]))[0]
        approach = minimum_jerk(T / PHASES["approach"])[0]
        d_cube = np.r_[context[:2] - reference[:2], 0.0]
        d_goal = context[3:6] - reference[3:6]
        Y[:, :3] += ((1.0 - blend) * approach)[:, None] * d_cube + blend[:, None] * d_goal
        half = 0.5 * (grasp_yaw(context[2], 0.0) - grasp_yaw(reference[2], 0.0)) * approach
        zero = np.zeros_like(half)
        turn = np.stack([np.cos(half), zero, zero, np.sin(half)], axis=1)
        Y[:, 3:] = quaternion_product(turn, Y[:, 3:])
        return T, Y

    def gripper_commands(self, env: Any, context: np.ndarray, times: np.ndarray,
                         time_scale: float) -> np.ndarray:
        from mp_gym.envs._pick_planner import gripper_schedule

        return gripper_schedule(context, times, time_scale)

    def invalid(self, contexts: np.ndarray) -> tuple[np.ndarray, str]:
        from mp_gym.envs._pick_planner import TABLE_GOAL_MAX_Z
        from mp_gym.envs.panda_pick_place import MIN_DISTANCE

        near = (contexts[:, 5] <= TABLE_GOAL_MAX_Z) & (
            np.linalg.norm(contexts[:, 3:5] - contexts[:, :2], axis=1) < MIN_DISTANCE)
        return near, f"a table goal must be at least {MIN_DISTANCE} m from the cube start"


# 40 basis functions: eight waypoint segments in 3.9 s need narrow ones (imitation error);
# the gripper is open, except where the timed events (gripper_commands) close it
SPEC = TaskSpec.conventional(
    "PandaPickPlace", PandaPickPlaceAdapter,
    ("CartesianDMP", "ProMP", "ProDMP"), n_weights_per_dim=40,
    search_scales=dict(goal_position=0.004, goal_rotation=0.02, weights=0.05, duration=0.01))
"""PandaPickPlace: pick a 5 cm cube and place it on the table or hold it in the air (context:
cube x, y, yaw, goal x, y, z)."""
