"""Plotting helpers for trajectories and trajectory distributions (matplotlib, Agg-safe).

Every function builds on a :class:`matplotlib.figure.Figure` (never pyplot's global state), so it
works headless and in threads; save with ``fig.savefig(path)``. Pass ``fig`` to draw into an
existing figure created by one of these functions.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import numpy.typing as npt
from matplotlib.figure import Figure

from mp_gym._checks import check_array, check_int, check_positive

__all__ = ["plot_distribution", "plot_pose_trajectories_3d", "plot_trajectories"]


def _rows(fig: Figure | None, n_dims: int, width: float = 6.0) -> tuple[Figure, list]:
    if fig is None:
        fig = Figure(figsize=(width, 1.6 * n_dims + 0.6), constrained_layout=True)
    axes = fig.axes
    if len(axes) != n_dims:
        if axes:
            raise ValueError(f"`fig` has {len(axes)} axes; expected one per dimension "
                             f"({n_dims})")
        axes = list(np.atleast_1d(fig.subplots(n_dims, 1, sharex=True, squeeze=False)[:, 0]))
    return fig, list(axes)


def _label_rows(axes: list, dim_names: Sequence[str] | None, legend: bool) -> None:
    """Y labels of the rows (``dim_names`` or ``y[d]``), the time axis, the legend."""
    for d, ax in enumerate(axes):
        ax.set_ylabel(dim_names[d] if dim_names is not None else f"y[{d}]")
    axes[-1].set_xlabel("t [s]")
    if legend:
        axes[0].legend(loc="best", fontsize="small")


def plot_trajectories(
    T: npt.ArrayLike,
    Ys: npt.ArrayLike,
    fig: Figure | None = None,
    labels: Sequence[str] | None = None,
    dim_names: Sequence[str] | None = None,
    **line_kwargs: object,
) -> Figure:
    """Trajectories in rows, one row per dimension.

    Parameters
    ----------
    T : array-like, shape (n_steps,)
    Ys : array-like, shape (n_steps, n_dims) or (n_trajectories, n_steps, n_dims)
    fig : Figure, optional
        Draw into this figure (it must have one axis per dimension or none).
    labels : sequence of str, optional
        One legend entry per trajectory.
    dim_names : sequence of str, optional
        Y-axis labels.
    **line_kwargs
        Passed to ``Axes.plot`` (``color``, ``alpha``, ``lw`` ...).

    Returns
    -------
    fig : Figure
    """
    T = check_array(T, "T", (None,))
    Ys = check_array(Ys, "Ys", finite=False)
    if Ys.ndim == 2:
        Ys = Ys[None]
    if Ys.ndim != 3 or Ys.shape[1] != len(T):
        raise ValueError(f"`Ys` must have shape ({len(T)}, n_dims) or (n, {len(T)}, n_dims); "
                         f"got {Ys.shape}")
    fig, axes = _rows(fig, Ys.shape[2])
    for k, Y in enumerate(Ys):
        label = labels[k] if labels is not None else None
        for d, ax in enumerate(axes):
            ax.plot(T, Y[:, d], label=label if d == 0 else None, **line_kwargs)
    _label_rows(axes, dim_names, legend=labels is not None)
    return fig


def plot_distribution(
    T: npt.ArrayLike,
    mean: npt.ArrayLike,
    std: npt.ArrayLike,
    fig: Figure | None = None,
    n_std: Sequence[float] = (1.0, 2.0),
    color: str = "C0",
    label: str | None = None,
    dim_names: Sequence[str] | None = None,
) -> Figure:
    """Mean with shaded standard-deviation bands, one row per dimension.

    Parameters
    ----------
    T : array-like, shape (n_steps,)
    mean, std : array-like, shape (n_steps, n_dims)
        E.g. ``promp.mean_trajectory(T)`` and ``np.sqrt(promp.var_trajectory(T))``.
    fig : Figure, optional
    n_std : sequence of float, optional (default: (1, 2))
        Band half-widths in standard deviations (lighter for wider bands).
    color : str, optional
    label : str, optional
    dim_names : sequence of str, optional

    Returns
    -------
    fig : Figure
    """
    T = check_array(T, "T", (None,))
    mean = check_array(mean, "mean", (len(T), None))
    std = check_array(std, "std", mean.shape)
    if np.any(std < 0):
        raise ValueError("`std` must be >= 0")
    widths = sorted(check_positive(k, "n_std") for k in n_std)
    fig, axes = _rows(fig, mean.shape[1])
    for d, ax in enumerate(axes):
        for i, k in enumerate(reversed(widths)):
            ax.fill_between(T, mean[:, d] - k * std[:, d], mean[:, d] + k * std[:, d],
                            color=color, alpha=0.15 + 0.15 * i, lw=0)
        ax.plot(T, mean[:, d], color=color, label=label if d == 0 else None)
    _label_rows(axes, dim_names, legend=label is not None)
    return fig


def plot_pose_trajectories_3d(
    Ps: npt.ArrayLike,
    fig: Figure | None = None,
    n_frames: int = 5,
    s: float = 0.05,
    labels: Sequence[str] | None = None,
) -> Figure:
    """Pose trajectories in 3-D with coordinate frames (pytransform3d).

    Parameters
    ----------
    Ps : array-like, shape (n_steps, 7) or (n_trajectories, n_steps, 7)
        Poses ``(x, y, z, qw, qx, qy, qz)``; quaternions are normalised for drawing.
    fig : Figure, optional
        Draw into the first (3-D) axis of this figure.
    n_frames : int, optional (default: 5)
        Frames drawn per trajectory.
    s : float, optional (default: 0.05)
        Length of the frame axes.
    labels : sequence of str, optional

    Returns
    -------
    fig : Figure
    """
    from pytransform3d.trajectories import plot_trajectory

    Ps = check_array(Ps, "Ps")
    if Ps.ndim == 2:
        Ps = Ps[None]
    if Ps.ndim != 3 or Ps.shape[2] != 7:
        raise ValueError(f"`Ps` must have shape (n_steps, 7) or (n, n_steps, 7) "
                         f"(x, y, z, qw, qx, qy, qz); got {Ps.shape}")
    n_frames = check_int(n_frames, "n_frames", minimum=1)
    s = check_positive(s, "s")
    if fig is None:
        fig = Figure(figsize=(6.0, 5.0), constrained_layout=True)
    ax = fig.axes[0] if fig.axes else fig.add_subplot(projection="3d")
    for k, P in enumerate(Ps):
        label = labels[k] if labels is not None else None
        plot_trajectory(ax=ax, P=P, n_frames=n_frames, s=s, label=label, show_direction=False,
                        c=f"C{k % 10}")
    lo, hi = Ps[..., :3].min(axis=(0, 1)), Ps[..., :3].max(axis=(0, 1))
    centre, half = 0.5 * (lo + hi), 0.5 * max(float((hi - lo).max()), 2 * s) + s
    ax.set_xlim(centre[0] - half, centre[0] + half)
    ax.set_ylim(centre[1] - half, centre[1] + half)
    ax.set_zlim(centre[2] - half, centre[2] + half)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")
    if labels is not None:
        ax.legend(loc="best", fontsize="small")
    return fig
