"""CMA-ES refinement of a primitive's parameter vector θ (pycma's ask/tell loop).

θ = 0 is the imitated primitive; CMA-ES searches in normalised units ``x = θ / s`` with
``s = (upper - lower) / 2``; the initial standard deviation of ``x`` is ``sigma0`` in every
coordinate, or per coordinate ``theta_stdevs / s`` (pycma's ``CMA_stds``) when the task knows
better (the episodic envs derive them from their success tolerances). Each
candidate runs on one context or on a batch of contexts sampled per generation (the same
contexts and seeds for every candidate of a generation) and scores its mean return.

Runs are deterministic given ``seed``: pycma's random numbers live in a private copy of
NumPy's global random state (swapped in around ``ask``/``tell``), contexts and episode seeds
come from a ``numpy.random.Generator``; both are saved in the checkpoints, so a run killed at
any moment and resumed reaches bit for bit the result of an uninterrupted run.
"""

from __future__ import annotations

import os
import sys
import time
from collections.abc import Callable
from contextlib import ExitStack
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from mp_gym._checkpoint import results_document, save_checkpoint, write_json
from mp_gym._checks import check_array, check_int, check_positive, check_real
from mp_gym._cma_search import (
    ContextSource,
    GenerationStats,
    OptimizeResult,
    context_source,
    generation,
    new_state,
    stop_reason,
)
from mp_gym._files import RunLock
from mp_gym._run_state import restore, snapshot, snapshot_result
from mp_gym.errors import PersistenceError

__all__ = ["GenerationStats", "OptimizeInterrupted", "OptimizeResult", "optimize"]

