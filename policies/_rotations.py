"""The project's one NumPy rotation module: w-first unit quaternions, batched over leading axes.

Quaternions are ``(qw, qx, qy, qz)`` as in MuJoCo and pytransform3d. Every function takes and
returns arrays of shape ``(..., 4)`` (rotation vectors ``(..., 3)``), broadcasts its arguments,
checks nothing (callers validate at their public boundary) and never modifies its input.
``envs/``, the glue in ``mp_gym/`` and ``policies/`` all import from here; the compiled kernels
share one C header (``policies/_quaternion.pxd``) with the same conventions and small-angle
thresholds (:data:`SMALL_ANGLE`).

The minimum-jerk polynomial lives beside it (:func:`minimum_jerk`): every minimum-jerk profile
in the project (positions, phases, slerp parameters) is this one function of normalised time.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

__all__ = [
    "SMALL_ANGLE",
    "minimum_jerk",
    "quaternion_angle",
    "quaternion_conjugate",
    "quaternion_exp",
    "quaternion_log",
    "quaternion_product",
    "quaternion_slerp",
]

SMALL_ANGLE = 1e-8
"""Below this vector norm (rad) the log/exp use their series expansions (exact to rounding)."""

_CONJUGATE = np.array([1.0, -1.0, -1.0, -1.0])


def quaternion_product(p: npt.ArrayLike, q: npt.ArrayLike) -> np.ndarray:
    r"""Hamilton product :math:`p \otimes q` of w-first quaternions, shape (..., 4)."""
    p = np.asarray(p, dtype=float)
    q = np.asarray(q, dtype=float)
    pw, pv = p[..., :1], p[..., 1:]
    qw, qv = q[..., :1], q[..., 1:]
    w = pw * qw - np.sum(pv * qv, axis=-1, keepdims=True)
    v = pw * qv + qw * pv + np.cross(pv, qv)
    return np.concatenate((w, v), axis=-1)


def quaternion_conjugate(q: npt.ArrayLike) -> np.ndarray:
    """Conjugate (the inverse of a unit quaternion), shape (..., 4)."""
    return np.asarray(q, dtype=float) * _CONJUGATE


def quaternion_log(q: npt.ArrayLike) -> np.ndarray:
    r"""Rotation vector of unit quaternions, shape (..., 4) → (..., 3), taking the short way.

    .. math:: \operatorname{Log}(q) = 2 \operatorname{atan2}(\|v\|, |w|)\,
              \operatorname{sign}(w)\, v / \|v\|

    so the angle lies in [0, π] (``q`` and ``-q`` give the same vector); Solà, "Quaternion
    kinematics for the error-state Kalman filter" (2017), eq. (105).
    """
    q = np.asarray(q, dtype=float)
    w = q[..., 0]
    v = q[..., 1:]
    s = np.linalg.norm(v, axis=-1)
    sign = np.where(w < 0.0, -1.0, 1.0)
    angle = 2.0 * np.arctan2(s, np.abs(w))
    # angle / s -> 2 / |w| as s -> 0 (first-order series, exact to rounding below SMALL_ANGLE)
    safe = s > SMALL_ANGLE
    scale = np.where(safe, angle / np.where(safe, s, 1.0), 2.0 / np.maximum(np.abs(w), 1e-300))
    return (sign * scale)[..., None] * v


def quaternion_exp(r: npt.ArrayLike) -> np.ndarray:
    r"""Unit quaternion of rotation vectors, shape (..., 3) → (..., 4) (inverse of the log).

    .. math:: \operatorname{Exp}(r) = (\cos(\|r\|/2),\ \sin(\|r\|/2)\, r / \|r\|)
    """
    r = np.asarray(r, dtype=float)
    angle = np.linalg.norm(r, axis=-1)
    half = 0.5 * angle
    # sin(a/2)/a -> 1/2 - a^2/48 for small a
    small = angle < SMALL_ANGLE
    scale = np.where(small, 0.5 - angle**2 / 48.0, np.sin(half) / np.where(small, 1.0, angle))
    return np.concatenate((np.cos(half)[..., None], scale[..., None] * r), axis=-1)


def quaternion_angle(q1: npt.ArrayLike, q2: npt.ArrayLike) -> np.ndarray:
    r"""Rotation angle (rad, in [0, π]) between unit quaternions (..., 4), either sign.

    .. math:: \theta = 2 \arccos \min(|\langle q_1, q_2 \rangle|, 1)
    """
    dot = np.abs(np.sum(np.asarray(q1, dtype=float) * np.asarray(q2, dtype=float), axis=-1))
    return 2.0 * np.arccos(np.minimum(dot, 1.0))


def quaternion_slerp(q0: npt.ArrayLike, q1: npt.ArrayLike, s: npt.ArrayLike) -> np.ndarray:
    r"""Spherical linear interpolation along the shorter arc (Shoemake 1985).

    .. math:: q(s) = \operatorname{Exp}\big(s \operatorname{Log}(q_1 \otimes \bar q_0)\big)
              \otimes q_0

    Parameters
    ----------
    q0, q1 : array-like, shape (..., 4)
        Unit quaternions (the sign of ``q1`` does not matter).
    s : array-like, shape (...) or (n,)
        Interpolation parameters; with one pair of quaternions of shape (4,) and ``s`` of shape
        (n,) the result has shape (n, 4).

    Returns
    -------
    q : ndarray, shape broadcast(q0, q1, s[..., None])
        Unit quaternions; ``s = 0`` gives ``q0`` and ``s = 1`` gives ``±q1``.
    """
    q0 = np.asarray(q0, dtype=float)
    delta = quaternion_log(quaternion_product(q1, quaternion_conjugate(q0)))
    s = np.asarray(s, dtype=float)[..., None]
    return quaternion_product(quaternion_exp(s * delta), q0)


def minimum_jerk(u: npt.ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    r"""The minimum-jerk polynomial and its first two derivatives (Flash and Hogan 1985).

    .. math:: s = 10u^3 - 15u^4 + 6u^5,\quad
              \frac{ds}{du} = 30u^2(1-u)^2,\quad
              \frac{d^2s}{du^2} = 60u - 180u^2 + 120u^3

    with :math:`u` clipped to [0, 1] (at rest before and after the movement). Divide the
    derivatives by :math:`\tau` and :math:`\tau^2` for time derivatives.

    Returns
    -------
    s, ds, dds : ndarray, shape like ``u``
    """
    u = np.clip(np.asarray(u, dtype=float), 0.0, 1.0)
    s = u**3 * (10.0 - 15.0 * u + 6.0 * u**2)
    ds = 30.0 * u**2 * (1.0 - u) ** 2
    dds = u * (60.0 - 180.0 * u + 120.0 * u**2)
    return s, ds, dds
