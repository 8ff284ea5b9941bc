"""Kinematic pose-trajectory toolkit shared by the Cartesian primitives and the robot tasks.

Poses are arrays ``(x, y, z, qw, qx, qy, qz)`` with w-first unit quaternions, as in MuJoCo and
pytransform3d. Every function is vectorised over leading axes, validates its input once and
never modifies the caller's arrays.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from mp_gym._checks import check_array, check_positive
from mp_gym.policies._rotations import (
    minimum_jerk,
    quaternion_conjugate,
    quaternion_exp,
    quaternion_log,
    quaternion_product,
)
from mp_gym.policies._time_grid import time_grid

__all__ = [
    "angular_velocities",
    "check_poses",
    "check_quaternions",
    "minimum_jerk_phase",
    "minimum_jerk_pose_trajectory",
    "object_frame_grasp_trajectories",
    "panel_grasp_poses",
    "panel_rotation_demo",
    "poses_to_transforms",
    "quaternion_conjugate",
    "quaternion_exp",
    "quaternion_log",
    "quaternion_product",
    "relative_pose",
    "transforms_to_poses",
]

#: largest accepted deviation of a quaternion norm from 1 (a float32 round trip is ~1e-7)
UNIT_TOLERANCE = 1e-6
_POSE_HINT = "(x, y, z, qw, qx, qy, qz)"


# --- validation -----------------------------------------------------------------------------


def check_quaternions(q: npt.ArrayLike, name: str, *, tolerance: float = UNIT_TOLERANCE
                      ) -> np.ndarray:
    """Return unit quaternions of shape (..., 4) (a normalised copy) or raise ``ValueError``.

    Quaternions whose norm differs from one by more than ``tolerance`` (zero quaternions in
    particular) are rejected, never normalised silently; the accepted ones are renormalised
    so that their norm is one to machine precision.
    """
    array = check_array(q, name)
    if array.ndim < 1 or array.shape[-1] != 4:
        raise ValueError(f"`{name}` must have shape (..., 4) (qw, qx, qy, qz); got {array.shape}")
    norms = np.linalg.norm(array, axis=-1, keepdims=True)
    bad = np.abs(norms - 1.0) > tolerance
    if np.any(bad):
        worst = float(norms[bad].flat[0])
        raise ValueError(
            f"`{name}` must contain unit quaternions (|q| = 1 within {tolerance:g}); "
            f"found norm {worst:.6g}" + (" (zero quaternion)" if worst == 0.0 else ""))
    return array / norms


def check_poses(poses: npt.ArrayLike, name: str, *, ndim: int | None = None) -> np.ndarray:
    """Return poses of shape (..., 7) with unit quaternions (a copy) or raise ``ValueError``."""
    array = check_array(poses, name)
    if array.ndim < 1 or array.shape[-1] != 7 or (ndim is not None and array.ndim != ndim):
        expected = "(7,)" if ndim == 1 else "(n_steps, 7)" if ndim == 2 else "(..., 7)"
        raise ValueError(f"`{name}` must have shape {expected} {_POSE_HINT}; got {array.shape}")
    array[..., 3:] = check_quaternions(array[..., 3:], f"{name}[..., 3:]")
    return array


def _make_continuous(q: np.ndarray) -> np.ndarray:
    # flip signs along axis 0 so that consecutive quaternions have a non-negative dot product
    q = q.copy()
    if q.ndim >= 2 and len(q) > 1:
        dots = np.sum(q[1:] * q[:-1], axis=-1)
        flips = np.cumprod(np.where(dots < 0.0, -1.0, 1.0), axis=0)
        q[1:] *= flips[..., None]
    return q


def angular_velocities(T: np.ndarray, Q: np.ndarray) -> np.ndarray:
    r"""Angular velocities (base frame) of a quaternion sequence by central differences.

    .. math:: \omega_t = \operatorname{Log}(q_{t+1} \otimes \bar q_{t-1}) / (t_{t+1} - t_{t-1})

    one-sided at both ends. Sign flips between samples do not matter (the logarithm takes
    the short way).

    Parameters
    ----------
    T : ndarray, shape (n_steps,)
        Strictly increasing times (checked by the caller).
    Q : ndarray, shape (n_steps, 4)
        Unit quaternions (checked by the caller).

    Returns
    -------
    omega : ndarray, shape (n_steps, 3)
    """
    omega = np.empty((len(Q), 3))
    omega[1:-1] = (quaternion_log(quaternion_product(Q[2:], quaternion_conjugate(Q[:-2])))
                   / (T[2:] - T[:-2])[:, None])
    omega[0] = quaternion_log(quaternion_product(Q[1], quaternion_conjugate(Q[0]))) / (T[1] - T[0])
    omega[-1] = (quaternion_log(quaternion_product(Q[-1], quaternion_conjugate(Q[-2])))
                 / (T[-1] - T[-2]))
    return omega


# --- transforms -----------------------------------------------------------------------------


def poses_to_transforms(poses: npt.ArrayLike) -> np.ndarray:
    """Convert poses (..., 7) to homogeneous transforms (..., 4, 4)."""
    p = check_poses(poses, "poses")
    w, x, y, z = np.moveaxis(p[..., 3:], -1, 0)
    A = np.zeros((*p.shape[:-1], 4, 4))
    A[..., 0, 0] = 1.0 - 2.0 * (y * y + z * z)
    A[..., 0, 1] = 2.0 * (x * y - z * w)
    A[..., 0, 2] = 2.0 * (x * z + y * w)
    A[..., 1, 0] = 2.0 * (x * y + z * w)
    A[..., 1, 1] = 1.0 - 2.0 * (x * x + z * z)
    A[..., 1, 2] = 2.0 * (y * z - x * w)
    A[..., 2, 0] = 2.0 * (x * z - y * w)
    A[..., 2, 1] = 2.0 * (y * z + x * w)
    A[..., 2, 2] = 1.0 - 2.0 * (x * x + y * y)
    A[..., :3, 3] = p[..., :3]
    A[..., 3, 3] = 1.0
    return A


def transforms_to_poses(transforms: npt.ArrayLike, *, continuous: bool = True) -> np.ndarray:
    """Convert homogeneous transforms (..., 4, 4) to poses (..., 7).

    Parameters
    ----------
    transforms : array-like, shape (..., 4, 4)
        Rigid transforms; the rotation part must be orthonormal to 1e-6.
    continuous : bool, optional
        For a sequence (n_steps, 4, 4), choose the quaternion signs so that consecutive
        quaternions have a non-negative dot product (a smooth trajectory). Otherwise, and for a
        single transform, the quaternion has ``qw >= 0``.

    Returns
    -------
    poses : ndarray, shape (..., 7)
    """
    A = check_array(transforms, "transforms")
    if A.ndim < 2 or A.shape[-2:] != (4, 4):
        raise ValueError(f"`transforms` must have shape (..., 4, 4); got {A.shape}")
    R = A[..., :3, :3]
    error = np.abs(np.swapaxes(R, -1, -2) @ R - np.eye(3)).max(initial=0.0)
    if error > UNIT_TOLERANCE or np.any(np.linalg.det(R) < 0.0):
        raise ValueError("`transforms` must have rotation parts that are proper rotations "
                         f"(orthonormal within {UNIT_TOLERANCE:g}); deviation {error:.3g}")
    # Shepperd's method: build q from the largest of 4w², 4x², 4y², 4z² for stability
    q = _quaternions_from_matrices(R)
    q /= np.linalg.norm(q, axis=-1, keepdims=True)
    q *= np.where(q[..., :1] < 0.0, -1.0, 1.0)
    if continuous and q.ndim == 2:
        q = _make_continuous(q)
    return np.concatenate((A[..., :3, 3], q), axis=-1)


def _quaternions_from_matrices(R: np.ndarray) -> np.ndarray:
    r00, r11, r22 = R[..., 0, 0], R[..., 1, 1], R[..., 2, 2]
    sq = np.stack((1.0 + r00 + r11 + r22, 1.0 + r00 - r11 - r22, 1.0 - r00 + r11 - r22,
                   1.0 - r00 - r11 + r22), axis=-1)
    k = np.argmax(sq, axis=-1)[..., None]
    s = 2.0 * np.sqrt(np.maximum(np.take_along_axis(sq, k, axis=-1)[..., 0], 1e-300))
    a = (R[..., 2, 1] - R[..., 1, 2]) / s  # 4 w x / s, ...
    b = (R[..., 0, 2] - R[..., 2, 0]) / s
    c = (R[..., 1, 0] - R[..., 0, 1]) / s
    d = (R[..., 0, 1] + R[..., 1, 0]) / s
    e = (R[..., 0, 2] + R[..., 2, 0]) / s
    f = (R[..., 1, 2] + R[..., 2, 1]) / s
    h = 0.25 * s
    candidates = np.stack((
        np.stack((h, a, b, c), axis=-1),
        np.stack((a, h, d, e), axis=-1),
        np.stack((b, d, h, f), axis=-1),
        np.stack((c, e, f, h), axis=-1)), axis=-2)
    return np.take_along_axis(candidates, k[..., None], axis=-2)[..., 0, :]


def _compose(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    # pose of frame b given in frame a, composed: base->a then a->b (checked inputs)
    qa = a[..., 3:]
    rotated = quaternion_product(
        quaternion_product(qa, np.concatenate((np.zeros((*b.shape[:-1], 1)), b[..., :3]),
                                              axis=-1)),
        quaternion_conjugate(qa))[..., 1:]
    return np.concatenate((a[..., :3] + rotated, quaternion_product(qa, b[..., 3:])), axis=-1)


def relative_pose(pose_a: npt.ArrayLike, pose_b: npt.ArrayLike) -> np.ndarray:
    r"""Pose of frame b expressed in frame a, :math:`T_a^{-1} T_b`, shape (..., 7).

    For the two arms of a :class:`DualCartesianDMP`, ``relative_pose(left, right)`` is the
    right-to-left pose that :class:`CouplingTermDualCartesianPose` couples.
    Leading axes broadcast. The quaternion is returned with ``qw >= 0``.
    """
    a = check_poses(pose_a, "pose_a")
    b = check_poses(pose_b, "pose_b")
    qa_inv = quaternion_conjugate(a[..., 3:])
    diff = b[..., :3] - a[..., :3]
    pure = np.concatenate((np.zeros((*diff.shape[:-1], 1)), diff), axis=-1)
    p = quaternion_product(quaternion_product(qa_inv, pure), a[..., 3:])[..., 1:]
    q = quaternion_product(qa_inv, b[..., 3:])
    q = q * np.where(q[..., :1] < 0.0, -1.0, 1.0)
    return np.concatenate((p, q / np.linalg.norm(q, axis=-1, keepdims=True)), axis=-1)


# --- minimum-jerk trajectories --------------------------------------------------------------


def minimum_jerk_phase(T: npt.ArrayLike, execution_time: float) -> tuple[np.ndarray, np.ndarray]:
    r"""Minimum-jerk phase :math:`s(t)` and its time derivative (Flash and Hogan 1985).

    .. math:: s = 10u^3 - 15u^4 + 6u^5,\quad \dot s = 30 (u^2 - 2u^3 + u^4) / \tau,
              \quad u = \operatorname{clip}(t/\tau, 0, 1)

    Returns
    -------
    s, sd : ndarray, shape like ``T``
    """
    tau = check_positive(execution_time, "execution_time")
    s, ds, _ = minimum_jerk(np.asarray(T, dtype=float) / tau)
    return s, ds / tau


def minimum_jerk_pose_trajectory(
    start_pose: npt.ArrayLike,
    goal_pose: npt.ArrayLike,
    execution_time: float = 1.0,
    dt: float = 0.01,
    return_velocities: bool = False,
) -> tuple[np.ndarray, np.ndarray] | tuple[np.ndarray, np.ndarray, np.ndarray]:
    r"""Minimum-jerk SE(3) trajectory: position min-jerk, orientation slerp on the same phase.

    .. math:: p(t) = p_0 + s(t)(p_1 - p_0),\qquad
              q(t) = \operatorname{Exp}\big(s(t) \operatorname{Log}(q_1 \otimes \bar q_0)\big)
              \otimes q_0

    The rotation takes the short way (the sign of ``goal_pose``'s quaternion does not matter).

    Parameters
    ----------
    start_pose, goal_pose : array-like, shape (7,)
        ``(x, y, z, qw, qx, qy, qz)``.
    execution_time : float
        Duration τ in seconds.
    dt : float
        Time step; when τ is not a multiple of ``dt`` the last step is shorter and ends at τ.
    return_velocities : bool, optional
        Also return the velocities.

    Returns
    -------
    T : ndarray, shape (n_steps,)
    P : ndarray, shape (n_steps, 7)
        Poses, unit quaternions with consecutive positive dot products.
    V : ndarray, shape (n_steps, 6)
        Only with ``return_velocities``: linear velocity and angular velocity (both in the base
        frame), zero at both ends.

    Examples
    --------
    >>> import numpy as np
    >>> T, P = minimum_jerk_pose_trajectory([0, 0, 0, 1, 0, 0, 0],
    ...                                     [1, 0, 0, 0, 0, 0, 1], 1.0, 0.1)
    >>> P.shape, bool(np.allclose(P[-1], [1, 0, 0, 0, 0, 0, 1]))
    ((11, 7), True)
    """
    start = check_poses(start_pose, "start_pose", ndim=1)
    goal = check_poses(goal_pose, "goal_pose", ndim=1)
    tau = check_positive(execution_time, "execution_time")
    step = check_positive(dt, "dt")
    T = time_grid(tau, step)
    s, sd = minimum_jerk_phase(T, tau)
    rotvec = quaternion_log(quaternion_product(goal[3:], quaternion_conjugate(start[3:])))
    P = np.empty((len(T), 7))
    P[:, :3] = start[:3] + s[:, None] * (goal[:3] - start[:3])
    P[:, 3:] = quaternion_product(quaternion_exp(s[:, None] * rotvec), start[3:])
    if not return_velocities:
        return T, P
    V = np.empty((len(T), 6))
    V[:, :3] = sd[:, None] * (goal[:3] - start[:3])
    V[:, 3:] = sd[:, None] * rotvec
    return T, P, V


# --- object-frame grasps (dual-arm panel task) ----------------------------------------------


def object_frame_grasp_trajectories(
    object_poses: npt.ArrayLike, grasp_left: npt.ArrayLike, grasp_right: npt.ArrayLike
) -> tuple[np.ndarray, np.ndarray]:
    r"""Poses of two grippers rigidly attached to a moving object, in the base frame.

    .. math:: T_{\text{base,left}}(t) = T_{\text{base,obj}}(t)\, T_{\text{obj,left}}

    Parameters
    ----------
    object_poses : array-like, shape (n_steps, 7) or (7,)
        Object frame in the base frame.
    grasp_left, grasp_right : array-like, shape (7,)
        Grasp poses expressed in the object frame (e.g. from :func:`panel_grasp_poses`).

    Returns
    -------
    left, right : ndarray, shape like ``object_poses``
        Gripper poses in the base frame, quaternions sign-continuous along the trajectory.
    """
    obj = check_poses(object_poses, "object_poses")
    gl = check_poses(grasp_left, "grasp_left", ndim=1)
    gr = check_poses(grasp_right, "grasp_right", ndim=1)
    left = _compose(obj, gl)
    right = _compose(obj, gr)
    for pose in (left, right):
        pose[..., 3:] /= np.linalg.norm(pose[..., 3:], axis=-1, keepdims=True)
        if pose.ndim == 2:
            pose[:, 3:] = _make_continuous(pose[:, 3:])
    return left, right


def panel_grasp_poses(width: float) -> tuple[np.ndarray, np.ndarray]:
    """Grasp poses at the two ends of a panel, in the panel frame.

    The panel frame sits at the panel centre with its y axis along the width. The left gripper
    holds the end at ``y = +width/2`` and the right one the end at ``y = -width/2``; each
    gripper's approach axis (its z axis) points towards the panel centre.

    Returns
    -------
    grasp_left, grasp_right : ndarray, shape (7,)
    """
    half = 0.5 * check_positive(width, "width")
    c = np.sqrt(0.5)
    # rotation by +90° about x maps z to -y (left); by -90° maps z to +y (right)
    left = np.array([0.0, half, 0.0, c, c, 0.0, 0.0])
    right = np.array([0.0, -half, 0.0, c, -c, 0.0, 0.0])
    return left, right


def panel_rotation_demo(
    width: float,
    panel_start_pose: npt.ArrayLike,
    panel_goal_pose: npt.ArrayLike,
    execution_time: float = 1.0,
    dt: float = 0.01,
) -> tuple[np.ndarray, np.ndarray]:
    """Dual-arm demonstration of carrying and rotating a panel held at both ends.

    The panel follows :func:`minimum_jerk_pose_trajectory` from ``panel_start_pose`` to
    ``panel_goal_pose``; the grippers stay at :func:`panel_grasp_poses` in the panel frame.

    Returns
    -------
    T : ndarray, shape (n_steps,)
    Y : ndarray, shape (n_steps, 14)
        ``[pose_left, pose_right]`` per step, the state layout of :class:`DualCartesianDMP`.
    """
    T, panel = minimum_jerk_pose_trajectory(panel_start_pose, panel_goal_pose,
                                            execution_time, dt)
    left, right = object_frame_grasp_trajectories(panel, *panel_grasp_poses(width))
    return T, np.hstack((left, right))
