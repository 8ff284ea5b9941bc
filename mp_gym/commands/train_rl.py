"""``mp-gym train-rl``: refine a task's imitated primitive with stable-baselines3 PPO or SAC.

Episodic RL (``--mode episodic``, PPO by default: one step = one episode, the policy maps the
context to θ) or residual step-based RL (``--mode residual``, SAC by default: a bounded
residual on the primitive's set-points at every control step). Both start from the imitation.
Writes ``results.json``, ``progress.csv``, ``learning_curve.png``, checkpoints,
``model.zip`` + ``model.json`` and the run spec ``config.yaml`` to ``--output``;
``mp-gym evaluate --model`` and ``mp-gym render --model`` read the model,
``mp-gym train-rl --config RUN/config.yaml`` repeats the run. Needs the ``rl`` extra
(stable-baselines3 and torch).
"""

from __future__ import annotations

import argparse
import sys
import time

NAME = "train-rl"
HELP = "Refine a task's imitated primitive with RL (episodic PPO or residual SAC)."

__all__ = ["DEFAULT_ALGO", "HELP", "NAME", "RESIDUAL_OPTIONS", "add_arguments", "run"]

#: Algorithm used when ``--algo`` is not given.
DEFAULT_ALGO = {"episodic": "ppo", "residual": "sac"}

#: The residual-mode options (all floats, default: RLConfig's): flag and help text.
RESIDUAL_OPTIONS = (
    ("--residual-position", "position residual per step and axis, m (default 0.01)"),
    ("--residual-rotation", "rotation residual per step and axis, rad (default 0.05)"),
    ("--residual-cost", "per-step penalty c·mean(r²) of the residual, so it stays at zero "
     "unless that pays (default 0.5)"),
)

DESCRIPTION = """\
Refine a task's imitated primitive with stable-baselines3, starting from the imitation:
  episodic RL (--mode episodic, PPO by default): one step = one episode; the policy maps
      the context to θ of the primitive (in CMA-ES search units);
  residual RL (--mode residual, SAC by default): the primitive runs as the base policy and
      the agent adds a bounded residual to its set-points at every control step.
Writes results.json, learning_curve.png, checkpoint/, model.zip + model.json and the run
spec config.yaml to --output. --config FILE reads a run spec (options given override it).
"""

