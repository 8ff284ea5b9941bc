"""A local process pool: one worker object per process, built once when the process starts."""

from __future__ import annotations

import multiprocessing as mp
import os
from multiprocessing.connection import Connection, wait
from typing import Any

from mp_gym._checks import check_choice, check_int, check_positive
from mp_gym._evaluators._base import (
    EpisodeFactory,
    call_episodes,
    format_exception,
)
from mp_gym._evaluators._scheduler import DIED, INIT_ERROR, READY, RESULT, Backend, SlotEvaluator

__all__ = ["ProcessPoolEvaluator"]

_START_METHODS = ("forkserver", "spawn", "fork")


def _worker_main(conn: Connection, factory: EpisodeFactory) -> None:
    """Entry point of a worker process: build the episodes once, then serve episodes."""
    try:
        episodes = factory()
    except BaseException as exc:
        conn.send((INIT_ERROR, format_exception(exc)))
        return
    conn.send((READY, None))
    while True:
        try:
            task = conn.recv()
        except (EOFError, OSError, KeyboardInterrupt):
            return
        if task is None:
            return
        outcomes = call_episodes(episodes, task)
        try:
            conn.send((RESULT, outcomes))
        except Exception as exc:  # e.g. an info dict that cannot be pickled
            message = f"the episode's result could not be sent back: {format_exception(exc)}"
            conn.send((RESULT, [message] * len(outcomes)))


class _ProcessBackend(Backend):
    def __init__(self, factory: EpisodeFactory, n_slots: int, start_method: str) -> None:
        super().__init__(n_slots)
        self.factory = factory
        self.context = mp.get_context(start_method)
        if start_method == "forkserver":
            # The fork server imports these once; every worker (and every restart after a
            # crash or a hang) then forks with them loaded. Only the first server uses it.
            module = getattr(factory, "__module__", None) or type(factory).__module__
            self.context.set_forkserver_preload([__name__, module])
        self.processes: list[Any] = [None] * n_slots
        self.conns: list[Connection | None] = [None] * n_slots

    def start(self, slot: int) -> None:
        parent, child = self.context.Pipe(duplex=True)
        process = self.context.Process(target=_worker_main, args=(child, self.factory),
                                       name=f"mp_gym-evaluator-{slot}", daemon=True)
        process.start()
        child.close()
        self.processes[slot], self.conns[slot] = process, parent
        self.status[slot] = "starting"

    def submit(self, slot: int, task: Any) -> None:
        try:
            self.conns[slot].send(task)  # type: ignore[union-attr]
        except OSError:  # the process died while idle: wait() reports it as DIED
            pass

    def wait(self, timeout: float | None) -> list[tuple[int, str, Any]]:
        active = [s for s in range(self.n_slots) if self.status[s] in ("starting", "busy")]
        handles: dict[Any, int] = {}
        for slot in active:
            handles[self.conns[slot]] = slot
            handles[self.processes[slot].sentinel] = slot
        events, seen = [], set()
        for handle in wait(list(handles), timeout):
            slot = handles[handle]
            if slot in seen:
                continue
            seen.add(slot)
            conn = self.conns[slot]
            try:
                if conn.poll():
                    kind, payload = conn.recv()
                    events.append((slot, kind, payload))
                    continue
            except (EOFError, OSError):
                pass
            process = self.processes[slot]
            process.join(5.0)
            self._discard(slot)
            events.append((slot, DIED, f"exit code {process.exitcode}"))
        return events

    def _discard(self, slot: int) -> None:
        if self.conns[slot] is not None:
            self.conns[slot].close()  # type: ignore[union-attr]
        self.conns[slot], self.processes[slot] = None, None
        self.status[slot] = "stopped"

    def kill(self, slot: int) -> None:
        process = self.processes[slot]
        if process is not None:
            process.terminate()
            process.join(2.0)
            if process.is_alive():
                process.kill()
                process.join()
        self._discard(slot)

    def shutdown(self) -> None:
        idle = [slot for slot in range(self.n_slots) if self.status[slot] == "idle"]
        for slot in idle:  # idle workers exit on their own; busy or starting ones are killed
            try:
                self.conns[slot].send(None)  # type: ignore[union-attr]
            except OSError:
                pass
        for slot in idle:
            self.processes[slot].join(2.0)
        for slot in range(self.n_slots):
            self.kill(slot)


class ProcessPoolEvaluator(SlotEvaluator):
    """Runs the episodes in a pool of local processes.

    Each process calls ``factory()`` once when it starts (load the MuJoCo model there, not per
    episode) and then runs one episode at a time, so a crash or a hang is attributed to
    exactly one episode. Workers stay alive between :meth:`evaluate` calls until
    :meth:`close` (or the end of a ``with`` block).

    Parameters
    ----------
    factory : callable
        Picklable (a top-level function or a dataclass instance): it is sent to every worker.
    n_workers : int, optional
        Number of processes; default ``os.cpu_count()``.
    timeout : float or None, optional
        Seconds an episode may run. A worker past it is killed and restarted and the episode
        fails with ``info["error"]`` saying so (no retry). ``None`` waits forever.
    start_timeout : float or None, optional
        Seconds a worker may take to start and run ``factory()``; past it
        :class:`~mp_gym.errors.EvaluatorError` is raised (a factory that hangs).
    start_method : {"forkserver", "spawn", "fork"}, optional
        "forkserver" (default) and "spawn" are safe with threads (MuJoCo, Ray); "fork" is
        faster to start but unsafe once threads exist.
    **kwargs
        ``theta_size``, ``context_size``, ``context_check``, ``retries``, ``batch_size`` of
        :class:`~mp_gym.evaluators.Evaluator`. An episode whose worker raised or whose process
        died is retried ``retries`` times (on a fresh process after a death). Batches
        (``batch_size > 1``) save inter-process round trips for short episodes; the episodes
        of a batch whose process dies or hangs run again one by one to find the culprit.

    Notes
    -----
    With "spawn" and "forkserver" the factory must be importable by the worker: define it in
    a module, not in ``__main__`` of an interactive session, and guard scripts with
    ``if __name__ == "__main__":``.
    """

    def __init__(self, factory: EpisodeFactory, n_workers: int | None = None, *,
                 timeout: float | None = 300.0, start_timeout: float | None = 300.0,
                 start_method: str = "forkserver",
                 **kwargs: Any) -> None:
        super().__init__(factory, **kwargs)
        self.n_workers = check_int((os.cpu_count() or 1) if n_workers is None else n_workers,
                                   "n_workers", minimum=1)
        self.timeout = None if timeout is None else check_positive(timeout, "timeout")
        self.start_timeout = None if start_timeout is None else check_positive(
            start_timeout, "start_timeout")
        self.start_method = check_choice(start_method, "start_method", _START_METHODS)
        self._backend = None

    def _new_backend(self) -> _ProcessBackend:
        return _ProcessBackend(self.factory, self.n_workers, self.start_method)

    def __del__(self) -> None:
        try:
            self.close()
        except Exception:
            pass
