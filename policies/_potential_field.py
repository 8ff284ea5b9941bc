"""The acceleration field of a 2-D DMP over a grid of positions (for pictures)."""

from __future__ import annotations

from typing import Any

import numpy as np

from mp_gym._checks import check_array, check_int
from mp_gym.policies._coupling import obstacle_avoidance_acceleration_2d
from mp_gym.policies._dmp import dmp_transformation_system

__all__ = ["plot_potential_field_2d", "potential_field_2d"]


def potential_field_2d(dmp: Any, x_range: Any, y_range: Any, n_ticks: int,
                       obstacle: Any = None) -> tuple[np.ndarray, ...]:
    """Accelerations a 2-D DMP produces at its current time over a grid of positions.

    Every grid point has the DMP's current velocity; the forcing term is evaluated at the
    DMP's current time ``dmp.t``.

    Parameters
    ----------
    dmp : DMP
        A DMP with ``n_dims == 2``.
    x_range, y_range : tuple of float
        Bounds of the grid.
    n_ticks : int
        Grid points per axis.
    obstacle : array-like, shape (2,), optional
        Adds the obstacle-avoidance acceleration of Pastor et al. (2009).

    Returns
    -------
    xx, yy : array, shape (n_ticks, n_ticks)
        Grid coordinates.
    ft, ts, ct, acc : array, shape (n_ticks, n_ticks, 2)
        Accelerations of the forcing term, the transformation system, the coupling term and
        their sum.
    """
    n_ticks = check_int(n_ticks, "n_ticks", minimum=1)
    if dmp.n_dims != 2:
        raise ValueError(f"`dmp` must have n_dims == 2; got {dmp.n_dims}")
    xx, yy = np.meshgrid(np.linspace(x_range[0], x_range[1], n_ticks),
                         np.linspace(y_range[0], y_range[1], n_ticks))
    Y = np.stack((xx, yy), axis=-1)
    Yd = np.broadcast_to(dmp.current_yd, Y.shape)
    tau = dmp.execution_time_
    z = dmp.forcing_term.phase(dmp.t)
    ts = dmp_transformation_system(Y, Yd, dmp.alpha_y, dmp.beta_y, dmp.goal_y, dmp.goal_yd,
                                   dmp.goal_ydd, dmp.start_y, z, tau)
    ft = np.broadcast_to(dmp.forcing_term(dmp.t).ravel() / tau**2, ts.shape).copy()
    if obstacle is None:
        ct = np.zeros_like(ts)
    else:
        obstacle = check_array(obstacle, "obstacle", (2,))
        ct = obstacle_avoidance_acceleration_2d(Y, Yd, obstacle)
    return xx, yy, ft, ts, ct, ft + ts + ct


def plot_potential_field_2d(ax: Any, dmp: Any, x_range: Any, y_range: Any, n_ticks: int,
                            obstacle: Any = None, exaggerate_arrows: float = 25.0) -> None:
    """Draw :func:`potential_field_2d` as arrows on a matplotlib axis.

    Total acceleration black, forcing term blue, transformation system green, coupling red;
    the goal a green star, the obstacle a red circle.
    """
    xx, yy, ft, ts, ct, acc = potential_field_2d(dmp, x_range, y_range, n_ticks, obstacle)
    scale = exaggerate_arrows / max(1.0, float(np.abs(acc).max()))
    for field, color in ((ft, "b"), (ts, "g"), (ct, "r"), (acc, "k")):
        ax.quiver(xx, yy, scale * field[..., 0], scale * field[..., 1], color=color,
                  angles="xy", scale_units="xy", scale=max(1.0, n_ticks))
    ax.scatter(*dmp.goal_y, marker="*", color="g", s=100)
    if obstacle is not None:
        ax.scatter(*np.asarray(obstacle), marker="o", color="r", s=100)
    ax.set_xlim(x_range)
    ax.set_ylim(y_range)
