"""Shared scheduling of episodes over worker slots (process pool and Ray).

A *backend* owns ``n_slots`` workers, each running one episode at a time; the scheduler
hands out episodes, retries those whose worker raised or died, and fails (after restarting
the worker) those that run past the timeout. Knowing which slot runs which episode is what
makes crashes and hangs attributable to one candidate.
"""

from __future__ import annotations

import abc
import time
from collections import deque
from collections.abc import Callable
from typing import Any

import numpy as np

from mp_gym._evaluators._base import Evaluator, failure_info
from mp_gym.errors import EvaluatorError

__all__ = ["Backend", "SlotEvaluator", "run_on_slots"]

Task = tuple[int, np.ndarray, np.ndarray, int]
Result = tuple[float, dict[str, Any]]


class SlotEvaluator(Evaluator):
    """An :class:`Evaluator` whose episodes run on the slots of a :class:`Backend`.

    Subclasses set ``timeout``, ``start_timeout`` and implement :meth:`_new_backend`; the
    backend starts on the first :meth:`evaluate` and lives until :meth:`close`.
    """

    timeout: float | None
    start_timeout: float | None
    _backend: Backend | None = None

    @abc.abstractmethod
    def _new_backend(self) -> Backend:
        """The workers (started lazily)."""

    def _run(self, tasks: list[Task]) -> list[Result]:
        if self._backend is None:
            self._backend = self._new_backend()
        return run_on_slots(self._backend, tasks, self._finish, self.timeout, self.batch_size,
                            self.start_timeout)

    def close(self) -> None:
        """Stop the workers."""
        if self._backend is not None:
            self._backend.shutdown()
            self._backend = None

#: Events a backend reports: (slot, kind, payload) with kind one of these.
READY, INIT_ERROR, RESULT, DIED = "ready", "init_error", "result", "died"
_MAX_START_FAILURES = 3


class Backend(abc.ABC):
    """Workers in slots ``0 .. n_slots - 1``; ``status[slot]`` is "starting", "idle" or "busy"."""

    def __init__(self, n_slots: int) -> None:
        self.n_slots = n_slots
        self.status: list[str] = ["stopped"] * n_slots

    def ensure_started(self) -> None:
        for slot in range(self.n_slots):
            if self.status[slot] == "stopped":
                self.start(slot)

    @abc.abstractmethod
    def start(self, slot: int) -> None:
        """Start a worker in ``slot`` (it reports READY or INIT_ERROR later)."""

    @abc.abstractmethod
    def submit(self, slot: int, task: Task) -> None:
        """Send one episode to the idle worker in ``slot``."""

    @abc.abstractmethod
    def wait(self, timeout: float | None) -> list[tuple[int, str, Any]]:
        """Events of starting and busy slots, waiting at most ``timeout`` seconds."""

    @abc.abstractmethod
    def kill(self, slot: int) -> None:
        """Stop the worker in ``slot`` at once (it may be hanging)."""

    @abc.abstractmethod
    def shutdown(self) -> None:
        """Stop every worker."""


def run_on_slots(backend: Backend, tasks: list[Task],
                 finish: Callable[[Result | str, int], tuple[bool, Result | None]],
                 timeout: float | None, batch_size: int = 1,
                 start_timeout: float | None = None) -> list[Result]:
    """Run ``tasks`` on the backend's slots; results in task order.

    Parameters
    ----------
    backend : Backend
    tasks : list of (index, theta, context, seed)
    finish : callable
        ``finish(outcome, attempts) -> (done, result)``, the evaluator's retry policy.
    timeout : float or None
        Seconds an episode may run (a batch of k episodes: k times that); past it the worker
        is killed and restarted and the episode fails (it is not retried: a hang usually
        repeats).
    batch_size : int
        Episodes sent to a worker at once on their first attempt (fewer when that keeps all
        workers busy). When a batch's worker dies or hangs, its episodes run again one by
        one so that the fault is attributed to one episode; that first run does not count
        as an attempt.
    start_timeout : float or None
        Seconds a worker may take to build its episodes; past it the evaluator gives up with
        :class:`~mp_gym.errors.EvaluatorError`.
    """
    try:
        return _run(backend, tasks, finish, timeout, batch_size, start_timeout)
    except BaseException:  # e.g. KeyboardInterrupt: no stale result may reach the next call
        backend.shutdown()
        raise


