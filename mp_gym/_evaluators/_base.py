"""The evaluator interface: episodes of (θ, context, seed) in, returns and infos out.

An evaluator is built from an *episode factory*: a picklable callable (a top-level function
or a small dataclass) that builds the expensive per-worker object once (a MuJoCo model, an
environment) and returns an :class:`Episodes` object. Every evaluator runs the same episodes
with the same seeds, so the results do not depend on the evaluator.
"""

from __future__ import annotations

import abc
import traceback
from collections.abc import Callable
from typing import Any, NamedTuple, Protocol, Self, runtime_checkable

import numpy as np
import numpy.typing as npt

from mp_gym._checks import check_array, check_int

__all__ = [
    "EpisodeFactory",
    "Episodes",
    "Evaluation",
    "Evaluator",
    "failure_info",
    "format_exception",
]


@runtime_checkable
class Episodes(Protocol):
    """What an episode factory builds: one object per worker, reused for many episodes.

    ``run`` must derive all randomness from ``seed`` and reset every piece of state it uses,
    so that an episode's result does not depend on the episodes the worker ran before.
    """

    def run(self, theta: np.ndarray, context: np.ndarray, seed: int
            ) -> tuple[float, dict[str, Any]]:
        """Run one episode.

        Parameters
        ----------
        theta : array, shape (theta_size,)
        context : array, shape (context_size,)
        seed : int

        Returns
        -------
        episode_return : float
        info : dict
            Picklable; ``info["is_success"]`` (bool) is used by the optimiser when present.

        Notes
        -----
        An object may also define ``run_batch(thetas, contexts, seeds) -> [(return, info),
        ...]`` (shapes (k, theta_size), (k, context_size), (k,)) that runs several episodes
        at once (e.g. the open-loop fast path over threads); it must give the results of
        ``run`` row by row. Evaluators use it with ``batch_size > 1``.
        """
        ...  # pragma: no cover


#: A picklable callable without arguments that builds the per-worker :class:`Episodes`.
EpisodeFactory = Callable[[], Episodes]


class Evaluation(NamedTuple):
    """Results of :meth:`Evaluator.evaluate`, in the order of the inputs.

    Attributes
    ----------
    returns : array, shape (n_episodes,)
        Episode returns; NaN for an episode that failed (see ``infos[i]["error"]``).
    infos : list of dict, length n_episodes
        The worker's info dict, or ``{"error": message, "failed": True, "attempts": k}``.
    """

    returns: np.ndarray
    infos: list[dict[str, Any]]


def format_exception(exc: BaseException) -> str:
    """``"TypeName: message"`` plus the innermost frame, for failure messages."""
    frames = traceback.extract_tb(exc.__traceback__)
    where = f" (at {frames[-1].filename}:{frames[-1].lineno})" if frames else ""
    return f"{type(exc).__name__}: {exc}{where}"


def failure_info(message: str, attempts: int) -> dict[str, Any]:
    """The info dict of a failed episode."""
    return {"error": message, "failed": True, "attempts": attempts}


