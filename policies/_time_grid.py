"""The time grid on which ``open_loop`` samples a primitive."""

from __future__ import annotations

import math

import numpy as np

__all__ = ["time_grid"]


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
