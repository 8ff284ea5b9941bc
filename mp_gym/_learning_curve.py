"""Learning-curve plot of an optimisation run (matplotlib's Figure API, no pyplot state).

The y axis names what CMA-ES maximised (:data:`OBJECTIVE_LABELS`), every line has a legend
entry (both axes' lines in one legend) and the title says task, primitive and mode in words
(:func:`describe_run` reads them from the run's ``task_id``).
"""

from __future__ import annotations

import json
import os
from collections.abc import Mapping, Sequence
from typing import Any, NamedTuple

import numpy as np

__all__ = ["OBJECTIVE_LABELS", "RunDescription", "describe_run", "plot_learning_curve",
           "save_learning_curve"]

OBJECTIVE_LABELS = {
    "success": "success objective\n(10 if success − errors/tolerances)",
    "return": "episode return\n(dense task reward)",
}
"""Axis label per ``objective`` of the episodic envs (``mp_gym._episodic._search``)."""

_MODES = {"contextual": "one contextual policy",
          "oracle": "oracle (the demonstrator replayed per context)"}


class RunDescription(NamedTuple):
    """Title and objective label of a run, from its ``task_id``."""

    title: str
    objective_label: str


def describe_run(task_id: Any) -> RunDescription:
    """Readable title and y label from a run's identity.

    ``task_id`` is the id :func:`mp_gym.pipeline.refine` gives its runs (``config.task_id`` in
    ``results.json``): the canonical JSON of :meth:`mp_gym.specs.RunSpec.identity`, or a
    mapping with its keys (``env_id``, ``primitive``, ``mode``, ``learn``, ``objective``,
    ``env_kwargs``, and ``context`` for a run on one context). Any other string is used as
    the title as it is, with the generic label "objective".

    Examples
    --------
    >>> describe_run({"env_id": "mp_gym/PandaReach-v0", "primitive": "CartesianDMP",
    ...               "mode": "contextual", "learn": ["weights", "goal"],
    ...               "objective": "success"}).title
    'PandaReach: CartesianDMP, one contextual policy (learns weights, goal)'
    """
    fields = task_id
    if isinstance(task_id, str):
        try:
            fields = json.loads(task_id)
        except ValueError:
            return RunDescription(task_id, "objective")
    if not isinstance(fields, Mapping) or not isinstance(fields.get("env_id"), str):
        return RunDescription(str(task_id), "objective")
    task = fields["env_id"].split("/")[-1].rsplit("-v", 1)[0]
    mode = str(fields.get("mode", ""))
    title = f"{task}: {fields.get('primitive') or 'default primitive'}, {_MODES.get(mode, mode)}"
    learn = fields.get("learn")
    if learn:
        title += f" (learns {', '.join(map(str, learn))})"
    options = fields.get("env_kwargs")
    if isinstance(options, Mapping) and options:
        title += "\ntask options: " + ", ".join(f"{k}={v}" for k, v in sorted(options.items()))
    if "context" in fields:
        title += "\non one context"
    objective = fields.get("objective")
    return RunDescription(title, OBJECTIVE_LABELS.get(objective, str(objective or "objective")))


def plot_learning_curve(history: Sequence[Any], *, title: str = "",
                        objective_label: str = "objective", task_id: str | None = None) -> Any:
    """Objective and success rate against episodes.

    Parameters
    ----------
    history : sequence of GenerationStats (or dicts with the same keys)
        Per-generation statistics of :func:`mp_gym.optimize.optimize`.
    title : str, optional
    objective_label : str, optional
        Y-axis label: what the optimiser maximised.
    task_id : str, optional
        The run's id; sets ``title`` and ``objective_label`` through :func:`describe_run`.

    Returns
    -------
    matplotlib.figure.Figure
        Not attached to pyplot (safe with the Agg backend and in threads).
    """
    from matplotlib.figure import Figure

    if task_id is not None:
        title, objective_label = describe_run(task_id)
    rows = [h._asdict() if hasattr(h, "_asdict") else dict(h) for h in history]
    fig = Figure(figsize=(7.0, 4.4), layout="constrained")
    ax = fig.add_subplot()
    lines = []
    if rows:
        episodes = np.array([r["n_episodes"] for r in rows])
        lines += ax.plot(episodes, [r["mean_return"] for r in rows], color="C0", alpha=0.5,
                         label="generation mean")
        lines += ax.plot(episodes, [r["best_return"] for r in rows], color="C0",
                         label="generation best")
        lines += ax.plot(episodes, [r["best_so_far_return"] for r in rows], color="C2",
                         linestyle="--", label="best so far")
        success = ax.twinx()
        lines += success.plot(episodes, [r["best_success_rate"] for r in rows], color="C1",
                              label="success rate of the generation's best (right axis)")
        if "mean_success_rate" in rows[0]:
            lines += success.plot(episodes, [r["mean_success_rate"] for r in rows],
                                  color="C1", alpha=0.45, linestyle=":",
                                  label="mean success rate (right axis)")
        success.set_ylim(-0.05, 1.05)
        success.set_ylabel("success rate", color="C1")
    ax.set_xlabel("episodes")
    ax.set_ylabel(objective_label)
    if lines:  # below the axes: the curves run along the top and bottom of the plot
        fig.legend(lines, [line.get_label() for line in lines], loc="outside lower center",
                   ncols=2, fontsize="small", frameon=False)
    ax.set_title(title, fontsize="medium")
    return fig


def save_learning_curve(history: Sequence[Any], path: str | os.PathLike[str], *,
                        title: str = "", objective_label: str = "objective",
                        task_id: str | None = None, dpi: int = 100) -> None:
    """Write :func:`plot_learning_curve` as a PNG (or any format matplotlib knows)."""
    fig = plot_learning_curve(history, title=title, objective_label=objective_label,
                              task_id=task_id)
    fig.savefig(os.fspath(path), dpi=dpi)
