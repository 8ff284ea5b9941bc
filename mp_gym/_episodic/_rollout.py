"""Run one episode of a step-based task from a pose trajectory: closed loop or the batch path.

The pose trajectory ``poses`` (n_steps + 1, n_arms, 7) holds one TCP pose per control step
(position, quaternion wxyz); ``poses[k + 1]`` is the target at the end of control step ``k``.

- **batch path** (:func:`run_poses`): :meth:`MPGymEnv.run_targets` (the env's one episode
  loop; the control steps run in compiled code, the task is scored once per episode).
- **closed loop** (:func:`run_closed_loop`): ``env.step(action)`` per control step with the
  equivalent absolute actions (:func:`mp_gym.envs.poses_to_actions`: position, rotation
  vector, gripper; the env clips them to its Box as ``run_targets`` clips the targets).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from mp_gym.envs._actions import poses_to_actions
from mp_gym.envs._episode import EpisodeOutcome

__all__ = ["EpisodeOutcome", "run_closed_loop", "run_poses"]


def run_poses(env: Any, poses: np.ndarray, gripper: float, *,
              record: bool = False) -> EpisodeOutcome:
    """``env.run_targets(poses[1:], gripper)`` on an env just reset to the episode's context."""
    return env.run_targets(poses[1:], gripper, record=record)


def run_closed_loop(env: Any, poses: np.ndarray, gripper: float, *,
                    record: bool = False) -> EpisodeOutcome:
    """``env.step`` per control step on an env just reset to the episode's context."""
    total = 0.0
    info: dict[str, Any] = {}
    tcp0 = env._tcp.copy()
    tcp = []
    for action in poses_to_actions(env, poses, gripper):
        _, reward, terminated, truncated, info = env.step(action)
        total += reward
        if record:
            tcp.append(env._tcp.copy())
        if terminated or truncated:
            break
    outcome = EpisodeOutcome(total, bool(info.get("is_success", False)), info)
    if record:
        return outcome._replace(trajectory=_TcpOnly(np.array(tcp)), tcp0=tcp0)
    return outcome


class _TcpOnly:
    """The part of an EpisodeRecord the closed loop records (measured TCP states)."""

    def __init__(self, tcp: np.ndarray) -> None:
        self.tcp = tcp
