"""``mp-gym evaluate``: success rate of a task's primitive over seeded held-out contexts.

Evaluates the imitation (θ = 0) or the best θ of an ``mp-gym optimize`` run (``--results``)
on the contexts of ``reset(seed=10000 + i)``; writes ``evaluation.json``.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

from mp_gym.commands.optimize import add_task_arguments

NAME = "evaluate"
HELP = "Success rate of a task's primitive (imitation or refined θ) over held-out contexts."

__all__ = ["HELP", "NAME", "add_arguments", "run"]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``mp-gym evaluate``."""
    add_task_arguments(parser)
    parser.add_argument("--results", type=Path, default=None,
                        help="results.json of mp-gym optimize (default: θ = 0, the imitation)")
    parser.add_argument("--n", type=int, default=100, help="held-out contexts (default 100)")
    parser.add_argument("--first-seed", type=int, default=10_000,
                        help="seed of the first held-out context (default 10000)")
    parser.add_argument("--output", type=Path, default=Path("mp_gym_runs/evaluation.json"),
                        help="evaluation JSON (default: %(default)s)")


def _theta_from_results(path: Path) -> tuple[list[float], dict]:
    from mp_gym.errors import PersistenceError

    try:
        document = json.loads(path.read_text())
        if document.get("format") != "mp_gym.optimize.results":
            raise ValueError(f"format {document.get('format')!r}")
        theta = document["best"]["theta"]
        config = document["config"]
    except (OSError, ValueError, KeyError, TypeError, AttributeError) as exc:
        raise PersistenceError(f"{path} is not a results.json of mp-gym optimize: {exc}") from exc
    return theta, config


def run(args: argparse.Namespace) -> int:
    """Evaluate and print the success rate; returns the exit code."""
    from mp_gym._files import atomic_write_json
    from mp_gym.pipeline import evaluate

    theta, mode = None, args.mode or "per_context"
    if args.results is not None:
        theta, config = _theta_from_results(args.results)
        task_mode = str(config.get("task_id", "")).split("|")
        if args.mode is None and len(task_mode) > 2:
            mode = task_mode[2]
    start = time.perf_counter()
    report = evaluate(args.env_id, theta, primitive=args.primitive, mode=mode,
                      learn=tuple(args.learn), n_contexts=args.n, first_seed=args.first_seed,
                      evaluator=args.evaluator, n_workers=args.workers)
    atomic_write_json(args.output, {"env_id": args.env_id, "primitive": args.primitive,
                                    "mode": mode, "theta_from": str(args.results),
                                    **report.to_json()}, indent=2)
    print(f"{args.env_id} ({mode}): success {100 * report.success_rate:.1f} % over {args.n} "
          f"held-out contexts, mean return {report.mean_return:.3f} "
          f"({time.perf_counter() - start:.1f} s); wrote {args.output}")
    return 0
