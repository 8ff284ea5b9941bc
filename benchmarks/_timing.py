"""Shared helpers of the benchmarks: medians over repeats, JSON output, tables."""

from __future__ import annotations

import argparse
import json
import platform
import statistics
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

RESULTS_DIR = Path(__file__).resolve().parent / "results"


def median_seconds(fn: Callable[[], Any], repeats: int, warmup: int = 1) -> float:
    """Median wall time of ``fn()`` over ``repeats`` runs after ``warmup`` runs."""
    for _ in range(warmup):
        fn()
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def interleaved_medians(fns: dict[str, Callable[[], Any]], repeats: int,
                        warmup: int = 1) -> dict[str, float]:
    """Median wall time of each function, timed round-robin so that all see the same load.

    On a shared, noisy machine this keeps the ratios meaningful even when the absolute
    figures drift.
    """
    for fn in fns.values():
        for _ in range(warmup):
            fn()
    times: dict[str, list[float]] = {name: [] for name in fns}
    for _ in range(repeats):
        for name, fn in fns.items():
            start = time.perf_counter()
            fn()
            times[name].append(time.perf_counter() - start)
    return {name: statistics.median(values) for name, values in times.items()}


def machine() -> dict[str, Any]:
    """A short description of the machine the figures come from."""
    import os

    return {"python": platform.python_version(), "machine": platform.machine(),
            "cpus": os.cpu_count(), "system": platform.system()}


def repeat_parser(doc: str, quick_help: str) -> argparse.ArgumentParser:
    """A benchmark's command line: ``--quick`` (``quick_help``) and ``--repeats N``; the
    description is the first paragraph of the module docstring ``doc``."""
    parser = argparse.ArgumentParser(description=doc.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help=quick_help)
    parser.add_argument("--repeats", type=int, default=None, help="repeats per measurement")
    return parser


def load_average() -> float:
    """The one-minute load average (other jobs that compete for the cores)."""
    import os

    return os.getloadavg()[0]


def report(name: str | Path, results: dict[str, Any]) -> dict[str, Any]:
    """Write ``results`` with :func:`write_results`, say where; returns them."""
    print(f"wrote {write_results(name, results)}")
    return results


def write_results(name: str | Path, payload: dict[str, Any]) -> Path:
    """Write ``payload`` (plus the machine description) to ``results/<name>.json``, or to
    ``name`` itself when it is a path ending in ``.json``."""
    path = Path(name) if str(name).endswith(".json") else RESULTS_DIR / f"{name}.json"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps({"machine": machine(), **payload}, indent=2) + "\n")
    return path


def markdown_table(header: list[str], rows: list[list[Any]]) -> str:
    """A GitHub-flavoured markdown table."""
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(str(c) for c in row) + " |" for row in rows]
    return "\n".join(lines)
