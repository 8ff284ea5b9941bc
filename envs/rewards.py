"""Reward terms: small pure functions, vectorised over leading batch dimensions.

The shaping follows dm_control's ``rewards.tolerance`` (Tassa et al., "DeepMind Control Suite",
2018): 1 inside ``bounds``, decaying with a sigmoid outside so that it equals
``value_at_margin`` at distance ``margin``. Penalties return values ≥ 0 (tasks subtract them
with their weights). Every function accepts scalars or arrays and never mutates its inputs;
the array paths use the scalar paths' operations in the same order (transcendental functions
through :mod:`math`), so a term vectorised over an episode equals the per-step term bit for bit.

>>> float(tolerance(0.0, bounds=(0.0, 0.01), margin=0.1))
1.0
>>> round(float(tolerance(0.11, bounds=(0.0, 0.01), margin=0.1)), 6)
0.1
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import numpy.typing as npt

__all__ = [
    "SIGMOIDS",
    "action_rate_penalty",
    "joint_limit_penalty",
    "quat_angle",
    "tolerance",
    "velocity_limit_penalty",
]

SIGMOIDS = ("gaussian", "linear", "quadratic", "long_tail", "reciprocal")


def _libm(function: Any, x: np.ndarray) -> np.ndarray:
    """``function`` (from :mod:`math`) elementwise: the rounding of the scalar path, so a term
    vectorised over an episode equals the per-step term bit for bit."""
    return np.fromiter(map(function, x.ravel().tolist()), float, x.size).reshape(x.shape)


def _scalar_where(condition: bool, a: float, b: float) -> float:
    return a if condition else b


def _sigmoid(d: Any, value_at_1: float, kind: str, exp: Any = None, where: Any = np.where) -> Any:
    """Map distance in margins ``d >= 0`` to (0, 1] with ``f(0) = 1`` and ``f(1) = value_at_1``.

    One set of operations for both paths: arrays (``exp`` = libm elementwise, ``np.where``) and
    Python floats (:func:`_tolerance_scalar`: ``math.exp``, a conditional expression).
    """
    if kind == "gaussian":
        t = d * math.sqrt(-2.0 * math.log(value_at_1))
        return (exp or (lambda x: _libm(math.exp, x)))(-0.5 * (t * t))
    if kind == "long_tail":
        return 1.0 / (d * d * (1.0 / value_at_1 - 1.0) + 1.0)
    if kind == "reciprocal":
        return 1.0 / (d * (1.0 / value_at_1 - 1.0) + 1.0)
    if kind == "linear":
        scaled = d * (1.0 - value_at_1)
        return where(scaled < 1.0, 1.0 - scaled, 0.0)
    if kind == "quadratic":
        scaled = d * math.sqrt(1.0 - value_at_1)
        return where(scaled < 1.0, 1.0 - scaled * scaled, 0.0)
    raise ValueError(f"`sigmoid` must be one of {', '.join(map(repr, SIGMOIDS))}; got {kind!r}")


def tolerance(
    x: npt.ArrayLike,
    bounds: tuple[float, float] = (0.0, 0.0),
    margin: float = 0.0,
    sigmoid: str = "gaussian",
    value_at_margin: float = 0.1,
) -> np.ndarray:
    """1 where ``bounds[0] <= x <= bounds[1]``, a sigmoid of the distance outside.

    Parameters
    ----------
    x : array-like
        Quantity (e.g. a distance), any shape.
    bounds : (float, float)
        Interval with reward 1.
    margin : float
        Distance outside ``bounds`` at which the reward equals ``value_at_margin``;
        0 gives an indicator of the interval.
    sigmoid : str
        One of :data:`SIGMOIDS`.
    value_at_margin : float
        In (0, 1).
    """
    lower, upper = bounds
    if isinstance(x, float):  # scalar fast path for the per-step env code (same values)
        return _tolerance_scalar(x, lower, upper, margin, sigmoid, value_at_margin)
    if lower > upper:
        raise ValueError(f"`bounds` must satisfy lower <= upper; got {bounds}")
    if margin < 0:
        raise ValueError(f"`margin` must be >= 0; got {margin}")
    if not 0.0 < value_at_margin < 1.0:
        raise ValueError(f"`value_at_margin` must be in (0, 1); got {value_at_margin}")
    x = np.asarray(x, dtype=float)
    inside = (lower <= x) & (x <= upper)
    if margin == 0:
        return np.where(inside, 1.0, 0.0)
    distance = np.where(x < lower, lower - x, x - upper) / margin
    return np.where(inside, 1.0, _sigmoid(np.where(inside, 0.0, distance), value_at_margin,
                                          sigmoid))


def _tolerance_scalar(
    x: float, lower: float, upper: float, margin: float, kind: str, value_at_1: float
) -> float:
    if lower > upper or margin < 0 or not 0.0 < value_at_1 < 1.0:
        return float(tolerance(np.float64(x), (lower, upper), margin, kind, value_at_1))
    if lower <= x <= upper:
        return 1.0
    if margin == 0:
        return 0.0
    d = (lower - x if x < lower else x - upper) / margin
    return _sigmoid(d, value_at_1, kind, math.exp, _scalar_where)


def quat_angle(q1: npt.ArrayLike, q2: npt.ArrayLike) -> np.ndarray:
    """Rotation angle (rad, in [0, π]) between unit quaternions (..., 4), either sign.

    Two lists of 4 floats take a scalar fast path (same value, returns a float).
    """
    if isinstance(q1, list) and isinstance(q2, list):
        dot = abs(q1[0] * q2[0] + q1[1] * q2[1] + q1[2] * q2[2] + q1[3] * q2[3])
        return 2.0 * math.acos(min(dot, 1.0))
    q1, q2 = np.asarray(q1, dtype=float), np.asarray(q2, dtype=float)
    dot = np.abs(q1[..., 0] * q2[..., 0] + q1[..., 1] * q2[..., 1] + q1[..., 2] * q2[..., 2]
                 + q1[..., 3] * q2[..., 3])  # the scalar path's order of operations
    return 2.0 * _libm(math.acos, np.minimum(dot, 1.0))


def joint_limit_penalty(
    q: npt.ArrayLike, low: npt.ArrayLike, high: npt.ArrayLike, margin: float = 0.1
) -> np.ndarray:
    """Sum over joints of the squared intrusion (rad²) into the band ``margin`` inside the limits.

    .. math:: \\sum_j \\max(0, m - (q_j - l_j))^2 + \\max(0, m - (h_j - q_j))^2
    """
    q = np.asarray(q, dtype=float)
    below = np.maximum(0.0, margin - (q - low))
    above = np.maximum(0.0, margin - (high - q))
    return np.sum(below**2 + above**2, axis=-1)


def velocity_limit_penalty(
    qd: npt.ArrayLike, vmax: npt.ArrayLike, fraction: float = 0.9
) -> np.ndarray:
    """Sum over joints of ``max(0, |q̇_j|/v_j − fraction)²`` (dimensionless)."""
    ratio = np.abs(np.asarray(qd, dtype=float)) / np.asarray(vmax, dtype=float)
    return np.sum(np.maximum(0.0, ratio - fraction) ** 2, axis=-1)


def action_rate_penalty(action: npt.ArrayLike, previous: npt.ArrayLike) -> np.ndarray:
    """Squared norm of the action change between two control steps (a jerk proxy)."""
    diff = np.asarray(action, dtype=float) - np.asarray(previous, dtype=float)
    return np.sum(diff**2, axis=-1)
