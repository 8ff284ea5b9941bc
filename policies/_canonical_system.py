"""Canonical system of discrete DMPs: the phase variable z(t)."""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from mp_gym._checks import check_real

__all__ = ["canonical_system_alpha", "phase"]


def canonical_system_alpha(goal_z: float, goal_t: float, start_t: float) -> float:
    r"""Return :math:`\alpha_z` such that the phase reaches ``goal_z`` at ``goal_t``.

    The canonical system :math:`\tau \dot{z} = -\alpha_z z` with :math:`z(t_0) = 1`
    (Ijspeert et al. 2013, eq. 2.2) has the closed-form solution
    :math:`z(t) = \exp(-\alpha_z (t - t_0) / \tau)` with :math:`\tau = t_g - t_0`, so
    :math:`z(t_g) = g_z` gives :math:`\alpha_z = -\ln g_z`.

    Parameters
    ----------
    goal_z : float
        Phase at the end of the movement, in (0, 1].
    goal_t : float
        Time at the end of the movement, > ``start_t``.
    start_t : float
        Time at the start of the movement.

    Returns
    -------
    alpha_z : float

    Examples
    --------
    >>> round(canonical_system_alpha(0.01, 1.0, 0.0), 6)
    4.60517
    """
    goal_z = check_real(goal_z, "goal_z")
    goal_t = check_real(goal_t, "goal_t")
    start_t = check_real(start_t, "start_t")
    if goal_z <= 0.0:
        raise ValueError(f"Final phase must be > 0! `goal_z` got {goal_z}")
    if start_t >= goal_t:
        raise ValueError(
            f"Goal must be chronologically after start! `goal_t` must be after `start_t`; "
            f"got goal_t={goal_t}, start_t={start_t}"
        )
    return float(-math.log(goal_z))


def phase(
    t: npt.ArrayLike, alpha: float, goal_t: float, start_t: float
) -> np.ndarray | float:
    r"""Map time to phase, :math:`z(t) = \exp(-\alpha (t - t_0) / (t_g - t_0))`.

    Parameters
    ----------
    t : float or array-like, shape (n_steps,)
        Time(s). The caller's array is never modified.
    alpha : float
        :math:`\alpha_z` of the canonical system.
    goal_t, start_t : float
        End and start of the movement.

    Returns
    -------
    z : float or array, shape (n_steps,)
    """
    execution_time = goal_t - start_t
    if execution_time <= 0.0:
        raise ValueError(
            f"`goal_t` must be after `start_t`; got goal_t={goal_t}, start_t={start_t}"
        )
    t_array = np.asarray(t, dtype=np.float64)
    z = np.exp(-alpha * (t_array - start_t) / execution_time)
    return float(z) if z.ndim == 0 else z
