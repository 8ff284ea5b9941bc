"""Episode factories with injected faults, importable by worker processes (``optimize.*``).

Workers started with "forkserver" or "spawn" import factories by module name, so they live
here rather than in the test modules (pytest's importlib mode gives those private names).
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from mp_gym._toy_tasks import ToyReachTask


class _FaultyEpisodes:
    def __init__(self, spec: FaultyTask) -> None:
        self.spec = spec
        self.inner = spec.task()

    def run(self, theta: np.ndarray, context: np.ndarray, seed: int
            ) -> tuple[float, dict[str, Any]]:
        spec = self.spec
        if spec.raise_always or seed in spec.raise_on or theta[0] > spec.raise_above:
            raise ValueError(f"injected failure for seed {seed}")
        if seed in spec.flaky_on:  # fails on the first attempt only (marker file per seed)
            marker = Path(spec.marker_dir) / f"seed-{seed}"
            if not marker.exists():
                marker.touch()
                raise RuntimeError(f"injected flaky failure for seed {seed}")
        if seed in spec.crash_on:
            os._exit(3)
        if seed in spec.crash_once_on:  # the worker dies on the first attempt only
            marker = Path(spec.marker_dir) / f"crashed-{seed}"
            if not marker.exists():
                marker.touch()
                os._exit(4)
        if seed in spec.hang_on:
            time.sleep(3600)
        if seed in spec.nan_on:
            return float("nan"), {}
        return self.inner.run(theta, context, seed)


@dataclass(frozen=True)
class FaultyTask:
    """:class:`ToyReachTask` episodes that raise, crash, hang or return NaN for given seeds."""

    task: ToyReachTask = field(default_factory=ToyReachTask)
    raise_on: frozenset[int] = frozenset()
    flaky_on: frozenset[int] = frozenset()
    crash_on: frozenset[int] = frozenset()
    crash_once_on: frozenset[int] = frozenset()
    hang_on: frozenset[int] = frozenset()
    nan_on: frozenset[int] = frozenset()
    marker_dir: str = ""
    raise_always: bool = False
    raise_above: float = float("inf")  # raise when theta[0] exceeds it

    def __call__(self) -> _FaultyEpisodes:
        return _FaultyEpisodes(self)


def failing_factory() -> Any:
    """A factory that cannot build its worker (e.g. a missing model file)."""
    raise FileNotFoundError("model.xml not found")


def hanging_factory() -> Any:
    """A factory that never returns (e.g. a deadlock while loading)."""
    time.sleep(3600)


@dataclass(frozen=True)
class FlatTask:
    """Return ``scale * theta[0]``: improvements below any sensible tolerance (stagnation)."""

    scale: float = 1e-12

    def __call__(self) -> FlatTask:
        return self

    def run(self, theta: np.ndarray, context: np.ndarray, seed: int
            ) -> tuple[float, dict[str, Any]]:
        return self.scale * float(theta[0]), {"is_success": False}


class _BrokenBatchEpisodes:
    def __init__(self, spec: BrokenBatchTask) -> None:
        self.spec = spec
        self.inner = spec.task()

    def run(self, theta: np.ndarray, context: np.ndarray, seed: int
            ) -> tuple[float, dict[str, Any]]:
        return self.inner.run(theta, context, seed)

    def run_batch(self, thetas: np.ndarray, contexts: np.ndarray, seeds: np.ndarray
                  ) -> list[tuple[float, dict[str, Any]]]:
        if self.spec.short:
            return [self.inner.run(thetas[0], contexts[0], int(seeds[0]))]
        raise RuntimeError("run_batch is broken")


@dataclass(frozen=True)
class BrokenBatchTask:
    """Episodes whose ``run`` works and whose ``run_batch`` raises (or drops results)."""

    task: ToyReachTask = field(default_factory=ToyReachTask)
    short: bool = False

    def __call__(self) -> _BrokenBatchEpisodes:
        return _BrokenBatchEpisodes(self)
