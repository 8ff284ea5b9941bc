"""Task spec and episodic adapter of PandaReach."""

from __future__ import annotations

from typing import Any

import numpy as np

from mp_gym._specs._task import TaskAdapter, TaskSpec

__all__ = ["SPEC", "PandaReachAdapter"]


class PandaReachAdapter(TaskAdapter):
    """PandaReach: the minimum-jerk demonstrator; the goal is the context's goal pose."""

    def demonstration(self, env: Any, context: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        from mp_gym.envs.panda_reach import demonstrate, move_duration

        T, Y = demonstrate(env, context)
        pos, _ = env.goal_pose(context)
        n = round(move_duration(env, env.home_tcp_pos, pos) / env.dt) + 1
        return T[:n], Y[:n]

    def goal(self, env: Any, context: np.ndarray) -> np.ndarray:
        pos, quat = env.goal_pose(context)
        return np.concatenate([pos, quat])


SPEC = TaskSpec.conventional(
    "PandaReach", PandaReachAdapter, ("CartesianDMP", "ProMP", "ProDMP", "ProDMP-Replan"),
    search_scales=dict(goal_position=0.001, goal_rotation=0.01, weights=0.05, duration=0.15))
"""PandaReach: reach a goal pose (context: goal position and yaw) and hold it."""
