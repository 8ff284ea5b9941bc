"""Per-task knowledge of the episodic envs: the demonstration of a context and its goal.

A :class:`TaskAdapter` turns a context into the pose demonstration that the primitive imitates
(per-context mode) and into the primitive's goal (contextual mode). Add a task with one adapter
class and one entry in :data:`ADAPTERS`.
"""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np

__all__ = ["ADAPTERS", "PandaReachAdapter", "TaskAdapter"]


class TaskAdapter:
    """Base of the task adapters (one arm; override for more).

    Attributes
    ----------
    env_id : str
        Id of the step-based task.
    primitives : tuple of str
        Primitive names the task supports.
    move_duration : float
        Duration (s) of the demonstrated movement (the primitive's execution time).
    gripper : float
        Constant gripper action (−1 closed … +1 open) of arms with a gripper.
    """

    env_id: ClassVar[str]
    primitives: ClassVar[tuple[str, ...]]
    move_duration: ClassVar[float]
    gripper: ClassVar[float] = 1.0

    def demonstration(self, env: Any, context: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Times (n,) and poses (n, n_arms * 7) of the movement for ``context`` (from t = 0)."""
        raise NotImplementedError

    def goal(self, env: Any, context: np.ndarray) -> np.ndarray:
        """The primitive's goal (n_arms * 7,) for ``context`` (contextual mode)."""
        raise NotImplementedError

    def reference_context(self, env: Any) -> np.ndarray:
        """The context whose demonstration the contextual primitive imitates (box centre)."""
        return 0.5 * (env.context_low + env.context_high)


class PandaReachAdapter(TaskAdapter):
    """PandaReach: the minimum-jerk demonstrator; the goal is the context's goal pose."""

    env_id = "mp_gym/PandaReach-v0"
    primitives = ("CartesianDMP",)

    @property
    def move_duration(self) -> float:  # type: ignore[override]
        from mp_gym.envs.panda_reach import MOVE_DURATION

        return MOVE_DURATION

    def demonstration(self, env: Any, context: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        from mp_gym.envs.panda_reach import demonstrate

        T, Y = demonstrate(env, context)
        n = round(self.move_duration / env.dt) + 1
        return T[:n], Y[:n]

    def goal(self, env: Any, context: np.ndarray) -> np.ndarray:
        pos, quat = env.goal_pose(context)
        return np.concatenate([pos, quat])


ADAPTERS: dict[str, type[TaskAdapter]] = {"PandaReach": PandaReachAdapter}
"""Task name (the part of the id before the primitive) -> adapter."""
