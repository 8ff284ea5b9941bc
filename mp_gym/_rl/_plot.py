"""Learning-curve plot of an RL run (matplotlib's Figure API, no pyplot state)."""

from __future__ import annotations

import os
from collections.abc import Sequence
from typing import Any

__all__ = ["plot_rl_learning_curve", "rl_title", "save_rl_learning_curve"]


def rl_title(env_id: str, primitive: str | None, context_mode: str, mode: str, algo: str,
             seed: int) -> str:
    """``"PandaReach: CartesianDMP, one contextual policy; episodic PPO (seed 0)"``."""
    from mp_gym._learning_curve import describe_run
    from mp_gym.specs import task_spec

    if primitive is None:  # the task's own primitive, as make_episodic
        try:
            primitive = task_spec(env_id).default_primitive
        except ValueError:
            pass
    base = describe_run({"env_id": env_id, "primitive": primitive, "mode": context_mode}).title
    return f"{base}; {mode} {algo.upper()} (seed {seed})"


def plot_rl_learning_curve(history: Sequence[dict[str, Any]], *, title: str = "",
                           x: str = "episodes", objective: str | None = None) -> Any:
    """Held-out success rate and return against training episodes (or ``x="timesteps"``).

    Parameters
    ----------
    history : sequence of dict
        Rows of :class:`~mp_gym._rl._callbacks.RunMonitor` (``results.json``'s ``history``).
    title : str, optional
    x : {"episodes", "timesteps"}
    objective : {"success", "return"}, optional
        The episodic agent's reward; names the y axis
        (:data:`mp_gym._learning_curve.OBJECTIVE_LABELS`). ``None`` (residual mode, whose
        reward sums per-step terms): "episode return of the RL env".

    Returns
    -------
    matplotlib.figure.Figure
    """
    from matplotlib.figure import Figure

    from mp_gym._learning_curve import OBJECTIVE_LABELS

    fig = Figure(figsize=(7.0, 4.4), layout="constrained")
    ax = fig.add_subplot()
    lines = []
    if history:
        xs = [row[x] for row in history]
        lines += ax.plot(xs, [row["mean_return"] for row in history], color="C0", marker=".",
                         label="held-out mean")
        train = [(xv, row["train_mean_return"]) for xv, row in zip(xs, history, strict=True)
                 if row.get("train_mean_return") is not None]
        if train:
            lines += ax.plot(*zip(*train, strict=True), color="C0", alpha=0.4, linestyle="--",
                             label="training episodes (with exploration noise)")
        success = ax.twinx()
        lines += success.plot(xs, [row["success_rate"] for row in history], color="C1",
                              marker=".", label="held-out success rate (right axis)")
        success.set_ylim(-0.05, 1.05)
        success.set_ylabel("success rate", color="C1")
    ax.set_xlabel("training " + x)
    ax.set_ylabel(OBJECTIVE_LABELS.get(objective or "", "episode return of the RL env"))
    if lines:
        fig.legend(lines, [line.get_label() for line in lines], loc="outside lower center",
                   ncols=2, fontsize="small", frameon=False)
    ax.set_title(title, fontsize="medium")
    return fig


def save_rl_learning_curve(history: Sequence[dict[str, Any]], path: str | os.PathLike[str], *,
                           title: str = "", objective: str | None = None,
                           dpi: int = 100) -> None:
    """Write :func:`plot_rl_learning_curve` as a PNG (or any format matplotlib knows)."""
    fig = plot_rl_learning_curve(history, title=title, objective=objective)
    fig.savefig(os.fspath(path), dpi=dpi)