EPILOG = """\
examples:
  mp-gym train-rl mp_gym/PandaReach-v0 --budget 2000
      episodic PPO (context -> θ of the whole episode), 2000 episodes
  mp-gym train-rl mp_gym/PandaReach-v0 --mode residual --budget 50000
      residual SAC on the primitive's set-points, 50000 control steps
  mp-gym train-rl mp_gym/PandaReach-v0 --budget 4000 --resume
      continue the run in mp_gym_runs/train_rl up to 4000 episodes
  mp-gym train-rl --config mp_gym_runs/train_rl/config.yaml --output rerun
      repeat a finished run from its run spec
  mp-gym evaluate mp_gym/PandaReach-v0 --model mp_gym_runs/train_rl
  mp-gym render mp_gym/PandaReach-v0 --model mp_gym_runs/train_rl --seed 10000

The held-out evaluation uses the contexts of reset(seed=10000 + i), as mp-gym evaluate does.
Needs the rl extra: pip install torch==2.13.0 (CPU build), then pip install "mp_gym[rl]".
"""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``mp-gym train-rl`` (run-spec options default to the --config file's, then
    to the defaults named in their help)."""
    from mp_gym.commands._runspec_args import add_run_arguments
    from mp_gym.commands.optimize import _mode, add_evaluator_arguments, add_progress_arguments

    parser.formatter_class = argparse.RawDescriptionHelpFormatter
    parser.description = DESCRIPTION
    parser.epilog = EPILOG
    parser.add_argument("env_id", nargs="?", default=None,
                        help="task id, e.g. mp_gym/PandaReach-v0 (see mp-gym list; default: "
                        "the --config file's)")
    add_run_arguments(parser, output="mp_gym_runs/train_rl",
                      files="results.json, learning_curve.png, checkpoint/, model.zip, "
                      "model.json")
    parser.add_argument("--mode", choices=("episodic", "residual"), default=None,
                        help="episodic: one action = θ of an episode, from the context; "
                        "residual: a residual on the set-points per control step "
                        "(default: episodic)")
    parser.add_argument("--algo", choices=("ppo", "sac"), default=None,
                        help="default: ppo for --mode episodic, sac for --mode residual")
    parser.add_argument("--budget", type=int, default=None,
                        help="environment steps to train (required unless --config gives it): "
                        "episodes in episodic mode, control steps in residual mode (PPO rounds "
                        "up to whole rollouts of n_steps: 32 episodic, 1024 residual PPO)")
    parser.add_argument("--seed", type=int, default=None,
                        help="seed of torch, the algorithm and the training contexts "
                        "(default 0)")
    parser.add_argument("--overwrite", action="store_true",
                        help="start afresh in an --output that already holds a run (its "
                        "results and checkpoint are replaced)")
    parser.add_argument("--trust-model", action="store_true",
                        help="--resume: also load pickled entries of the checkpoint's model that "
                        "mp_gym cannot rebuild (unpickling can run code: only your own files)")
    parser.add_argument("--eval-every", type=int, default=None,
                        help="steps between held-out evaluations (default: budget / 10)")
    parser.add_argument("--eval-contexts", type=int, default=20,
                        help="held-out contexts per evaluation (default 20)")
    parser.add_argument("--checkpoint-every", type=int, default=None,
                        help="steps between checkpoints (default: every evaluation)")
    parser.add_argument("--n-envs", type=int, default=1,
                        help="parallel training envs (subprocesses above 1; default 1)")
    parser.add_argument("--primitive", default=None,
                        help="CartesianDMP, DualCartesianDMP or ProMP (default: the task's own)")
    parser.add_argument("--context-mode", type=_mode, default=None,
                        help="θ = 0 is one shared imitation whose goal follows the context "
                        "(contextual, default) or the oracle's imitation of each context's "
                        "own demonstration (oracle)")
    parser.add_argument("--objective", choices=("success", "return"), default=None,
                        help="success (default): the success-aligned objective CMA-ES "
                        "optimises (residual: added on the last step); return: the dense task "
                        "return")
    for flag, text in RESIDUAL_OPTIONS:
        parser.add_argument(flag, type=float, default=None, help="residual mode: " + text)
    add_evaluator_arguments(parser, what="episodic mode: run the evaluation episodes")
    parser.add_argument("--torch-threads", type=int, default=1,
                        help="torch threads (default 1: small networks run slower with more)")
    add_progress_arguments(parser, "stable-baselines3's logger writes TensorBoard scalars per "
                           "rollout to DIR")


def run_spec(args: argparse.Namespace) -> object:
    """The :class:`~mp_gym.specs.RunSpec` of an ``mp-gym train-rl`` command line."""
    from mp_gym.commands._runspec_args import spec_from_args
    from mp_gym.commands.optimize import episode_env_kwargs

    overrides = {"rl_mode": args.mode, "algo": args.algo, "budget": args.budget,
                 "seed": args.seed, "primitive": args.primitive, "mode": args.context_mode,
                 "objective": args.objective, "residual_position": args.residual_position,
                 "residual_rotation": args.residual_rotation,
                 "residual_cost": args.residual_cost, "env_kwargs": episode_env_kwargs(args)}
    if args.mode is not None and args.algo is None:
        overrides["algo"] = DEFAULT_ALGO[args.mode]  # another mode: its own default algorithm
    return spec_from_args(args, "rl", overrides)


def run(args: argparse.Namespace) -> int:
    """Train, then print the held-out success before and after; returns the exit code."""
    from mp_gym._files import check_output_dir
    from mp_gym.commands.optimize import check_evaluator_options
    from mp_gym.rl import train_rl

    spec = run_spec(args)
    check_output_dir(args.output, run_files=("results.json", "checkpoint/checkpoint.json"),
                     resume=args.resume, overwrite=args.overwrite,
                     checkpoint="checkpoint/checkpoint.json")
    check_evaluator_options(args)
    if args.evaluator == "ray" and spec.rl_mode != "episodic":
        raise ValueError("--evaluator ray needs --mode episodic (residual RL evaluates in "
                         "this process)")
    start = time.perf_counter()
    try:
        result = train_rl(spec.env_id, algo=spec.algo, mode=spec.rl_mode, budget=spec.budget,
                          seed=spec.seed, primitive=spec.primitive, context_mode=spec.mode,
                          objective=spec.objective, residual_position=spec.residual_position,
                          residual_rotation=spec.residual_rotation,
                          residual_cost=spec.residual_cost,
                          algo_kwargs=dict(spec.algo_kwargs) or None,
                          env_kwargs=dict(spec.env_kwargs) or None,
                          n_envs=args.n_envs, eval_every=args.eval_every,
                          n_eval_contexts=args.eval_contexts, evaluator=args.evaluator,
                          n_workers=args.workers, output_dir=args.output,
                          checkpoint_every=args.checkpoint_every, resume=args.resume,
                          overwrite=args.overwrite, trust_model=args.trust_model,
                          ray_address=args.ray_address, torch_threads=args.torch_threads,
                          progress=False if args.no_progress else None,
                          tensorboard=args.tensorboard)
    except KeyboardInterrupt:
        from mp_gym.commands.optimize import continue_command

        print(f"interrupted; the checkpoint in {args.output / 'checkpoint'} keeps the last "
              f"finished rollout; continue with: {continue_command(args)}", file=sys.stderr)
        return 130
    spec.write(args.output / "config.yaml")  # the run is complete: its spec reproduces it
    print(f"{spec.env_id} ({spec.rl_mode} {spec.algo.upper()}, seed {spec.seed}, "
          f"{args.eval_contexts} held-out contexts): {result.summary()} "
          f"({time.perf_counter() - start:.1f} s in all)")
    print("wrote " + ", ".join(str(path) for path in [*result.files, args.output / "config.yaml"]))
    return 0