def optimize(evaluator: Any, space: Any, contexts: ContextSource, *, budget: int = 1000,
             n_contexts: int | None = None, sigma0: float = 0.2, popsize: int | None = None,
             seed: int = 0, target_success: float | None = None, patience: int | None = 30,
             min_improvement: float = 1e-9, theta0: npt.ArrayLike | None = None,
             theta_stdevs: npt.ArrayLike | None = None,
             task_id: str = "task", checkpoint_path: str | os.PathLike[str] | None = None,
             checkpoint_every: int = 5, resume: bool = False,
             results_path: str | os.PathLike[str] | None = None,
             plot_path: str | os.PathLike[str] | None = None, progress: bool | None = None,
             overwrite: bool = False,
             callback: Callable[[GenerationStats], Any] | None = None) -> OptimizeResult:
    """Refine θ with CMA-ES, starting at θ = 0 (the imitation).

    Parameters
    ----------
    evaluator : Evaluator
        Runs the episodes (see :mod:`mp_gym.evaluators`).
    space : ParameterSpace-like
        Has ``size`` and finite ``lower``, ``upper`` of shape (size,), with lower ≤ 0 ≤ upper.
    contexts : callable or array-like, shape (n_fixed, context_size)
        ``contexts(rng, n) -> (n, context_size)`` samples ``n_contexts`` contexts per
        generation; an array is a fixed set on which every candidate runs (one row: the
        per-context refinement).
    budget : int
        Maximum number of episodes; a generation that would exceed it is not started.
    n_contexts : int, optional
        Contexts per candidate when ``contexts`` is callable (default 1).
    sigma0 : float
        Initial step size in normalised units (θ / half-width of the bounds).
    theta_stdevs : array-like, shape (size,), optional
        Initial standard deviation of every θ entry in θ units (pycma's ``CMA_stds``,
        ``sigma0`` then only sets the reported step size: std_i = theta_stdevs_i · σ / sigma0).
        Default: ``sigma0`` half-widths in every entry.
    popsize : int, optional
        Candidates per generation; default pycma's ``4 + floor(3 ln n)``.
    seed : int
        Seeds pycma, the context sampler and the episode seeds.
    target_success : float, optional
        Stop when the best candidate's success rate (``info["is_success"]``) reaches it.
    patience : int, optional
        Stop after this many generations without improvement (None: never).
    min_improvement : float
        Return improvement that counts for ``patience``.
    theta0 : array-like, shape (size,), optional
        Start of the search instead of θ = 0.
    task_id : str
        Stored in checkpoints and results; a checkpoint of another task is refused.
    checkpoint_path : path, optional
        Checkpoint written atomically (temporary file + :func:`os.replace`) every
        ``checkpoint_every`` generations and at the end: an ``.npz`` of a JSON document
        (pycma's ``CMAEvolutionStrategy`` field by field, the random states, the history,
        the task id, a format version) and numeric arrays. Loading one runs no code.
    resume : bool
        Continue from ``checkpoint_path`` (it must exist). The settings that
        shape the search (seed, popsize, sigma0, n_contexts, bounds, theta0) must match; the
        budget and the stop criteria may change (a larger budget extends a finished run).
    results_path, plot_path : path, optional
        Results JSON (config, best θ, per-generation stats) and learning-curve PNG; the
        per-generation stats also go to ``progress.csv`` next to the results JSON.
    progress : bool, optional
        tqdm progress bar over episodes; default on when stderr is a terminal, else one
        progress line on stdout every 10 s at most (episodes, best, success, ETA).
    overwrite : bool
        Replace an existing checkpoint or results file; without it (and without ``resume``)
        they are refused. The folders of the output files are locked for the run
        (:class:`mp_gym._files.RunLock`: a second run into them is refused) and orphan
        temporary files of an interrupted write are removed.
    callback : callable, optional
        Called with each generation's :class:`GenerationStats`.

    Returns
    -------
    OptimizeResult

    Raises
    ------
    OptimizeInterrupted
        On Ctrl-C, after writing the checkpoint and results of the last finished generation
        (``results.json`` says ``"status": "interrupted"``; ``"failed"`` after any other
        error, ``"finished"`` otherwise).

    Examples
    --------
    The toy task (no MuJoCo): eight sampled targets per candidate, stop at 100 % success.

    >>> from mp_gym._toy_tasks import ToyReachTask
    >>> from mp_gym.evaluators import SerialEvaluator
    >>> task = ToyReachTask()
    >>> result = optimize(SerialEvaluator(task), task.parameter_space(), task.sample_contexts,
    ...                   n_contexts=8, budget=1500, seed=0, target_success=1.0)
    >>> result.stop_reason, result.best_success_rate, result.n_episodes
    ('success', 1.0, 192)
    """
    theta_size = check_int(space.size, "space.size", minimum=1)
    lower = check_array(space.lower, "space.lower", (theta_size,))
    upper = check_array(space.upper, "space.upper", (theta_size,))
    if np.any(lower >= upper):
        raise ValueError("`space.lower` must be < `space.upper` in every entry")
    theta0 = np.zeros(theta_size) if theta0 is None else check_array(theta0, "theta0",
                                                                     (theta_size,))
    if np.any(theta0 < lower) or np.any(theta0 > upper):
        raise ValueError("`theta0` (default θ = 0, the imitation) must lie inside the bounds")
    if theta_stdevs is not None:
        theta_stdevs = check_array(theta_stdevs, "theta_stdevs", (theta_size,))
        if np.any(theta_stdevs <= 0):
            raise ValueError("`theta_stdevs` must be > 0 in every entry")
        theta_stdevs = theta_stdevs.tolist()
    sample, n_contexts = context_source(contexts, n_contexts)
    config = {
        "task_id": str(task_id), "seed": check_int(seed, "seed", minimum=0),
        "budget": check_int(budget, "budget", minimum=1),
        "popsize": None if popsize is None else check_int(popsize, "popsize", minimum=2),
        "sigma0": check_positive(sigma0, "sigma0"), "n_contexts": n_contexts,
        "target_success": None if target_success is None else check_real(
            target_success, "target_success"),
        "patience": None if patience is None else check_int(patience, "patience", minimum=1),
        "min_improvement": check_positive(min_improvement, "min_improvement", allow_zero=True),
        "theta_size": theta_size, "lower": lower.tolist(), "upper": upper.tolist(),
        "theta0": theta0.tolist(), "theta_stdevs": theta_stdevs,
        "evaluator": type(evaluator).__name__}
    checkpoint_every = check_int(checkpoint_every, "checkpoint_every", minimum=1)
    checkpoint = None if checkpoint_path is None else Path(checkpoint_path)
    if resume and checkpoint is None:
        raise ValueError("`resume=True` needs a `checkpoint_path` to resume from")
    if resume and not checkpoint.exists():  # type: ignore[union-attr]
        raise PersistenceError(f"resume: there is no checkpoint {os.fspath(checkpoint)!r} to "
                               "continue from; start without resume")
    if checkpoint is not None and not resume and not overwrite:
        found = [p for p in (checkpoint, results_path) if p is not None and Path(p).exists()]
        if found:
            raise PersistenceError(
                f"{', '.join(repr(os.fspath(p)) for p in found)} already exist(s); pass "
                "resume=True (--resume) to continue that run or overwrite=True (--overwrite) "
                "to replace it")
    popsize_actual = config["popsize"] or 4 + int(3 * np.log(theta_size))  # pycma's default
    if popsize_actual * n_contexts > config["budget"] and not resume:
        raise ValueError(f"`budget` ({config['budget']}) is below one generation "
                         f"({popsize_actual} candidates × {n_contexts} contexts = "
                         f"{popsize_actual * n_contexts} episodes)")
    with ExitStack() as stack:
        for folder in {Path(p).parent for p in (checkpoint, results_path, plot_path)
                       if p is not None}:
            stack.enter_context(RunLock(folder))
        return _run(evaluator, config, sample, n_contexts, lower, upper, theta0, checkpoint,
                    checkpoint_every, resume, results_path, plot_path, progress, callback)


