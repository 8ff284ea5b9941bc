"""``mp-gym check-trajectory``: kinematic feasibility of a TCP pose trajectory.

Reads a ``.npz`` file with the poses ``Y`` — shape (n, 7) single arm, (n, 2, 7) dual arm, or a
stack of demonstrations (N, n, 7) / (N, n, 2, 7) with ``--index`` choosing one — and optional
times ``T`` (n,), or uses the PandaReach demonstrator (``--demo``). Prints a text summary and
writes a PNG plot of the per-step IK residual, joint-limit margin, velocity-limit use and
manipulability.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

NAME = "check-trajectory"
HELP = "Check the kinematic feasibility of a single- or dual-arm TCP pose trajectory."


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Register the command's options."""
    source = parser.add_mutually_exclusive_group(required=True)
    source.add_argument("file", nargs="?", type=Path, help=".npz with Y (poses) and optional T")
    source.add_argument("--demo", action="store_true", help="check a PandaReach demonstration")
    parser.add_argument("--key", default="Y", help="array name of the poses (default Y)")
    parser.add_argument("--index", type=int, default=0, help="demonstration index in a stack")
    parser.add_argument("--dt", type=float, default=None, help="sample period without T (s)")
    parser.add_argument("--seed", type=int, default=0, help="context seed for --demo")
    parser.add_argument(
        "--plot", type=Path, default=Path("check_trajectory.png"), help="PNG output path"
    )
    parser.add_argument("--no-plot", action="store_true", help="text summary only")


def _load(args: argparse.Namespace) -> tuple[np.ndarray, np.ndarray | None, float | None]:
    if args.demo:
        from mp_gym.envs.panda_reach import PandaReach, demonstrate

        env = PandaReach()
        env.reset(seed=args.seed)
        times, poses = demonstrate(env)
        env.close()
        return poses, times, None
    path = Path(args.file)
    if not path.is_file():
        raise FileNotFoundError(f"trajectory file {str(path)!r} does not exist")
    with np.load(path, allow_pickle=False) as archive:
        if args.key not in archive:
            raise ValueError(f"{path.name} has no array {args.key!r}; arrays: {list(archive)}")
        poses = archive[args.key]
        times = archive["T"] if "T" in archive else None
    stacked = (poses.ndim == 3 and poses.shape[-1] == 7 and poses.shape[1] != 2) or poses.ndim == 4
    if stacked:
        if not 0 <= args.index < len(poses):
            raise ValueError(f"`--index` must be in [0, {len(poses)}); got {args.index}")
        poses = poses[args.index]
    if times is not None and times.ndim == 2:
        times = times[args.index]
    return poses, times, args.dt


def _plot(report, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(4, 1, figsize=(8, 9), sharex=True)
    t = report.times
    for a in range(report.position_residual.shape[1]):
        label = f"arm {a}"
        axes[0].plot(t, 1e3 * report.position_residual[:, a], label=f"{label} position (mm)")
        angle = np.degrees(report.angle_residual[:, a])
        axes[0].plot(t, angle, "--", label=f"{label} angle (deg)")
        axes[1].plot(t, report.limit_margin[:, a], label=label)
        axes[2].plot(t, 100 * report.velocity_use[:, a], label=label)
        axes[3].plot(t, report.manipulability[:, a], label=label)
    titles = ["IK residual", "joint-limit margin (rad)", "velocity-limit use (%)",
              "manipulability sqrt(det(J J^T))"]
    for ax, title in zip(axes, titles, strict=True):
        ax.set_title(title, fontsize=10)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    axes[-1].set_xlabel("time (s)")
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    plt.close(fig)


def run(args: argparse.Namespace) -> int:
    """Run the check; exit code 0 if feasible, 1 otherwise."""
    from mp_gym._files import check_output_file
    from mp_gym.envs._feasibility import check_trajectory

    if not args.no_plot:
        check_output_file(args.plot, "--plot")

    poses, times, dt = _load(args)
    report = check_trajectory(poses, times, dt=dt)
    print(report.summary())
    if not args.no_plot:
        _plot(report, args.plot)
        print(f"plot written to {args.plot}")
    return 0 if report.feasible else 1
