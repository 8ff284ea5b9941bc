"""Small pose helpers shared by the scripted demonstrators (numpy + mujoco's quaternion functions).

- :func:`mat_to_quat` / :func:`quat_to_mat`: rotation matrix ↔ unit quaternion (w, x, y, z);
- :func:`world_rotvec`: the world-frame rotation vector ``r`` with ``q_b = exp(r) q_a``, which is
  what a ``delta`` action of :class:`~mp_gym.envs._base.MPGymEnv` applies to the target;
- :func:`solve_ik`: damped least-squares IK on the controller's kinematic model, used to place
  the arms at a reset pose.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import mujoco
import numpy as np

if TYPE_CHECKING:
    from mp_gym.envs._controller import CartesianController

__all__ = [
    "canonical_quaternions",
    "mat_to_quat",
    "mul_quat",
    "quat_to_mat",
    "solve_ik",
    "world_rotvec",
]


def mat_to_quat(rot: np.ndarray) -> np.ndarray:
    """Unit quaternion (w, x, y, z), w >= 0, of a rotation matrix (3, 3)."""
    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, np.ascontiguousarray(rot, dtype=float).ravel())
    return q if q[0] >= 0 else -q


def canonical_quaternions(quats: np.ndarray, reference: np.ndarray | None = None) -> np.ndarray:
    """Sign-consistent copy of a quaternion sequence (..., n, 4) for recorded demonstrations.

    With ``reference`` (same shape) each quaternion takes the sign that agrees with it;
    otherwise the first one has its largest-magnitude component positive and the others follow
    by continuity. A w ≥ 0 convention is not enough here: a TCP pointing down has w ≈ 0, so its
    sign would follow round-off.
    """
    q = np.array(quats, dtype=float)
    if reference is not None:
        flip = np.sum(q * reference, axis=-1) < 0
        q[flip] *= -1
        return q
    first = q[..., 0, :]
    big = np.take_along_axis(first, np.argmax(np.abs(first), axis=-1)[..., None], axis=-1)
    q[..., 0, :] *= np.where(big < 0, -1.0, 1.0)
    for t in range(1, q.shape[-2]):
        flip = np.sum(q[..., t, :] * q[..., t - 1, :], axis=-1) < 0
        q[..., t, :][flip] *= -1
    return q


def quat_to_mat(quat: np.ndarray) -> np.ndarray:
    """Rotation matrix (3, 3) of a unit quaternion (w, x, y, z)."""
    out = np.zeros(9)
    mujoco.mju_quat2Mat(out, np.asarray(quat, dtype=float))
    return out.reshape(3, 3)


def mul_quat(q_a: np.ndarray, q_b: np.ndarray) -> np.ndarray:
    """Quaternion product ``q_a * q_b`` (w, x, y, z)."""
    out = np.zeros(4)
    mujoco.mju_mulQuat(out, np.asarray(q_a, dtype=float), np.asarray(q_b, dtype=float))
    return out


def world_rotvec(q_a: np.ndarray, q_b: np.ndarray) -> np.ndarray:
    """Rotation vector ``r`` (world frame, rad) with ``q_b = exp(r) * q_a``."""
    inv = np.zeros(4)
    mujoco.mju_negQuat(inv, np.asarray(q_a, dtype=float))
    rel = np.zeros(4)
    mujoco.mju_mulQuat(rel, np.asarray(q_b, dtype=float), inv)
    r = np.zeros(3)
    mujoco.mju_quat2Vel(r, rel, 1.0)
    return r


def solve_ik(
    controller: CartesianController,
    arm_index: int,
    pos: np.ndarray,
    rot: np.ndarray,
    q0: np.ndarray,
    *,
    iterations: int = 200,
    tolerance: float = 1e-9,
) -> tuple[np.ndarray, float]:
    """Joint values reaching the TCP pose (``pos``, ``rot``) from ``q0`` (DLS, clamped to limits).

    Returns the joint values and the final pose error norm (m and rad combined).
    """
    arm = controller.arms[arm_index]
    lo, hi = arm.joint_range[:, 0] + 0.02, arm.joint_range[:, 1] - 0.02
    q = np.array(q0, dtype=float)
    target_quat = mat_to_quat(rot)
    err = np.inf
    for _ in range(iterations):
        p, quat, jac = controller.forward_kinematics(arm_index, q)
        e = np.concatenate([pos - p, world_rotvec(quat, target_quat)])
        err = float(np.linalg.norm(e))
        if err < tolerance:
            break
        dq = jac.T @ np.linalg.solve(jac @ jac.T + 1e-6 * np.eye(6), e)
        q = np.clip(q + dq, lo, hi)
    return q, err