class Evaluator(abc.ABC):
    """Runs episodes ``(θ_i, context_i, seed_i)`` and returns their returns and infos.

    Parameters
    ----------
    factory : callable
        Picklable; ``factory()`` builds the per-worker :class:`Episodes` object (once per
        worker).
    theta_size : int, optional
        Expected length of every θ (checked at :meth:`evaluate`).
    context_size : int, optional
        Expected length of every context.
    context_check : callable, optional
        ``context_check(contexts)`` with contexts of shape (n_episodes, context_size); raises
        ``ValueError`` for contexts out of range. Runs in the calling process only.
    retries : int, optional
        How often an episode whose worker raised (or died) is run again before it is marked
        failed.
    batch_size : int, optional
        Episodes handed to a worker at once on their first attempt (through the worker's
        ``run_batch`` when it has one); retries always run alone.

    Notes
    -----
    A failed episode never stops the batch: its return is NaN and its info holds the error
    message. Only a factory that cannot build a worker raises
    :class:`~mp_gym.errors.EvaluatorError`.
    """

    def __init__(self, factory: EpisodeFactory, *, theta_size: int | None = None,
                 context_size: int | None = None,
                 context_check: Callable[[np.ndarray], Any] | None = None,
                 retries: int = 1, batch_size: int = 1) -> None:
        if not callable(factory):
            raise ValueError(f"`factory` must be callable (it builds the per-worker episode "
                             f"object); got {type(factory).__name__}")
        self.factory = factory
        self.theta_size = None if theta_size is None else check_int(theta_size, "theta_size",
                                                                    minimum=1)
        self.context_size = None if context_size is None else check_int(
            context_size, "context_size", minimum=0)
        if context_check is not None and not callable(context_check):
            raise ValueError("`context_check` must be callable or None")
        self.context_check = context_check
        self.retries = check_int(retries, "retries", minimum=0)
        self.batch_size = check_int(batch_size, "batch_size", minimum=1)

    # -- public ----------------------------------------------------------------------------
    def evaluate(self, thetas: npt.ArrayLike, contexts: npt.ArrayLike,
                 seeds: npt.ArrayLike | None = None) -> Evaluation:
        """Run one episode per row of ``thetas`` and ``contexts``.

        Parameters
        ----------
        thetas : array-like, shape (n_episodes, theta_size)
            Finite parameter vectors.
        contexts : array-like, shape (n_episodes, context_size)
            One context per episode.
        seeds : array-like of int, shape (n_episodes,), optional
            Episode seeds; default ``0, 1, ..., n_episodes - 1``.

        Returns
        -------
        Evaluation
            ``(returns, infos)`` in the order of the inputs, whatever the evaluator.
        """
        thetas, contexts, seeds = self._check_inputs(thetas, contexts, seeds)
        if thetas.shape[0] == 0:
            return Evaluation(np.empty(0), [])
        tasks = [(i, thetas[i], contexts[i], int(seeds[i])) for i in range(thetas.shape[0])]
        results = self._run(tasks)
        returns = np.array([r for r, _ in results], dtype=float)
        return Evaluation(returns, [info for _, info in results])

    def close(self) -> None:  # noqa: B027  (a no-op for evaluators without workers)
        """Release the workers (a closed evaluator starts them again on the next use)."""

    def __enter__(self) -> Self:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # -- implementation --------------------------------------------------------------------
    @abc.abstractmethod
    def _run(self, tasks: list[tuple[int, np.ndarray, np.ndarray, int]]
             ) -> list[tuple[float, dict[str, Any]]]:
        """Results of ``tasks = [(index, theta, context, seed), ...]`` in task order."""

    def _check_inputs(self, thetas: npt.ArrayLike, contexts: npt.ArrayLike,
                      seeds: npt.ArrayLike | None
                      ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        thetas = check_array(thetas, "thetas", (None, self.theta_size), finite=False,
                             hint="(one θ per row)")
        bad = np.flatnonzero(~np.isfinite(thetas).all(axis=1))
        if bad.size:
            raise ValueError(f"`thetas` must be finite; rows {bad.tolist()[:10]} contain NaN "
                             "or inf")
        n = thetas.shape[0]
        contexts = check_array(contexts, "contexts", (n, self.context_size),
                               hint="(one context per θ)")
        if seeds is None:
            seeds = np.arange(n)
        else:
            raw = np.asarray(seeds)
            if raw.shape != (n,) or not (raw.dtype.kind in "iu" or n == 0):
                raise ValueError(f"`seeds` must be integers with shape ({n},); got "
                                 f"{raw.dtype} with shape {raw.shape}")
            if n and raw.min() < 0:
                raise ValueError("`seeds` must be >= 0")
            seeds = raw.astype(np.int64)
        if self.context_check is not None and n:
            self.context_check(contexts)
        return thetas, contexts, seeds

    def _finish(self, outcome: tuple[float, dict[str, Any]] | str, attempts: int
                ) -> tuple[bool, tuple[float, dict[str, Any]] | None]:
        """Retry bookkeeping shared by all evaluators.

        ``outcome`` is ``(return, info)`` or an error message. Returns ``(done, result)``:
        ``done`` False means "run it again".
        """
        if not isinstance(outcome, str):
            value = outcome[0]
            if np.isfinite(value):
                return True, (float(value), outcome[1])
            outcome = f"the episode returned a non-finite return ({value})"
        if attempts <= self.retries:
            return False, None
        return True, (float("nan"), failure_info(outcome, attempts))


def call_episode(episodes: Episodes, theta: np.ndarray, context: np.ndarray, seed: int
                 ) -> tuple[float, dict[str, Any]] | str:
    """Run one episode; an exception becomes its message (the worker side of every engine)."""
    try:
        value, info = episodes.run(theta, context, seed)
        return float(value), dict(info)
    except Exception as exc:
        return format_exception(exc)


def call_episodes(episodes: Episodes, batch: list[tuple[int, np.ndarray, np.ndarray, int]]
                  ) -> list[tuple[float, dict[str, Any]] | str]:
    """Run a batch: through ``run_batch`` when the object has one, else episode by episode.

    If ``run_batch`` raises (or returns the wrong number of results), the batch runs again
    episode by episode, so that an error is attributed to the episode that caused it. If
    then every episode runs, the batch failure had no culprit (a bug of ``run_batch``): every
    episode of the batch fails with that error instead of hiding it.
    """
    run_batch = getattr(episodes, "run_batch", None)
    if run_batch is None or len(batch) <= 1:
        return [call_episode(episodes, theta, context, seed) for _, theta, context, seed in batch]
    try:
        outcomes = run_batch(np.array([t[1] for t in batch]), np.array([t[2] for t in batch]),
                             np.array([t[3] for t in batch]))
        results: list[tuple[float, dict[str, Any]] | str] = [
            (float(value), dict(info)) for value, info in outcomes]
    except Exception as exc:
        batch_error = format_exception(exc)
    else:
        if len(results) == len(batch):
            return results
        batch_error = f"run_batch returned {len(results)} results for {len(batch)} episodes"
    singles = [call_episode(episodes, theta, context, seed) for _, theta, context, seed in batch]
    if any(isinstance(outcome, str) for outcome in singles):
        return singles  # the culprits fail, the others keep their results
    return [f"run_batch failed ({batch_error}) although each episode runs alone: a bug in "
            "run_batch"] * len(batch)
