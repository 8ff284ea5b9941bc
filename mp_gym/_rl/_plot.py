"""Learning-curve plot of an RL run (matplotlib's Figure API, no pyplot state)."""

from __future__ import annotations

import os
from collections.abc import Sequence
from typing import Any

__all__ = ["plot_rl_learning_curve", "save_rl_learning_curve"]


def plot_rl_learning_curve(history: Sequence[dict[str, Any]], *, title: str = "",
                           x: str = "episodes") -> Any:
    """Held-out success rate and return against training episodes (or ``x="timesteps"``).

    Parameters
    ----------
    history : sequence of dict
        Rows of :class:`~mp_gym._rl._callbacks.RunMonitor` (``results.json``'s ``history``).
    title : str, optional
    x : {"episodes", "timesteps"}

    Returns
    -------
    matplotlib.figure.Figure
    """
    from matplotlib.figure import Figure

    fig = Figure(figsize=(6.4, 3.6), layout="constrained")
    ax = fig.add_subplot()
    if history:
        xs = [row[x] for row in history]
        ax.plot(xs, [row["mean_return"] for row in history], color="C0", marker=".",
                label="held-out mean return")
        train = [(xv, row["train_mean_return"]) for xv, row in zip(xs, history, strict=True)
                 if row.get("train_mean_return") is not None]
        if train:
            ax.plot(*zip(*train, strict=True), color="C0", alpha=0.4, linestyle="--",
                    label="training return (with noise)")
        success = ax.twinx()
        success.plot(xs, [row["success_rate"] for row in history], color="C1", marker=".",
                     label="held-out success rate")
        success.set_ylim(-0.05, 1.05)
        success.set_ylabel("success rate", color="C1")
    ax.set_xlabel("training " + x)
    ax.set_ylabel("return")
    ax.legend(loc="lower right", fontsize="small")
    ax.set_title(title)
    return fig


def save_rl_learning_curve(history: Sequence[dict[str, Any]], path: str | os.PathLike[str], *,
                           title: str = "", dpi: int = 100) -> None:
    """Write :func:`plot_rl_learning_curve` as a PNG (or any format matplotlib knows)."""
    fig = plot_rl_learning_curve(history, title=title)
    fig.savefig(os.fspath(path), dpi=dpi)