class OptimizeInterrupted(KeyboardInterrupt):
    """Ctrl-C (or SIGTERM through the CLI) during :func:`optimize`: the checkpoint and the
    results (``"status": "interrupted"``) of the last finished generation are written.

    Attributes
    ----------
    result : OptimizeResult or None
        As of the last finished generation; None when the interrupt came before the run
        started (nothing was written).
    n_episodes : int
    """

    def __init__(self, result: OptimizeResult | None) -> None:
        self.n_episodes = 0 if result is None else result.n_episodes
        super().__init__(f"interrupted after {self.n_episodes} episodes")
        self.result = result


def _run(evaluator: Any, config: dict[str, Any], sample: Any, n_contexts: int,
         lower: np.ndarray, upper: np.ndarray, theta0: np.ndarray, checkpoint: Path | None,
         checkpoint_every: int, resume: bool, results_path: Any, plot_path: Any,
         progress: bool | None, callback: Any) -> OptimizeResult:
    scale = (upper - lower) / 2.0

    def fresh() -> dict[str, Any]:
        return new_state(config, lower / scale, upper / scale, theta0 / scale)

    try:
        state = restore(checkpoint, config["task_id"], config, fresh) if resume else fresh()
        last = snapshot(config, state, scale)  # the last finished generation
        if checkpoint is not None and not resume:  # resumable from the very start
            save_checkpoint(checkpoint, config["task_id"], *last)
    except KeyboardInterrupt as exc:
        raise OptimizeInterrupted(None) from exc
    popsize_actual = state["es"].popsize
    per_generation = popsize_actual * n_contexts
    started = time.monotonic()
    from tqdm.auto import tqdm

    from mp_gym._progress import ProgressLine

    show = sys.stderr.isatty() if progress is None else bool(progress)
    line = ProgressLine("optimize", config["budget"], enabled=progress is None and not show)

    def finish(status: str, snap: tuple[dict[str, Any], list[np.ndarray]]) -> OptimizeResult:
        document, arrays = snap
        result = snapshot_result(document)
        if checkpoint is not None:
            save_checkpoint(checkpoint, config["task_id"], document, arrays)
        if results_path is not None:
            write_json(results_path, results_document(config, result._asdict(), popsize_actual,
                                                      time.monotonic() - started, status))
            from mp_gym._run_logs import progress_csv_path, write_progress_csv

            write_progress_csv(progress_csv_path(results_path), result.history)
        if plot_path is not None and result.history:
            from mp_gym._learning_curve import describe_run, save_learning_curve

            description = describe_run(config["task_id"])
            save_learning_curve(result.history, plot_path,
                                title=description.title,
                                objective_label=description.objective_label)
        return result

    try:
        with tqdm(total=config["budget"], initial=state["n_episodes"], unit="episode",
                  disable=not show, leave=False) as bar:
            while state["stop_reason"] is None:
                state["stop_reason"] = stop_reason(state, config, per_generation)
                if state["stop_reason"] is not None:
                    break
                stats = generation(evaluator, state, scale, sample, n_contexts, config)
                if stats is None:
                    state["stop_reason"] = "all candidates failed"
                    break
                state["history"].append(stats)
                last = snapshot(config, state, scale)
                bar.update(per_generation)
                bar.set_postfix(best=f"{stats.best_so_far_return:.4g}",
                                success=f"{state['best']['success_rate']:.0%}")
                line.update(state["n_episodes"], best=stats.best_so_far_return,
                            success=state["best"]["success_rate"])
                if callback is not None:
                    callback(stats)
                if checkpoint is not None and len(state["history"]) % checkpoint_every == 0:
                    save_checkpoint(checkpoint, config["task_id"], *last)
            last = snapshot(config, state, scale)  # with the stop reason
    except KeyboardInterrupt as exc:
        raise OptimizeInterrupted(finish("interrupted", last)) from exc
    except BaseException:
        finish("failed", last)
        raise
    return finish("finished", last)
