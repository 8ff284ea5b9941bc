"""Preprocessing of recorded pose demonstrations before imitation.

Recorded demonstrations (teleoperation, kinesthetic teaching, motion capture) come with
uneven time stamps, sensor noise, quaternion sign flips and still segments before and after
the movement. These functions fix each of those, for pose arrays of one arm (n_steps, 7) or
several arms side by side (n_steps, 7 k), quaternions w-first. Inputs are never modified.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import numpy.typing as npt
from scipy.ndimage import gaussian_filter1d

from mp_gym._checks import check_array, check_positive
from mp_gym.policies._imitation import check_demonstration
from mp_gym.policies._pose import (
    _make_continuous,
    angular_velocities,
    check_quaternions,
    quaternion_conjugate,
    quaternion_exp,
    quaternion_log,
    quaternion_product,
)
from mp_gym.policies._time_grid import time_grid

__all__ = [
    "align_demonstrations",
    "make_quaternions_continuous",
    "resample_poses",
    "smooth_poses",
    "trim_still_segments",
]


def _check_pose_demo(T: npt.ArrayLike, P: npt.ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    P_arr = check_array(P, "P", ndim=2)
    if P_arr.shape[1] % 7 != 0 or P_arr.shape[1] == 0:
        raise ValueError("`P` must have shape (n_steps, 7 k): k poses (x, y, z, qw, qx, qy, "
                         f"qz) per step; got {P_arr.shape}")
    T, P_arr = check_demonstration(T, P_arr, P_arr.shape[1])
    for k in range(P_arr.shape[1] // 7):
        sl = slice(7 * k + 3, 7 * k + 7)
        P_arr[:, sl] = check_quaternions(P_arr[:, sl], f"P[:, {sl.start}:{sl.stop}]")
    return T, P_arr


def _quaternion_slices(P: np.ndarray) -> list[slice]:
    return [slice(7 * k + 3, 7 * k + 7) for k in range(P.shape[1] // 7)]


def _position_columns(P: np.ndarray) -> list[int]:
    return [7 * k + i for k in range(P.shape[1] // 7) for i in range(3)]


def make_quaternions_continuous(P: npt.ArrayLike) -> np.ndarray:
    """Flip quaternion signs so that consecutive quaternions have a non-negative dot product.

    ``q`` and ``-q`` are the same rotation; a recorded stream may switch between them, which
    breaks interpolation and filtering (not the DMP imitation, which is sign invariant).
    The first sample keeps its sign.

    Parameters
    ----------
    P : array-like, shape (n_steps, 7 k)
        Poses of k arms per step.

    Returns
    -------
    P : ndarray, shape (n_steps, 7 k)
    """
    _, P = _check_pose_demo(np.arange(len(np.asarray(P))), P)
    for sl in _quaternion_slices(P):
        P[:, sl] = _make_continuous(P[:, sl])
    return P


def _interpolate(T: np.ndarray, P: np.ndarray, T_new: np.ndarray) -> np.ndarray:
    # positions linearly, orientations by slerp between the neighbouring samples
    out = np.empty((len(T_new), P.shape[1]))
    for c in _position_columns(P):
        out[:, c] = np.interp(T_new, T, P[:, c])
    idx = np.clip(np.searchsorted(T, T_new, side="right") - 1, 0, len(T) - 2)
    u = np.clip((T_new - T[idx]) / (T[idx + 1] - T[idx]), 0.0, 1.0)[:, None]
    for sl in _quaternion_slices(P):
        q0, q1 = P[idx, sl], P[idx + 1, sl]
        rel = quaternion_log(quaternion_product(quaternion_conjugate(q0), q1))
        out[:, sl] = quaternion_product(q0, quaternion_exp(u * rel))
        out[:, sl] = _make_continuous(out[:, sl])
    return out


def resample_poses(T: npt.ArrayLike, P: npt.ArrayLike, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Resample a pose demonstration on a uniform time base starting at 0.

    Positions are interpolated linearly, orientations by slerp (short way) between the two
    neighbouring samples.

    Parameters
    ----------
    T : array-like, shape (n_steps,)
        Strictly increasing, possibly uneven time stamps.
    P : array-like, shape (n_steps, 7 k)
        Poses of k arms per step.
    dt : float
        New step; the last step ends exactly at the demonstration's duration.

    Returns
    -------
    T_new : ndarray, shape (n_new,)
        ``time_grid(T[-1] - T[0], dt)``.
    P_new : ndarray, shape (n_new, 7 k)
    """
    T, P = _check_pose_demo(T, P)
    step = check_positive(dt, "dt")
    T_new = time_grid(T[-1] - T[0], step)
    return T_new, _interpolate(T - T[0], P, T_new)