def _run(backend: Backend, tasks: list[Task],
         finish: Callable[[Result | str, int], tuple[bool, Result | None]],
         timeout: float | None, batch_size: int, start_timeout: float | None
         ) -> list[Result]:
    backend.ensure_started()
    now = time.monotonic()
    starting = {slot: now for slot in range(backend.n_slots) if backend.status[slot] == "starting"}

    def restart(slot: int) -> None:
        backend.start(slot)
        starting[slot] = time.monotonic()

    fresh = deque(range(len(tasks)))  # never attempted: may share a batch
    solo: deque[int] = deque()  # retries and suspects: one at a time
    attempts = [0] * len(tasks)
    results: list[Result | None] = [None] * len(tasks)
    running: dict[int, tuple[list[int], float]] = {}
    start_failures = 0
    remaining = len(tasks)

    def settle(k: int, outcome: Result | str) -> None:
        nonlocal remaining
        done, result = finish(outcome, attempts[k])
        if done:
            results[k] = result
            remaining -= 1
        else:
            solo.appendleft(k)

    def fault(slot: int, message: str, hung: bool) -> None:
        nonlocal remaining
        batch, _ = running.pop(slot)
        if len(batch) > 1:  # which episode? find out one by one
            for k in reversed(batch):
                attempts[k] -= 1
                solo.appendleft(k)
            return
        k = batch[0]
        what = f"episode {tasks[k][0]}"
        if not hung:
            settle(k, f"the worker process died ({message}) while running {what}; "
                      "worker restarted")
            return
        results[k] = (float("nan"), failure_info(
            f"{what} timed out after {timeout} s (worker hung); worker restarted",
            attempts[k]))
        remaining -= 1

    while remaining:
        for slot in range(backend.n_slots):
            if backend.status[slot] != "idle" or not (solo or fresh):
                continue
            if solo:
                batch = [solo.popleft()]
            else:
                share = -(-len(fresh) // max(1, backend.n_slots))  # ceil: keep all busy
                batch = [fresh.popleft() for _ in range(min(batch_size, share))]
            for k in batch:
                attempts[k] += 1
            backend.submit(slot, [tasks[k] for k in batch])
            backend.status[slot] = "busy"
            deadline = np.inf if timeout is None else time.monotonic() + timeout * len(batch)
            running[slot] = (batch, deadline)
        wait = None
        deadlines = [d for _, d in running.values() if d < np.inf]
        if start_timeout is not None:
            deadlines += [t + start_timeout for t in starting.values()]
        if deadlines:
            wait = max(0.0, min(deadlines) - time.monotonic())
        for slot, kind, payload in backend.wait(wait):
            if kind == READY:
                backend.status[slot] = "idle"
                starting.pop(slot, None)
                start_failures = 0
            elif kind == RESULT:
                backend.status[slot] = "idle"
                batch, _ = running.pop(slot)
                for k, outcome in zip(batch, payload, strict=True):
                    settle(k, outcome)
            elif kind == INIT_ERROR:
                backend.shutdown()
                raise EvaluatorError(f"the episode factory failed in a worker: {payload}")
            elif kind == DIED:
                if slot not in running:  # died while starting (or while idle)
                    start_failures += 1
                    if start_failures >= _MAX_START_FAILURES:
                        backend.shutdown()
                        raise EvaluatorError(
                            f"workers keep dying while starting ({payload}); giving up")
                restart(slot)
                if slot in running:
                    fault(slot, payload, hung=False)
        now = time.monotonic()
        for slot, (_, deadline) in list(running.items()):
            if now >= deadline:
                backend.kill(slot)
                restart(slot)
                fault(slot, "", hung=True)
        if start_timeout is not None and any(now - t > start_timeout for t in starting.values()):
            backend.shutdown()
            raise EvaluatorError(f"a worker did not start within {start_timeout} s (does the "
                                 "episode factory hang?)")
    return results  # type: ignore[return-value]
