"""Actions of a step-based task that make its controller target follow a pose trajectory.

:func:`poses_to_actions` is the one conversion from desired TCP poses to ``env.step`` actions,
used by the scripted demonstrators (delta mode), the episodic closed loop and the residual RL
base (absolute mode). ``MPGymEnv.run_targets`` takes the poses themselves.
"""

from __future__ import annotations

from typing import Any

import mujoco
import numpy as np
import numpy.typing as npt

from mp_gym._checks import check_array
from mp_gym.policies._rotations import quaternion_log

__all__ = ["poses_to_actions"]


def poses_to_actions(env: Any, poses: npt.ArrayLike, gripper: npt.ArrayLike = 1.0
                     ) -> np.ndarray:
    """Actions (n, n_act) that move the controller target of ``env`` along ``poses[1:]``.

    Parameters
    ----------
    env : MPGymEnv (or a wrapper of one)
        Its ``action_mode`` decides the layout per arm: ``"absolute"``: the target position
        and the rotation vector ``Log(q)`` of the target quaternion (``step`` commands
        ``Exp(r)``); ``"delta"``: the position difference and the world-frame rotation vector
        from ``poses[k]`` to ``poses[k + 1]`` (MuJoCo's ``mju_quat2Vel`` of
        :math:`q_{k+1} q_k^*` on the short arc).
    poses : array-like, shape (n + 1, n_arms, 7), or (n + 1, 7) for a one-arm env
        Position (m) and unit quaternion wxyz per control step; ``poses[0]`` is the pose the
        episode starts from (the target after ``reset``).
    gripper : float or array-like, shape (n,) or (n, n_arms)
        Gripper entry (−1 closed … +1 open) of every arm that has a gripper; default open.

    Returns
    -------
    ndarray, shape (n, n_act)
        Not clipped: ``step`` clips to the action Box itself and flags it in ``info``.
    """
    env = env.unwrapped
    poses = check_array(poses, "poses", None)
    if poses.ndim == 2 and env.n_arms == 1:
        poses = poses[:, None]
    if poses.ndim != 3 or poses.shape[1:] != (env.n_arms, 7) or poses.shape[0] < 1:
        raise ValueError(f"`poses` must have shape (n + 1, {env.n_arms}, 7) (position, "
                         f"quaternion wxyz per arm); got {poses.shape}")
    n = poses.shape[0] - 1
    grip = np.broadcast_to(np.asarray(gripper, dtype=float).reshape(
        (-1, 1) if np.ndim(gripper) == 1 else np.shape(gripper)), (n, env.n_arms))
    actions = np.zeros((n, env.action_space.shape[0]))
    for a, index in enumerate(env._pose_index):
        p, r = index.start, index.start + 3
        if env.action_mode == "absolute":
            actions[:, p:r] = poses[1:, a, :3]
            actions[:, r:index.stop] = quaternion_log(poses[1:, a, 3:])
        else:
            actions[:, p:r] = poses[1:, a, :3] - poses[:-1, a, :3]
            for k in range(n):
                actions[k, r:index.stop] = _rotvec_between(poses[k + 1, a, 3:], poses[k, a, 3:])
    for offset, _, _ in env._grip_index:
        arm = next(a for a, index in enumerate(env._pose_index) if index.stop == offset)
        actions[:, offset] = grip[:, arm]
    return actions


def _rotvec_between(q1: np.ndarray, q0: np.ndarray) -> np.ndarray:
    """World-frame rotation vector r with Exp(r) q0 = q1, on the short arc."""
    d = np.zeros(4)
    mujoco.mju_mulQuat(d, q1, np.array([q0[0], -q0[1], -q0[2], -q0[3]]))
    if d[0] < 0:
        d = -d
    r = np.zeros(3)
    mujoco.mju_quat2Vel(r, d, 1.0)
    return r
