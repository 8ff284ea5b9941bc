"""``mp-gym demo``: the main job, end to end, on a built-in default.

By default the fit-then-optimize pipeline on ``mp_gym/PandaReach-v0``
(:func:`mp_gym._demo_run.run_demo`): a CartesianDMP fitted to the shipped demonstrations,
the imitation evaluated on seeded held-out contexts, a short CMA-ES refinement, the refined θ
evaluated again, then a results JSON, a learning curve, a trajectory plot and a GIF of one
refined episode (rendered headless). ``--quick`` shrinks every budget (CI smoke test).

``--primitives-only`` runs the primitive-library demo instead: a demonstration (a minimum-jerk
reach with a lift over an obstacle) imitated with a DMP, generalised to new goals and around an
obstacle with the compiled coupling term; it writes ``demo_dmp.png`` and ``demo_dmp.json``.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

NAME = "demo"
HELP = ("run the built-in demo: fit, evaluate, CMA-ES refine, evaluate on PandaReach; writes "
        "results JSON, plots and a GIF")

__all__ = ["HELP", "NAME", "add_arguments", "demonstration", "run", "run_primitives"]

QUICK = {"n_contexts": 4, "budget": 32, "contexts_per_candidate": 1, "evaluator": "serial",
         "render_every": 10, "size": (160, 120)}
"""Tiny budgets of ``--quick`` (a smoke run of every stage)."""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``mp-gym demo``."""
    from mp_gym._demo_run import DemoConfig

    default = DemoConfig()
    parser.add_argument("--output", type=Path, default=Path("mp_gym_demo"),
                        help="folder for the results, plots and video (default: %(default)s)")
    parser.add_argument("--quick", action="store_true",
                        help="tiny budgets (4 contexts, 32 CMA-ES episodes, small GIF)")
    parser.add_argument("--n-contexts", type=int, default=None,
                        help=f"held-out contexts per evaluation (default {default.n_contexts})")
    parser.add_argument("--budget", type=int, default=None,
                        help=f"CMA-ES episodes (default {default.budget})")
    parser.add_argument("--evaluator", choices=("serial", "pool"), default=None,
                        help=f"episodes in this process or a 2-worker pool "
                        f"(default {default.evaluator})")
    parser.add_argument("--seed", type=int, default=0,
                        help="seed of CMA-ES (and of the new goals with --primitives-only)")
    parser.add_argument("--primitives-only", action="store_true",
                        help="the primitive-library demo instead (DMP imitation, new goals, "
                        "obstacle avoidance; no simulation)")
    parser.add_argument("--n-weights", type=int, default=20,
                        help="--primitives-only: basis functions per dimension "
                        "(default: %(default)s)")


def run(args: argparse.Namespace) -> int:
    """Run the demo; returns the exit code."""
    from mp_gym._checks import check_int
    from mp_gym._demo_run import DemoConfig, run_demo

    check_int(args.n_weights, "--n-weights", minimum=2)
    if args.primitives_only:
        return run_primitives(args)
    config = DemoConfig(**QUICK) if args.quick else DemoConfig()
    overrides = {"n_contexts": check_int(args.n_contexts, "--n-contexts", minimum=1)
                 if args.n_contexts is not None else None,
                 "budget": check_int(args.budget, "--budget", minimum=1)
                 if args.budget is not None else None,
                 "evaluator": args.evaluator, "seed": args.seed}
    config = config._replace(**{k: v for k, v in overrides.items() if v is not None})
    check_demo_output(args.output, "demo_results.json")
    from mp_gym._files import RunLock

    with RunLock(args.output):  # a second demo into the same folder is refused
        run_demo(args.output, config)
    return 0


def check_demo_output(output: Path, marker: str) -> None:
    """The output folder must be writable; a previous demo run in it is replaced, and said so
    (the demo's one exception to "an existing run needs --resume or --overwrite")."""
    from mp_gym._files import check_output_dir

    check_output_dir(output)
    if (output / marker).exists():
        print(f"note: replacing the previous demo run in {output}")


def demonstration(n_steps: int = 201) -> tuple[np.ndarray, np.ndarray]:
    """A 3-D reach of 0.5 m along x that lifts 0.15 m over an obstacle at mid-way.

    Returns
    -------
    T : array, shape (n_steps,)
    Y : array, shape (n_steps, 3)
    """
    from mp_gym.policies import generate_minimum_jerk

    X, _, _ = generate_minimum_jerk([0.3, -0.2, 0.2], [0.6, 0.2, 0.15], 1.0, 1.0 / (n_steps - 1))
    s = np.linspace(0.0, 1.0, n_steps)
    X[:, 2] += 0.15 * np.sin(np.pi * s) ** 2
    return s, X


