"""Ray actors, each holding one worker object (optional: ``pip install "mp_gym[ray]"``)."""

from __future__ import annotations

from typing import Any

import numpy as np

from mp_gym._checks import check_int, check_positive
from mp_gym._evaluators._base import (
    EpisodeFactory,
    call_episodes,
    format_exception,
)
from mp_gym._evaluators._scheduler import DIED, INIT_ERROR, READY, RESULT, Backend, SlotEvaluator

__all__ = ["RayEvaluator"]


def _import_ray() -> Any:
    try:
        import ray
    except ImportError as exc:
        raise ImportError('RayEvaluator needs Ray; install it with pip install "mp_gym[ray]"'
                          ) from exc
    return ray


def _last_line(exc: BaseException) -> str:
    lines = [line.strip() for line in str(exc).splitlines() if line.strip()]
    text = f"{type(exc).__name__}: {lines[-1] if lines else ''}"
    return text if len(text) <= 300 else text[:297] + "..."


class _EpisodeActor:
    """Body of the Ray actor: builds the episodes once, reports a factory error on ``ready``."""

    def __init__(self, factory: EpisodeFactory) -> None:
        self.error: str | None = None
        try:
            self.episodes = factory()
        except Exception as exc:
            self.error = format_exception(exc)

    def ready(self) -> tuple[str, str | None]:
        return (INIT_ERROR, self.error) if self.error else (READY, None)

    def run(self, batch: list[tuple[int, np.ndarray, np.ndarray, int]]
            ) -> list[tuple[float, dict[str, Any]] | str]:
        return call_episodes(self.episodes, batch)


class _RayBackend(Backend):
    def __init__(self, ray: Any, factory: EpisodeFactory, n_slots: int,
                 actor_options: dict[str, Any]) -> None:
        super().__init__(n_slots)
        self.ray = ray
        self.factory = factory
        self.actor_class = ray.remote(_EpisodeActor).options(**actor_options)
        self.actors: list[Any] = [None] * n_slots
        self.refs: dict[Any, int] = {}

    def start(self, slot: int) -> None:
        actor = self.actor_class.remote(self.factory)
        self.actors[slot] = actor
        self.refs[actor.ready.remote()] = slot
        self.status[slot] = "starting"

    def submit(self, slot: int, task: Any) -> None:
        self.refs[self.actors[slot].run.remote(task)] = slot

    def wait(self, timeout: float | None) -> list[tuple[int, str, Any]]:
        if not self.refs:
            return []
        ready, _ = self.ray.wait(list(self.refs), num_returns=1, timeout=timeout)
        if ready:
            ready, _ = self.ray.wait(list(self.refs), num_returns=len(self.refs), timeout=0)
        events = []
        for ref in ready:
            slot = self.refs.pop(ref)
            try:
                value = self.ray.get(ref)
            except self.ray.exceptions.RayActorError as exc:
                self._forget(slot)
                events.append((slot, DIED, f"Ray actor died: {_last_line(exc)}"))
                continue
            if self.status[slot] == "starting":
                events.append((slot, *value))
            else:
                events.append((slot, RESULT, value))
        return events

    def _forget(self, slot: int) -> None:
        self.refs = {r: s for r, s in self.refs.items() if s != slot}
        self.actors[slot] = None
        self.status[slot] = "stopped"

    def kill(self, slot: int) -> None:
        if self.actors[slot] is not None:
            self.ray.kill(self.actors[slot], no_restart=True)
        self._forget(slot)

    def shutdown(self) -> None:
        for slot in range(self.n_slots):
            self.kill(slot)


class RayEvaluator(SlotEvaluator):
    """Runs the episodes on Ray actors, each holding one worker object built once.

    Parameters
    ----------
    factory : callable
        Picklable; ``factory()`` runs once in every actor.
    n_workers : int, optional
        Number of actors; default the CPUs of the Ray cluster.
    timeout : float or None, optional
        Seconds an episode may run; past it the actor is killed and replaced and the episode
        fails (no retry).
    start_timeout : float or None, optional
        Seconds a worker may take to start and run ``factory()``; past it
        :class:`~mp_gym.errors.EvaluatorError` is raised (a factory that hangs).
    num_cpus_per_worker : float, optional
        Ray resources reserved by each actor.
    init_kwargs : dict, optional
        Passed to ``ray.init`` when Ray is not initialised yet (default
        ``num_cpus=n_workers``). The evaluator never shuts Ray down; call ``ray.shutdown()``.
    **kwargs
        ``theta_size``, ``context_size``, ``context_check``, ``retries``, ``batch_size`` of
        :class:`~mp_gym.evaluators.Evaluator` (batches as in
        :class:`~mp_gym.evaluators.ProcessPoolEvaluator`).

    Raises
    ------
    ImportError
        Without Ray, with the install command.
    """

    def __init__(self, factory: EpisodeFactory, n_workers: int | None = None, *,
                 timeout: float | None = 300.0, start_timeout: float | None = 300.0,
                 num_cpus_per_worker: float = 1.0,
                 init_kwargs: dict[str, Any] | None = None, **kwargs: Any) -> None:
        super().__init__(factory, **kwargs)
        self._ray = _import_ray()
        if n_workers is not None:
            n_workers = check_int(n_workers, "n_workers", minimum=1)
        self.timeout = None if timeout is None else check_positive(timeout, "timeout")
        self.start_timeout = None if start_timeout is None else check_positive(
            start_timeout, "start_timeout")
        self.num_cpus_per_worker = check_positive(num_cpus_per_worker, "num_cpus_per_worker")
        if not self._ray.is_initialized():
            options = {"include_dashboard": False, "log_to_driver": False}
            if n_workers is not None:
                options["num_cpus"] = n_workers
            self._ray.init(**{**options, **(init_kwargs or {})})
        if n_workers is None:
            n_workers = max(1, int(self._ray.cluster_resources().get("CPU", 1)))
        self.n_workers = n_workers
        self._backend = None

    def _new_backend(self) -> _RayBackend:
        return _RayBackend(self._ray, self.factory, self.n_workers,
                           {"num_cpus": self.num_cpus_per_worker})

    def close(self) -> None:
        """Kill the actors (Ray itself keeps running)."""
        super().close()
