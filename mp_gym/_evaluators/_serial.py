"""Episodes one after the other in the calling process."""

from __future__ import annotations

from typing import Any

import numpy as np

from mp_gym._evaluators._base import (
    Episodes,
    Evaluator,
    call_episode,
    call_episodes,
    format_exception,
)
from mp_gym.errors import EvaluatorError

__all__ = ["SerialEvaluator"]


class SerialEvaluator(Evaluator):
    """Runs the episodes in the calling process with one worker object.

    Parameters are those of :class:`~mp_gym.evaluators.Evaluator`. An episode that raises is
    retried ``retries`` times, then marked failed. With ``batch_size > 1`` and a worker with
    ``run_batch`` (the open-loop fast path), that many episodes run in one call. There is
    no timeout: a hanging episode hangs the caller (use
    :class:`~mp_gym.evaluators.ProcessPoolEvaluator` for that).

    Examples
    --------
    >>> from mp_gym._toy_tasks import ToyReachTask
    >>> task = ToyReachTask()
    >>> evaluator = SerialEvaluator(task, theta_size=task.theta_size)
    >>> returns, infos = evaluator.evaluate([[0.0] * task.theta_size], [task.context_center])
    >>> returns.shape, sorted(infos[0])
    ((1,), ['final_distance', 'is_success'])
    """

    _episodes: Episodes | None = None

    def _worker(self) -> Episodes:
        if self._episodes is None:
            try:
                self._episodes = self.factory()
            except Exception as exc:
                raise EvaluatorError(
                    f"the episode factory {self.factory!r} failed: {format_exception(exc)}"
                ) from exc
        return self._episodes

    def _run(self, tasks: list[tuple[int, np.ndarray, np.ndarray, int]]
             ) -> list[tuple[float, dict[str, Any]]]:
        episodes = self._worker()
        results = []
        for start in range(0, len(tasks), self.batch_size):
            batch = tasks[start:start + self.batch_size]
            for (_, theta, context, seed), outcome in zip(
                    batch, call_episodes(episodes, batch), strict=True):
                attempts = 1
                done, result = self._finish(outcome, attempts)
                while not done:
                    attempts += 1
                    done, result = self._finish(call_episode(episodes, theta, context, seed),
                                                attempts)
                results.append(result)
        return results  # type: ignore[return-value]

    def close(self) -> None:
        """Close (when it has ``close``) and drop the worker object."""
        episodes, self._episodes = self._episodes, None
        if episodes is not None and hasattr(episodes, "close"):
            episodes.close()