def _plot(path: Path, T: np.ndarray, Y: np.ndarray, rollouts: list[tuple[str, np.ndarray]],
          obstacle: np.ndarray) -> None:
    from matplotlib.figure import Figure

    fig = Figure(figsize=(11, 4.2), layout="constrained")
    ax3d = fig.add_subplot(1, 2, 1, projection="3d")
    ax3d.plot(*Y.T, "k--", lw=2, label="demonstration")
    for label, R in rollouts:
        ax3d.plot(*R.T, lw=1.4, label=label)
    ax3d.scatter(*obstacle, color="red", s=60, label="obstacle")
    ax3d.set(xlabel="x (m)", ylabel="y (m)", zlabel="z (m)", title="Cartesian paths")
    ax3d.legend(fontsize=7, loc="upper left")
    ax = fig.add_subplot(1, 2, 2)
    for d, name in enumerate("xyz"):
        ax.plot(T, Y[:, d], "k--", lw=1.5)
        ax.plot(T, rollouts[0][1][:, d], lw=1.2, label=f"{name} imitation")
    ax.set(xlabel="time (s)", ylabel="position (m)", title="demonstration vs. imitation")
    ax.legend(fontsize=8)
    fig.savefig(path, dpi=110)


def run_primitives(args: argparse.Namespace) -> int:
    """The primitive-library demo (``--primitives-only``); returns the exit code."""
    from mp_gym._checks import check_int
    from mp_gym._files import atomic_write_json
    from mp_gym.policies import DMP, CouplingTermObstacleAvoidance3D

    n_weights = check_int(args.n_weights, "--n-weights", minimum=2)
    output: Path = args.output
    check_demo_output(output, "demo_dmp.json")
    output.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    T, Y = demonstration()
    dmp = DMP(3, execution_time=1.0, dt=0.005, n_weights_per_dim=n_weights).imitate(T, Y)
    _, imitated = dmp.open_loop()
    rollouts = [("imitation", imitated)]
    rng = np.random.default_rng(args.seed)
    goals = Y[-1] + rng.uniform([-0.1, -0.15, -0.05], [0.1, 0.15, 0.1], size=(4, 3))
    _, batch = dmp.open_loop_batch(np.tile(dmp.get_weights(), (4, 1)), goals=goals)
    rollouts += [(f"new goal {i + 1}", R) for i, R in enumerate(batch)]
    obstacle = np.array([0.45, 0.0, 0.32])
    _, avoided = dmp.open_loop(run_t=1.3, coupling_term=CouplingTermObstacleAvoidance3D(
        obstacle, gamma=30.0, beta=3.0))
    rollouts.append(("imitation + obstacle avoidance", avoided))
    elapsed = time.perf_counter() - start
    results = {
        "demo": "DMP imitation and generalisation (mp_gym.policies)",
        "n_weights_per_dim": n_weights,
        "imitation_max_error_m": float(np.abs(imitated - Y).max()),
        "goal_errors_m": [float(np.linalg.norm(R[-1] - g)) for R, g in zip(batch, goals,
                                                                           strict=True)],
        "min_obstacle_distance_m": {
            "without_coupling": float(np.linalg.norm(imitated - obstacle, axis=1).min()),
            "with_coupling": float(np.linalg.norm(avoided - obstacle, axis=1).min()),
        },
        "seconds": elapsed,
    }
    plot_path = output / "demo_dmp.png"
    _plot(plot_path, T, Y, rollouts, obstacle)
    atomic_write_json(output / "demo_dmp.json", results, indent=2)
    print(f"imitation error {results['imitation_max_error_m'] * 1000:.2f} mm, "
          f"goal errors up to {max(results['goal_errors_m']) * 1000:.2f} mm, "
          f"obstacle clearance {results['min_obstacle_distance_m']['without_coupling']:.3f} m "
          f"-> {results['min_obstacle_distance_m']['with_coupling']:.3f} m")
    print(f"wrote {plot_path} and {output / 'demo_dmp.json'} in {elapsed:.2f} s")
    return 0
