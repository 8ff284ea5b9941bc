"""The time grid on which ``open_loop`` samples a primitive."""

from __future__ import annotations

import math

import numpy as np

__all__ = ["MAX_TIME_SAMPLES", "check_time_grid", "time_grid"]

#: Largest number of samples ``execution_time / dt`` (or ``run_t / dt``) a primitive accepts:
#: 10 million samples of a 14-D pose are 1.1 GB, beyond any real movement.
MAX_TIME_SAMPLES = 10_000_000


def check_time_grid(duration: float, dt: float, what: str = "execution_time") -> None:
    """Reject ``dt > duration`` and more than :data:`MAX_TIME_SAMPLES` samples.

    Both checks run at construction, when ``dt_`` or ``execution_time_`` change, when a
    primitive is loaded from a file (loading constructs it) and in ``open_loop``.

    Raises
    ------
    ValueError
        Naming both values.
    """
    if dt > duration:
        raise ValueError(f"`dt` must not exceed `{what}`; got dt={dt}, {what}={duration}")
    if duration / dt > MAX_TIME_SAMPLES:
        raise ValueError(
            f"`{what}` / `dt` must be <= {MAX_TIME_SAMPLES} samples; got {what}={duration}, "
            f"dt={dt} ({duration / dt:.3g} samples)")


def time_grid(run_t: float, dt: float, start_t: float = 0.0) -> np.ndarray:
    """Times at which ``open_loop`` reports the state, the same as repeated ``step()`` calls.

    The times are accumulated exactly as ``step()`` accumulates them (``t += dt``), so a
    stepwise rollout reproduces ``open_loop`` bit for bit. When ``run_t - start_t`` is not a
    multiple of ``dt`` one last, shorter step ends exactly at ``run_t`` (the old library's
    ``np.arange(0, run_t + dt, dt)`` sometimes gave one sample too many or too few).

    Parameters
    ----------
    run_t : float
        Last time.
    dt : float
        Step size, > 0.
    start_t : float, optional
        First time.

    Returns
    -------
    T : array, shape (n_steps,)
    """
    span = run_t - start_t
    if span / dt > MAX_TIME_SAMPLES:
        raise ValueError(f"`run_t` / `dt` must be <= {MAX_TIME_SAMPLES} samples; got "
                         f"run_t={run_t}, dt={dt}")
    n_full = math.floor(span / dt + 1e-9)
    T = np.empty(n_full + 1)
    t = start_t
    T[0] = t
    for i in range(1, n_full + 1):
        t = t + dt
        T[i] = t
    if span - n_full * dt > 1e-9 * dt:
        T = np.append(T, run_t)
    return T
