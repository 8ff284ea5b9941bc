"""``mp-gym evaluate``: success rate of a task's policy over seeded held-out contexts.

Evaluates the imitation (θ = 0), the best θ of an ``mp-gym optimize`` run (``--results``) or
the deterministic policy of an ``mp-gym train-rl`` model (``--model``) on the contexts of
``reset(seed=10000 + i)``; writes ``evaluation.json``.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path
from typing import Any

from mp_gym.commands.optimize import (
    add_task_arguments,
    check_evaluator_options,
    episode_env_kwargs,
)

NAME = "evaluate"
HELP = ("Success rate of a task's primitive (imitation, CMA-ES θ or RL model) over held-out "
        "contexts.")

__all__ = ["HELP", "NAME", "add_arguments", "check_same_env", "load_model_for", "run",
           "theta_from_results"]

EPILOG = """\
examples:
  mp-gym evaluate mp_gym/PandaReach-v0                    the imitation, θ = 0
  mp-gym evaluate mp_gym/PandaReach-v0 --results mp_gym_runs/optimize/results.json
  mp-gym evaluate mp_gym/PandaReach-v0 --model mp_gym_runs/train_rl
"""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``mp-gym evaluate``."""
    parser.formatter_class = argparse.RawDescriptionHelpFormatter
    parser.epilog = EPILOG
    add_task_arguments(parser)
    source = parser.add_mutually_exclusive_group()
    source.add_argument("--results", type=Path, default=None,
                        help="results.json of mp-gym optimize (default: θ = 0, the imitation)")
    source.add_argument("--model", type=Path, default=None,
                        help="RL model of mp-gym train-rl: model.zip, model.json or the run "
                        "folder (its saved config fixes primitive, mode and task options)")
    add_trust_model_argument(parser)
    parser.add_argument("--n", type=int, default=100, help="held-out contexts (default 100)")
    parser.add_argument("--first-seed", type=int, default=10_000,
                        help="seed of the first held-out context (default 10000)")
    parser.add_argument("--output", type=Path, default=Path("mp_gym_runs/evaluation.json"),
                        help="evaluation JSON (default: %(default)s)")


def add_trust_model_argument(parser: argparse.ArgumentParser) -> None:
    """``--trust-model``: let stable-baselines3 unpickle what mp_gym cannot rebuild."""
    parser.add_argument("--trust-model", action="store_true",
                        help="--model: also load pickled entries mp_gym cannot rebuild from the "
                        "saved config (unpickling can run code: only for your own files)")


def theta_from_results(path: Path) -> tuple[list[float], Any]:
    """Best θ and :class:`~mp_gym.specs.RunSpec` of an ``mp-gym optimize`` results.json.

    ``PersistenceError`` (one line, exit code 2) for a file that is not one, a malformed run
    spec (non-string or unreadable ``task_id``, wrong field types) or a malformed
    ``best.theta`` (not a list of finite real numbers).
    """
    import math

    from mp_gym.errors import PersistenceError
    from mp_gym.pipeline import run_spec_of

    try:
        document = json.loads(path.read_text())
        found = document.get("format") if isinstance(document, dict) else None
        if found != "mp_gym.optimize.results":
            raise ValueError(f"format {found!r}")
        best = document.get("best")
        theta = best.get("theta") if isinstance(best, dict) else None
    except (OSError, ValueError, UnicodeDecodeError) as exc:
        raise PersistenceError(f"{path} is not a results.json of mp-gym optimize: {exc}") from exc
    if (not isinstance(theta, list) or not theta
            or any(isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v)
                   for v in theta)):
        raise PersistenceError(f"{path}: `best.theta` must be a non-empty list of finite real "
                               f"numbers; got {str(theta)[:80]}")
    try:
        spec = run_spec_of(document, source=str(path))
    except ValueError as exc:
        raise PersistenceError(str(exc)) from None
    return [float(v) for v in theta], spec


def check_same_env(env_id: str, saved: str, path: Path) -> None:
    """``ValueError`` naming both tasks when the command's task is not the one ``path`` was
    made for (ids compared as tasks: ``PandaReach`` and ``mp_gym/PandaReach-v0`` agree)."""
    from mp_gym.specs import task_spec

    if task_spec(env_id).env_id != task_spec(saved).env_id:
        raise ValueError(f"task mismatch: {path} belongs to task {saved!r}, not to {env_id!r}; "
                         f"pass {saved}")


