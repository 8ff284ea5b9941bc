"""Imitate a dual-arm panel rotation and generalise it to a panel of another width.

The demonstration: two hands hold a panel at its two ends while the panel is lifted and
rotated (a minimum-jerk motion of the panel frame; the grasps are fixed in that frame). A
``DualCartesianDMP`` imitates it; a ``CouplingTermDualCartesianPose`` keeps the hands at the
relative pose the panel imposes. To carry a panel of another width the start, the goal and
the coupling's desired relative pose are changed; the weights stay. The script prints the
worst deviation from the rigid grasp along the way and saves a plot of both arms.

    python examples/imitate_dual_panel_rotation.py --output-dir /tmp/panel
    python examples/imitate_dual_panel_rotation.py --quick --output-dir /tmp/panel
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from mp_gym.policies import (
    CouplingTermDualCartesianPose,
    DualCartesianDMP,
    object_frame_grasp_trajectories,
    panel_grasp_poses,
    panel_rotation_demo,
    poses_to_transforms,
    relative_pose,
)
from mp_gym.policies._pose import (
    quaternion_conjugate,
    quaternion_exp,
    quaternion_log,
    quaternion_product,
)

PANEL_START = np.array([0.5, 0.0, 0.3, 1.0, 0.0, 0.0, 0.0])
PANEL_GOAL = np.hstack(([0.55, 0.0, 0.55], quaternion_exp(np.array([0.0, 0.0, 1.2]))))


def grasp_error(Y: np.ndarray, width: float) -> tuple[float, float]:
    """Worst deviation of the hands' relative pose from the rigid grasp (m, rad)."""
    left, right = panel_grasp_poses(width)
    target = relative_pose(left, right)
    rel = relative_pose(Y[:, :7], Y[:, 7:])
    rotation = quaternion_log(quaternion_product(quaternion_conjugate(target[3:]), rel[:, 3:]))
    return (float(np.abs(rel[:, :3] - target[:3]).max()),
            float(np.linalg.norm(rotation, axis=1).max()))


def run(width: float, new_width: float, dt: float, output_dir: Path) -> dict[str, float]:
    T, Y = panel_rotation_demo(width, PANEL_START, PANEL_GOAL, 1.0, dt)
    dmp = DualCartesianDMP(execution_time=1.0, dt=dt, int_dt=min(dt, 0.001),
                           n_weights_per_dim=15).imitate(T, Y)

    # new panel: start and goal from the same panel motion with the new grasps
    left, right = panel_grasp_poses(new_width)
    starts = object_frame_grasp_trajectories(PANEL_START, left, right)
    goals = object_frame_grasp_trajectories(PANEL_GOAL, left, right)
    dmp.configure(start_y=np.hstack(starts), goal_y=np.hstack(goals))
    _, Y_free = dmp.open_loop()
    coupling = CouplingTermDualCartesianPose(
        poses_to_transforms(relative_pose(left, right)), lf=(1.0, 1.0), k=1.0, c1=50.0,
        c2=300.0)
    T_new, Y_new = dmp.open_loop(coupling_term=coupling)

    result = {"demo_width": width, "new_width": new_width}
    result["free_position_error_m"], result["free_rotation_error_rad"] = grasp_error(
        Y_free, new_width)
    result["coupled_position_error_m"], result["coupled_rotation_error_rad"] = grasp_error(
        Y_new, new_width)
    _plot(T, Y, T_new, Y_new, Y_free, width, new_width, output_dir / "dual_panel_rotation.png")
    return result


def _plot(T, Y, T_new, Y_new, Y_free, width, new_width, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig = plt.figure(figsize=(11, 5))
    ax = fig.add_subplot(1, 2, 1, projection="3d")
    for data, style, label in ((Y, "-", f"demo, width {width:g} m"),
                               (Y_free, ":", f"width {new_width:g} m, uncoupled"),
                               (Y_new, "--", f"width {new_width:g} m, coupled")):
        ax.plot(*data[:, :3].T, style, color="tab:blue", label=f"left, {label}")
        ax.plot(*data[:, 7:10].T, style, color="tab:red", label=f"right, {label}")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_zlabel("z (m)")
    ax.legend(fontsize=6)
    ax2 = fig.add_subplot(1, 2, 2)
    ax2.plot(T, np.linalg.norm(Y[:, :3] - Y[:, 7:10], axis=1), label="demo")
    ax2.plot(T_new, np.linalg.norm(Y_free[:, :3] - Y_free[:, 7:10], axis=1), ":",
             label="new width, uncoupled")
    ax2.plot(T_new, np.linalg.norm(Y_new[:, :3] - Y_new[:, 7:10], axis=1), "--",
             label="new width, coupled")
    ax2.set_xlabel("t (s)")
    ax2.set_ylabel("distance between the hands (m)")
    ax2.legend()
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--width", type=float, default=0.4, help="demonstrated width (m)")
    parser.add_argument("--new-width", type=float, default=0.6, help="width to carry (m)")
    parser.add_argument("--output-dir", type=Path, default=Path("dual_panel_rotation"))
    parser.add_argument("--quick", action="store_true", help="coarse time step (CI smoke run)")
    args = parser.parse_args()
    result = run(args.width, args.new_width, 0.01 if args.quick else 0.002, args.output_dir)
    for key, value in result.items():
        print(f"{key}: {value:.4g}")
    print(f"plot written to {args.output_dir / 'dual_panel_rotation.png'}")


if __name__ == "__main__":
    main()
