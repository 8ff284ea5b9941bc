"""Learning-curve plot of an optimisation run (matplotlib's Figure API, no pyplot state)."""

from __future__ import annotations

import os
from collections.abc import Sequence
from typing import Any

import numpy as np

__all__ = ["plot_learning_curve", "save_learning_curve"]


def plot_learning_curve(history: Sequence[Any], *, title: str = "") -> Any:
    """Returns and success rate against episodes.

    Parameters
    ----------
    history : sequence of GenerationStats (or dicts with the same keys)
        Per-generation statistics of :func:`mp_gym.optimize.optimize`.
    title : str, optional

    Returns
    -------
    matplotlib.figure.Figure
        Not attached to pyplot (safe with the Agg backend and in threads).
    """
    from matplotlib.figure import Figure

    rows = [h._asdict() if hasattr(h, "_asdict") else dict(h) for h in history]
    fig = Figure(figsize=(6.4, 3.6), layout="constrained")
    ax = fig.add_subplot()
    if rows:
        episodes = np.array([r["n_episodes"] for r in rows])
        ax.plot(episodes, [r["mean_return"] for r in rows], label="mean return", color="C0",
                alpha=0.6)
        ax.plot(episodes, [r["best_return"] for r in rows], label="best return", color="C0")
        ax.plot(episodes, [r["best_so_far_return"] for r in rows], label="best so far",
                color="C2", linestyle="--")
        success = ax.twinx()
        success.plot(episodes, [r["best_success_rate"] for r in rows], color="C1",
                     label="success rate (best)")
        success.set_ylim(-0.05, 1.05)
        success.set_ylabel("success rate", color="C1")
    ax.set_xlabel("episodes")
    ax.set_ylabel("return")
    ax.legend(loc="lower right", fontsize="small")
    ax.set_title(title)
    return fig


def save_learning_curve(history: Sequence[Any], path: str | os.PathLike[str], *,
                        title: str = "", dpi: int = 100) -> None:
    """Write :func:`plot_learning_curve` as a PNG (or any format matplotlib knows)."""
    fig = plot_learning_curve(history, title=title)
    fig.savefig(os.fspath(path), dpi=dpi)
