"""``mp-gym optimize``: refine a task's imitated primitive with CMA-ES.

Per-context refinement (``--context-seed S``: the context of ``reset(seed=S)``) or one
contextual policy over contexts sampled per generation (default). Writes
``results.json`` (config, best θ, per-generation statistics), ``learning_curve.png`` and a
checkpoint every 5 generations to ``--output``; ``--resume`` continues a killed run and
reaches the result of an uninterrupted one. Ctrl-C or SIGTERM writes the checkpoint of the
last finished generation and prints the command that continues the run (exit code 130).
An output folder that already holds a run needs ``--resume`` or ``--overwrite``.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

NAME = "optimize"
HELP = "Refine a task's imitated movement primitive with CMA-ES (results JSON, plot, checkpoints)."

__all__ = ["HELP", "NAME", "add_arguments", "add_task_arguments", "check_evaluator_options",
           "continue_command", "episode_env_kwargs", "run"]


def add_task_arguments(parser: argparse.ArgumentParser) -> None:
    """Task, primitive, mode and θ layout (shared by optimize and evaluate)."""
    parser.add_argument("env_id", help="task id, e.g. mp_gym/PandaReach-v0 (see mp-gym list)")
    parser.add_argument("--primitive", default=None,
                        help="CartesianDMP, DualCartesianDMP or ProMP (default: the task's own)")
    parser.add_argument("--mode", choices=("per_context", "contextual"), default=None,
                        help="per_context: imitate each context's demonstration; contextual: "
                        "one shared primitive whose goal follows the context")
    parser.add_argument("--learn", nargs="+", default=["weights", "goal", "duration"],
                        choices=("weights", "goal", "duration"), help="parts of θ")
    parser.add_argument("--episode-duration", type=float, default=None,
                        help="episode length of the step-based task, s (default: the task's)")
    parser.add_argument("--evaluator", choices=("serial", "pool", "ray"), default="serial",
                        help="run episodes in this process, a local process pool or on Ray "
                        '(pip install "mp_gym[ray]")')
    parser.add_argument("--workers", type=int, default=None,
                        help="pool size or Ray actors (default: CPUs of the machine/cluster)")
    parser.add_argument("--ray-address", default=None,
                        help="--evaluator ray: address of a running cluster, e.g. auto or "
                        "HOST:6379 (default: start Ray on this machine)")


def episode_env_kwargs(args: argparse.Namespace) -> dict[str, float] | None:
    """``env_kwargs`` of the step-based task from the options (None: the task's defaults)."""
    if args.episode_duration is None:
        return None
    return {"episode_duration": args.episode_duration}


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``mp-gym optimize``."""
    add_task_arguments(parser)
    parser.add_argument("--context-seed", type=int, default=None,
                        help="refine on the context of reset(seed=S) only")
    parser.add_argument("--contexts-per-candidate", type=int, default=4,
                        help="contextual refinement: contexts sampled per candidate")
    parser.add_argument("--budget", type=int, default=300, help="maximum episodes")
    parser.add_argument("--seed", type=int, default=0, help="seed of CMA-ES and the sampler")
    parser.add_argument("--sigma0", type=float, default=0.2,
                        help="initial step size (θ in units of the half-width of its bounds)")
    parser.add_argument("--target-success", type=float, default=1.0,
                        help="stop when the best candidate reaches this success rate")
    parser.add_argument("--output", type=Path, default=Path("mp_gym_runs/optimize"),
                        help="folder for results.json, learning_curve.png, checkpoint.npz")
    parser.add_argument("--resume", action="store_true",
                        help="continue the run in --output from its checkpoint")
    parser.add_argument("--overwrite", action="store_true",
                        help="replace a run already in --output")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")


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
    from mp_gym._checks import check_int, check_real
    from mp_gym._files import check_output_dir
    from mp_gym.optimize import OptimizeInterrupted
    from mp_gym.pipeline import held_out_contexts, refine

    check_int(args.budget, "--budget", minimum=1)
    check_int(args.contexts_per_candidate, "--contexts-per-candidate", minimum=1)
    check_int(args.seed, "--seed", minimum=0)
    check_real(args.sigma0, "--sigma0")
    check_evaluator_options(args)
    check_output_dir(args.output, run_files=("checkpoint.npz", "results.json"),
                     resume=args.resume, overwrite=args.overwrite, checkpoint="checkpoint.npz")
    mode = args.mode or ("per_context" if args.context_seed is not None else "contextual")
    env_kwargs = episode_env_kwargs(args)
    context = None
    if args.context_seed is not None:
        contexts, _ = held_out_contexts(args.env_id, 1, first_seed=args.context_seed,
                                        primitive=args.primitive, env_kwargs=env_kwargs)
        context = contexts[0]
    start = time.perf_counter()
    try:
        result = refine(args.env_id, primitive=args.primitive, mode=mode,
                        learn=tuple(args.learn), context=context,
                        n_contexts=args.contexts_per_candidate, budget=args.budget,
                        seed=args.seed, target_success=args.target_success, sigma0=args.sigma0,
                        output_dir=args.output, resume=args.resume, overwrite=args.overwrite,
                        evaluator=args.evaluator, n_workers=args.workers,
                        ray_address=args.ray_address,
                        progress=False if args.no_progress else None, env_kwargs=env_kwargs)
    except OptimizeInterrupted as exc:
        if exc.result is None:
            print("interrupted before the refinement started; nothing was written",
                  file=sys.stderr)
        else:
            print(f"interrupted after {exc.n_episodes} episodes; continue with: "
                  f"{continue_command(args)}", file=sys.stderr)
        return 130
    print(f"{args.env_id} ({mode}): best success {result.best_success_rate:.2f}, "
          f"return {result.best_return:.3f} after {result.n_episodes} episodes "
          f"({result.n_generations} generations, stop: {result.stop_reason}, "
          f"{time.perf_counter() - start:.1f} s)")
    print(f"wrote {args.output / 'results.json'} and {args.output / 'learning_curve.png'}")
    return 0
