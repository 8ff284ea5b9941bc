"""Condition a contextual ProMP on an unseen panel width.

Synthetic kinematic demonstrations of a dual-arm panel rotation: the panel frame is lifted and
turned about the vertical axis with a minimum-jerk profile while the two hands hold it at its
ends, ``+-width / 2`` along the panel's y axis. Demonstrations at three widths (with small
random variations of the lift and the turn) are turned into ProMP weights, a Gaussian mixture is
fitted over [width, weights], and conditioning on a width that was never demonstrated gives a
ProMP for it. The script prints how far the conditioned mean is from the exact kinematics of
that width and saves two plots: the per-dimension distribution of the hand positions and the
3-D hand poses.

    python examples/condition_contextual_promp.py --output-dir /tmp/cpromp
    python examples/condition_contextual_promp.py --quick --output-dir /tmp/cpromp
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from mp_gym.plotting import plot_distribution, plot_pose_trajectories_3d, plot_trajectories
from mp_gym.policies import ContextualProMP

PANEL_START = np.array([0.5, 0.0, 0.3])
LIFT = np.array([0.05, 0.0, 0.25])
TURN = 1.2  # rad about z


def _quat_z(angle: np.ndarray) -> np.ndarray:
    """Quaternions (w, x, y, z) of rotations about z, shape (n, 4)."""
    return np.stack([np.cos(angle / 2), 0 * angle, 0 * angle, np.sin(angle / 2)], axis=-1)


def _quat_product(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product of w-first quaternions (broadcasting over leading axes)."""
    aw, ax, ay, az = np.moveaxis(a, -1, 0)
    bw, bx, by, bz = np.moveaxis(b, -1, 0)
    return np.stack([aw * bw - ax * bx - ay * by - az * bz,
                     aw * bx + ax * bw + ay * bz - az * by,
                     aw * by - ax * bz + ay * bw + az * bx,
                     aw * bz + ax * by - ay * bx + az * bw], axis=-1)


def panel_rotation(T: np.ndarray, width: float, lift: np.ndarray = LIFT,
                   turn: float = TURN) -> np.ndarray:
    """Hand poses ``[left (x, y, z, qw, qx, qy, qz), right (...)]``, shape (n_steps, 14)."""
    s = T / T[-1]
    profile = 10 * s**3 - 15 * s**4 + 6 * s**5  # minimum jerk from 0 to 1
    centre = PANEL_START + profile[:, None] * lift
    angle = turn * profile
    q_panel = _quat_z(angle)
    side = np.stack([-np.sin(angle), np.cos(angle), 0 * angle], axis=-1)  # panel y axis
    poses = []
    for sign in (1.0, -1.0):
        grasp = np.array([np.cos(np.pi / 4), -sign * np.sin(np.pi / 4), 0.0, 0.0])
        position = centre + sign * 0.5 * width * side
        poses.append(np.hstack([position, _quat_product(q_panel, grasp)]))
    return np.hstack(poses)


def demonstrations(widths: list[float], n_per_width: int, T: np.ndarray,
                   rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    Ys, contexts = [], []
    for width in widths:
        for _ in range(n_per_width):
            lift = LIFT + rng.normal(0.0, 0.01, 3)
            turn = TURN + rng.normal(0.0, 0.03)
            Ys.append(panel_rotation(T, width, lift, turn))
            contexts.append([width])
    return np.array(Ys), np.array(contexts)


def run(quick: bool, output_dir: Path, new_width: float) -> dict[str, float]:
    rng = np.random.default_rng(0)
    T = np.linspace(0.0, 2.0, 51 if quick else 101)
    widths = [0.4, 0.6, 0.8]
    Ys, contexts = demonstrations(widths, 2 if quick else 6, T, rng)
    cpromp = ContextualProMP(n_dims=14, n_weights_per_dim=8 if quick else 12,
                             n_components=1, reg_covar=1e-8).imitate(T, Ys, contexts)
    promp = cpromp.condition_context([new_width])
    mean = promp.mean_trajectory(T)
    std = np.sqrt(promp.var_trajectory(T))
    truth = panel_rotation(T, new_width)
    hand_distance = np.linalg.norm(mean[:, :3] - mean[:, 7:10], axis=1)
    result = {
        "max_position_error_m": float(np.abs(mean[:, [0, 1, 2, 7, 8, 9]]
                                             - truth[:, [0, 1, 2, 7, 8, 9]]).max()),
        "max_hand_distance_error_m": float(np.abs(hand_distance - new_width).max()),
        "max_position_std_m": float(std[:, [0, 1, 2, 7, 8, 9]].max()),
    }
    output_dir.mkdir(parents=True, exist_ok=True)
    names = ["left x", "left y", "left z", "right x", "right y", "right z"]
    cols = [0, 1, 2, 7, 8, 9]
    fig = plot_trajectories(T, Ys[:, :, cols], color="0.7", lw=0.8, dim_names=names)
    fig = plot_distribution(T, mean[:, cols], std[:, cols], fig=fig, color="C1",
                            label=f"conditioned on width {new_width} m", dim_names=names)
    plot_trajectories(T, truth[:, cols], fig=fig, color="k", ls="--", lw=1.0, dim_names=names)
    fig.suptitle("demonstrations (grey), conditioned ProMP (orange), exact (dashed)")
    fig.savefig(output_dir / "contextual_promp_positions.png", dpi=100)
    poses = np.stack([mean[:, :7], mean[:, 7:]])
    fig3d = plot_pose_trajectories_3d(poses, n_frames=6, s=0.05, labels=["left", "right"])
    fig3d.savefig(output_dir / "contextual_promp_poses.png", dpi=100)
    return result


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="tiny budget (CI smoke run)")
    parser.add_argument("--new-width", type=float, default=0.7, help="unseen width (m)")
    parser.add_argument("--output-dir", type=Path, default=Path("contextual_promp_output"))
    args = parser.parse_args()
    result = run(args.quick, args.output_dir, args.new_width)
    for key, value in result.items():
        print(f"{key}: {value:.4g}")
    print(f"plots written to {args.output_dir}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