def load_model_for(env_id: str, path: Path, trust_model: bool = False) -> tuple[Any, Any]:
    """``(model, config)`` of a saved RL model; ``ValueError`` if it belongs to another task."""
    from mp_gym.rl import load_rl_model

    model, config = load_rl_model(path, trust_model=trust_model)
    check_same_env(env_id, config.env_id, path)
    return model, config


def _evaluate_model(args: argparse.Namespace) -> int:
    from mp_gym._checks import check_int
    from mp_gym._files import atomic_write_json
    from mp_gym.rl import evaluate_rl

    given = [name for name in ("primitive", "mode", "episode_duration")
             if getattr(args, name) is not None]
    if given:
        raise ValueError(f"--model: the model's saved config fixes the task; drop "
                         f"{', '.join('--' + n.replace('_', '-') for n in given)}")
    n = check_int(args.n, "--n", minimum=1)
    _, config = load_model_for(args.env_id, args.model, args.trust_model)
    start = time.perf_counter()
    report = evaluate_rl(args.model, n_contexts=n, first_seed=args.first_seed,
                         evaluator=args.evaluator, n_workers=args.workers,
                         trust_model=args.trust_model, ray_address=args.ray_address)
    atomic_write_json(args.output, {"env_id": args.env_id, "model": str(args.model),
                                    "config": config.to_json(), "n_contexts": n,
                                    "first_seed": args.first_seed, **report}, indent=2)
    print(f"{args.env_id} ({config.mode} {config.algo.upper()} model): success "
          f"{100 * report['success_rate']:.1f} % over {n} held-out contexts, mean task return "
          f"{report['mean_task_return']:.3f} ({time.perf_counter() - start:.1f} s); "
          f"wrote {args.output}")
    return 0


def run(args: argparse.Namespace) -> int:
    """Evaluate and print the success rate; returns the exit code.

    With ``--results`` the run spec of the optimisation fixes the primitive, θ layout,
    objective and env options (``--mode`` and ``--episode-duration`` override its values;
    ``--primitive`` or ``--learn`` that disagree with it are refused).
    """
    from mp_gym._files import atomic_write_json, check_output_file
    from mp_gym.pipeline import evaluate
    from mp_gym.specs import RunSpec

    check_evaluator_options(args)
    check_output_file(args.output)
    if args.model is not None:
        return _evaluate_model(args)
    theta = None
    overrides = {"mode": args.mode, "env_kwargs": episode_env_kwargs(args)}
    if args.results is not None:
        theta, spec = theta_from_results(args.results)
        check_same_env(args.env_id, spec.env_id, args.results)
        for name, given, saved in (("--primitive", args.primitive, spec.primitive),
                                   ("--learn", args.learn and tuple(args.learn), spec.learn)):
            if given is not None and given != saved:
                raise ValueError(f"{args.results} was optimised with {name} {saved}; got "
                                 f"{given} (drop the option)")
        if overrides["env_kwargs"] is not None:
            overrides["env_kwargs"] = {**spec.env_kwargs, **overrides["env_kwargs"]}
        spec = spec.replace(**overrides)
    else:
        spec = RunSpec(args.env_id, primitive=args.primitive,
                       learn=tuple(args.learn or ("weights", "goal", "duration"))).replace(
                           **overrides)
    env_kwargs = dict(spec.env_kwargs)
    start = time.perf_counter()
    report = evaluate(args.env_id, theta, primitive=spec.primitive, mode=spec.mode,
                      learn=spec.learn, n_contexts=args.n, first_seed=args.first_seed,
                      evaluator=args.evaluator, n_workers=args.workers,
                      env_kwargs=env_kwargs or None, objective=spec.objective,
                      ray_address=args.ray_address)
    atomic_write_json(args.output, {"env_id": args.env_id, "primitive": spec.primitive,
                                    "mode": spec.mode, "held_out": spec.mode == "contextual",
                                    "theta_from": str(args.results),
                                    **({"env_kwargs": env_kwargs} if env_kwargs else {}),
                                    **report.to_json()}, indent=2)
    held = "held-out" if spec.mode == "contextual" else "oracle (not held out) on"
    print(f"{args.env_id} ({spec.mode}): success {100 * report.success_rate:.1f} % over "
          f"{args.n} {held} contexts, mean return {report.mean_return:.3f} "
          f"({time.perf_counter() - start:.1f} s); wrote {args.output}")
    return 0
