"""``mp-gym optimize``: refine a task's imitated primitive with CMA-ES.

Per-context refinement (``--context-seed S``: the context of ``reset(seed=S)``) or one
contextual policy over contexts sampled per generation (default). Writes
``results.json`` (config, best θ, per-generation statistics), ``progress.csv``,
``learning_curve.png``, a checkpoint every 5 generations and the run spec ``config.yaml`` to
``--output``; ``--resume`` continues a killed run and reaches the result of an uninterrupted
one. ``--config run.yaml`` reads the run spec (options given override its fields), so
``mp-gym optimize --config RUN/config.yaml`` repeats a run. Ctrl-C or SIGTERM writes the
checkpoint of the last finished generation and prints the command that continues the run
(exit code 130). An output folder that already holds a run needs ``--resume`` or
``--overwrite``.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

NAME = "optimize"
HELP = "Refine a task's imitated movement primitive with CMA-ES (results JSON, plot, checkpoints)."

__all__ = ["HELP", "NAME", "add_arguments", "add_evaluator_arguments", "add_progress_arguments",
           "add_task_arguments", "check_evaluator_options", "continue_command",
           "episode_env_kwargs", "run"]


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
    add_evaluator_arguments(parser)


def add_progress_arguments(parser: argparse.ArgumentParser, tensorboard: str) -> None:
    """``--no-progress`` and ``--tensorboard DIR`` (what is logged there: ``tensorboard``)."""
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    parser.add_argument("--tensorboard", type=Path, default=None, metavar="DIR",
                        help=f"{tensorboard} (needs the tensorboard extra)")


def add_evaluator_arguments(parser: argparse.ArgumentParser, *,
                            what: str = "run episodes") -> None:
    """``--episode-duration`` and where the episodes run: ``--evaluator``, ``--workers``,
    ``--ray-address`` (shared by optimize, evaluate and train-rl)."""
    parser.add_argument("--episode-duration", type=float, default=None,
                        help="episode length of the step-based task, s (default: the task's)")
    parser.add_argument("--evaluator", choices=("serial", "pool", "ray"), default="serial",
                        help=f"{what} in this process, a local process pool or on Ray "
                        '(pip install "mp_gym[ray]")')
    parser.add_argument("--workers", type=int, default=None, metavar="N",
                        help="pool size or Ray actors (default: CPUs of the machine/cluster)")
    parser.add_argument("--ray-address", default=None, metavar="ADDR",
                        help="--evaluator ray: address of a running cluster, e.g. auto or "
                        "HOST:6379 (default: start Ray on this machine)")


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
                      files="results.json, progress.csv, learning_curve.png, checkpoint.npz")
    parser.add_argument("--objective", choices=("success", "return"), default=None,
                        help="what CMA-ES maximises (default success: the success-aligned "
                        "objective)")
    parser.add_argument("--context-seed", type=int, default=None, metavar="S",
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
    parser.add_argument("--overwrite", action="store_true",
                        help="replace a run already in --output")
    add_progress_arguments(parser, "also write TensorBoard scalars per generation to DIR")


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


def check_evaluator_options(args: argparse.Namespace) -> None:
    """``--workers`` and ``--ray-address`` (before any computation)."""
    from mp_gym._checks import check_int

    if args.workers is not None:
        check_int(args.workers, "--workers", minimum=1)
    if args.ray_address is not None and args.evaluator != "ray":
        raise ValueError("--ray-address needs --evaluator ray")


def continue_command(args: argparse.Namespace) -> str:
    """The command line that resumes this run."""
    import shlex

    words = [w for w in getattr(args, "_argv", []) if w not in ("--overwrite", "--resume")]
    return "mp-gym " + " ".join(shlex.quote(w) for w in [*words, "--resume"])


def run(args: argparse.Namespace) -> int:
    """Run the refinement and print a summary; returns the exit code."""
    from mp_gym._files import check_output_dir
    from mp_gym._run_logs import tensorboard_callback
    from mp_gym.optimize import OptimizeInterrupted
    from mp_gym.pipeline import refine_spec

    spec = run_spec(args)
    check_evaluator_options(args)
    check_output_dir(args.output, run_files=("checkpoint.npz", "results.json"),
                     resume=args.resume, overwrite=args.overwrite, checkpoint="checkpoint.npz")
    board = tensorboard_callback(args.tensorboard)  # None without --tensorboard
    start = time.perf_counter()
    try:
        result = refine_spec(spec, output_dir=args.output, resume=args.resume,
                             overwrite=args.overwrite, evaluator=args.evaluator,
                             n_workers=args.workers, ray_address=args.ray_address,
                             progress=False if args.no_progress else None, callback=board)
    except OptimizeInterrupted as exc:
        if exc.result is None:
            print("interrupted before the refinement started; nothing was written",
                  file=sys.stderr)
        else:
            print(f"interrupted after {exc.n_episodes} episodes; continue with: "
                  f"{continue_command(args)}", file=sys.stderr)
        return 130
    print(f"{spec.env_id} ({spec.mode}): best success {result.best_success_rate:.2f}, "
          f"return {result.best_return:.3f} after {result.n_episodes} episodes "
          f"({result.n_generations} generations, stop: {result.stop_reason}, "
          f"{time.perf_counter() - start:.1f} s)")
    print(f"wrote {args.output / 'results.json'}, {args.output / 'learning_curve.png'} and "
          f"{args.output / 'config.yaml'}")
    return 0