def smooth_poses(P: npt.ArrayLike, sigma: float) -> np.ndarray:
    r"""Gaussian smoothing of a uniformly sampled pose trajectory.

    Positions are filtered with a Gaussian kernel of ``sigma`` samples. Orientations are
    filtered in the tangent space of the first sample: :math:`r_t = \operatorname{Log}(\bar
    q_0 \otimes q_t)` is filtered and mapped back with :math:`q_0 \otimes \operatorname{Exp}
    (r_t)` (exact for rotations about a fixed axis, a good approximation while the demo
    rotates by less than π from its start). Ends are handled by reflection
    (``scipy.ndimage.gaussian_filter1d``, mode ``"nearest"``).

    Parameters
    ----------
    P : array-like, shape (n_steps, 7 k)
    sigma : float
        Standard deviation of the kernel in samples, > 0.

    Returns
    -------
    P_smooth : ndarray, shape (n_steps, 7 k)
    """
    _, P = _check_pose_demo(np.arange(len(np.asarray(P))), P)
    sigma = check_positive(sigma, "sigma")
    out = P.copy()
    cols = _position_columns(P)
    out[:, cols] = gaussian_filter1d(P[:, cols], sigma, axis=0, mode="nearest")
    for sl in _quaternion_slices(P):
        q0 = P[0, sl]
        r = quaternion_log(quaternion_product(quaternion_conjugate(q0), P[:, sl]))
        r = gaussian_filter1d(r, sigma, axis=0, mode="nearest")
        out[:, sl] = _make_continuous(quaternion_product(q0, quaternion_exp(r)))
    return out


def trim_still_segments(
    T: npt.ArrayLike, P: npt.ArrayLike, linear_speed: float = 1e-3,
    angular_speed: float = 1e-2,
) -> tuple[np.ndarray, np.ndarray]:
    """Remove the still samples before the movement starts and after it ends.

    A sample is still when every arm moves slower than ``linear_speed`` (m/s) and rotates
    slower than ``angular_speed`` (rad/s). One still sample is kept at each end, so the
    trimmed demonstration starts and ends at rest; the times are shifted to start at 0.

    Parameters
    ----------
    T : array-like, shape (n_steps,)
    P : array-like, shape (n_steps, 7 k)
    linear_speed, angular_speed : float, optional
        Thresholds, > 0.

    Returns
    -------
    T_trimmed : ndarray, shape (n_kept,)
    P_trimmed : ndarray, shape (n_kept, 7 k)

    Raises
    ------
    ValueError
        If the whole demonstration is still.
    """
    T, P = _check_pose_demo(T, P)
    v_max = check_positive(linear_speed, "linear_speed")
    w_max = check_positive(angular_speed, "angular_speed")
    moving = np.zeros(len(T), dtype=bool)
    for k in range(P.shape[1] // 7):
        v = np.linalg.norm(np.gradient(P[:, 7 * k:7 * k + 3], T, axis=0), axis=1)
        w = np.linalg.norm(angular_velocities(T, P[:, 7 * k + 3:7 * k + 7]), axis=1)
        moving |= (v > v_max) | (w > w_max)
    index = np.flatnonzero(moving)
    if index.size == 0:
        raise ValueError("the demonstration never moves faster than `linear_speed`="
                         f"{v_max:g} m/s or `angular_speed`={w_max:g} rad/s")
    first, last = max(index[0] - 1, 0), min(index[-1] + 1, len(T) - 1)
    return T[first:last + 1] - T[first], P[first:last + 1]


def align_demonstrations(
    demonstrations: Sequence[tuple[npt.ArrayLike, npt.ArrayLike]],
    n_steps: int = 101,
    duration: float | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Bring several demonstrations onto one time base by linear time normalisation.

    Each demonstration ``(T_i, P_i)`` is mapped to normalised time
    ``(T_i - T_i[0]) / (T_i[-1] - T_i[0])`` and resampled at ``n_steps`` equally spaced
    phases (positions linearly, orientations by slerp); the result is expressed in seconds
    of ``duration`` (default: the mean duration of the demonstrations). Trim still segments
    first (:func:`trim_still_segments`) so that the movements start and end together.

    Parameters
    ----------
    demonstrations : sequence of (T, P)
        ``T`` shape (n_i,), ``P`` shape (n_i, 7 k), the same k for all.
    n_steps : int, optional
        Samples of the common time base, >= 3.
    duration : float, optional
        Duration of the common time base, > 0.

    Returns
    -------
    T : ndarray, shape (n_steps,)
    Ps : ndarray, shape (n_demos, n_steps, 7 k)
        Quaternions of every demonstration continuous in time and with the sign of the
        first demonstration's first sample.
    """
    if len(demonstrations) == 0:
        raise ValueError("`demonstrations` must contain at least one (T, P) pair")
    checked = [_check_pose_demo(T, P) for T, P in demonstrations]
    widths = {P.shape[1] for _, P in checked}
    if len(widths) != 1:
        raise ValueError(f"all demonstrations must have the same number of columns; got "
                         f"{sorted(widths)}")
    if isinstance(n_steps, bool) or not isinstance(n_steps, int | np.integer) or n_steps < 3:
        raise ValueError(f"`n_steps` must be an integer >= 3; got {n_steps!r}")
    durations = np.array([T[-1] - T[0] for T, _ in checked])
    tau = float(durations.mean()) if duration is None else check_positive(duration, "duration")
    phases = np.linspace(0.0, 1.0, n_steps)
    Ps = np.stack([_interpolate((T - T[0]) / (T[-1] - T[0]), P, phases) for T, P in checked])
    for sl in _quaternion_slices(Ps[0]):
        reference = Ps[0, 0, sl]
        for P in Ps:
            if P[0, sl] @ reference < 0.0:
                P[:, sl] *= -1.0
    return phases * tau, Ps
