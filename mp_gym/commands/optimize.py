"""``mp-gym optimize``: refine a task's imitated primitive with CMA-ES.

Per-context refinement (``--context-seed S``: the context of ``reset(seed=S)``) or one
contextual policy over contexts sampled per generation (default). Writes
``results.json`` (config, best θ, per-generation statistics), ``learning_curve.png``, a
checkpoint every 5 generations and the run spec ``config.yaml`` to ``--output``;
``--resume`` continues a killed run and reaches the result of an uninterrupted one.
``--config run.yaml`` reads the run spec (options given override its fields), so
``mp-gym optimize --config RUN/config.yaml`` repeats a run.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

NAME = "optimize"
HELP = "Refine a task's imitated movement primitive with CMA-ES (results JSON, plot, checkpoints)."

__all__ = ["HELP", "NAME", "add_arguments", "add_task_arguments", "episode_env_kwargs", "run"]


MODE_HELP = ("contextual (default): one shared imitation whose start and goal follow the "
             "context, the held-out protocol; oracle: imitate the demonstrator run on each "
             "context itself (an upper bound, not held out)")


def add_task_arguments(parser: argparse.ArgumentParser, *, env_id_optional: bool = False
                       ) -> None:
    """Task, primitive, mode and θ layout (shared by optimize and evaluate)."""
    if env_id_optional:
        parser.add_argument("env_id", nargs="?", default=None,
                            help="task id, e.g. mp_gym/PandaReach-v0 (see mp-gym list; "
                            "default: the --config file's)")
    else:
        parser.add_argument("env_id", help="task id, e.g. mp_gym/PandaReach-v0 "
                            "(see mp-gym list)")
    parser.add_argument("--primitive", default=None,
                        help="CartesianDMP, DualCartesianDMP or ProMP (default: the task's own)")
    parser.add_argument("--mode", type=_mode, default=None, help=MODE_HELP)
    parser.add_argument("--learn", nargs="+", default=None,
                        choices=("weights", "goal", "duration"),
                        help="parts of θ (default: weights goal duration)")
    parser.add_argument("--episode-duration", type=float, default=None,
                        help="episode length of the step-based task, s (default: the task's)")
    parser.add_argument("--evaluator", choices=("serial", "pool"), default="serial",
                        help="run episodes in this process or in a process pool")
    parser.add_argument("--workers", type=int, default=None, help="pool size (default: CPUs)")


def _mode(text: str) -> str:
    """``--mode`` value (the old name per_context names its new one)."""
    from mp_gym._specs._run import check_mode

    try:
        return check_mode(text, "--mode")
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def episode_env_kwargs(args: argparse.Namespace) -> dict[str, float] | None:
    """``env_kwargs`` of the step-based task from the options (None: the task's defaults)."""
    if args.episode_duration is None:
        return None
    return {"episode_duration": args.episode_duration}


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``mp-gym optimize``."""
    from mp_gym.commands._runspec_args import add_run_arguments

    add_task_arguments(parser, env_id_optional=True)
    add_run_arguments(parser, output="mp_gym_runs/optimize",
                      files="results.json, learning_curve.png, checkpoint.pkl")
    parser.add_argument("--objective", choices=("success", "return"), default=None,
                        help="what CMA-ES maximises (default success: the success-aligned "
                        "objective)")
    parser.add_argument("--context-seed", type=int, default=None,
                        help="refine on the context of reset(seed=S) only")
    parser.add_argument("--contexts-per-candidate", type=int, default=None,
                        help="contextual refinement: contexts sampled per candidate (default 4)")
    parser.add_argument("--budget", type=int, default=None, help="maximum episodes (default 300)")
    parser.add_argument("--seed", type=int, default=None,
                        help="seed of CMA-ES and the sampler (default 0)")
    parser.add_argument("--sigma0", type=float, default=None,
                        help="initial step size (θ in units of the half-width of its bounds; "
                        "default 0.2)")
    parser.add_argument("--target-success", type=float, default=None,
                        help="stop when the best candidate reaches this success rate "
                        "(default 1.0)")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    parser.add_argument("--tensorboard", type=Path, default=None, metavar="DIR",
                        help="also write TensorBoard scalars per generation to DIR (needs "
                        "the tensorboard extra)")


def run_spec(args: argparse.Namespace) -> object:
    """The :class:`~mp_gym.specs.RunSpec` of an ``mp-gym optimize`` command line."""
    from mp_gym.commands._runspec_args import spec_from_args

    env_kwargs = episode_env_kwargs(args)
    return spec_from_args(args, "cmaes", {
        "primitive": args.primitive, "mode": args.mode,
        "learn": None if args.learn is None else list(args.learn),
        "objective": args.objective, "seed": args.seed, "budget": args.budget,
        "context_seed": args.context_seed,
        "contexts_per_candidate": args.contexts_per_candidate, "sigma0": args.sigma0,
        "target_success": args.target_success,
        "env_kwargs": None if env_kwargs is None else env_kwargs})


def run(args: argparse.Namespace) -> int:
    """Run the refinement and print a summary; returns the exit code."""
    from mp_gym._run_logs import tensorboard_callback
    from mp_gym.pipeline import refine_spec

    spec = run_spec(args)
    board = tensorboard_callback(args.tensorboard)  # None without --tensorboard
    start = time.perf_counter()
    result = refine_spec(spec, output_dir=args.output, resume=args.resume,
                         evaluator=args.evaluator, n_workers=args.workers,
                         progress=False if args.no_progress else None, callback=board)
    print(f"{spec.env_id} ({spec.mode}): best success {result.best_success_rate:.2f}, "
          f"return {result.best_return:.3f} after {result.n_episodes} episodes "
          f"({result.n_generations} generations, stop: {result.stop_reason}, "
          f"{time.perf_counter() - start:.1f} s)")
    print(f"wrote {args.output / 'results.json'}, {args.output / 'learning_curve.png'} and "
          f"{args.output / 'config.yaml'}")
    return 0
