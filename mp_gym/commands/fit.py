"""``mp-gym fit``: imitate a demonstration of a task and save the primitive (JSON).

The demonstration comes from the set shipped with the task, or with ``--dataset`` from a
Minari dataset (a folder, or a dataset id under ``MINARI_DATASETS_PATH``; see
``mp-gym record-demos``).
"""

from __future__ import annotations

import argparse
from pathlib import Path

NAME = "fit"
HELP = ("Imitate a task's demonstration (shipped, or from a Minari dataset) with its primitive "
        "and save it as JSON.")

__all__ = ["HELP", "NAME", "add_arguments", "run"]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``mp-gym fit``."""
    parser.add_argument("env_id", help="task id, e.g. mp_gym/DualPandaPanelRotate-v0")
    parser.add_argument("--demo-index", type=int, default=0,
                        help="which demonstration: shipped one, or episode of --dataset "
                        "(default 0)")
    parser.add_argument("--dataset", default=None, metavar="PATH_OR_ID",
                        help="imitate from a Minari dataset (folder or id under "
                        "MINARI_DATASETS_PATH) instead of the shipped set")
    parser.add_argument("--n-weights", type=int, default=None, metavar="N",
                        help="basis functions per dimension (default: 10, the box push 60)")
    parser.add_argument("--output", type=Path, default=None, metavar="FILE",
                        help="primitive file (default: mp_gym_runs/<task>_fit.json)")


def run(args: argparse.Namespace) -> int:
    """Fit, save and print the reproduction error; returns the exit code."""
    from mp_gym._files import check_output_file
    from mp_gym.pipeline import fit

    output = args.output or Path("mp_gym_runs") / f"{args.env_id.split('/')[-1]}_fit.json"
    check_output_file(output)
    output.parent.mkdir(parents=True, exist_ok=True)
    report = fit(args.env_id, demo_index=args.demo_index, n_weights_per_dim=args.n_weights,
                 output=output, dataset=args.dataset)
    print(f"{args.env_id}: {type(report.primitive).__name__} fitted to demonstration "
          f"{report.demo_index} (context {report.context.round(3).tolist()}); reproduction "
          f"error up to {1000 * report.max_position_error_m:.2f} mm / "
          f"{report.max_rotation_error_rad:.4f} rad; wrote {output}")
    return 0
