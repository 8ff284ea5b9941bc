"""Controller honesty figures: tracking accuracy and peak joint accelerations of the demos.

- Tracking of a 2 s minimum-jerk move (0.21 m, 60° yaw about world z) at 500 Hz, one Panda and
  two (mirrored moves): RMS position and orientation error of the measured TCP against the
  desired pose sampled at every physics step (``CartesianController.track``).
- Every shipped demonstration (``assets/demos/*.npz``) replayed as absolute pose targets through
  ``MPGymEnv.run_targets``: the peak |acceleration| and |jerk| of the joint reference (what
  the controller limits) and the peak |measured joint acceleration| (the change of ``qvel``
  over every physics step / dt), as fractions of the Franka limits, and the replay's success;
  each demonstration resets with its recorded seed (its start noise and physics).

Run ``python benchmarks/controller_limits.py``; results go to
``benchmarks/results/controller_limits.json`` with the reference limited to the acceleration and
jerk limits (``LIMIT_REFERENCE_RATES``, off by default); ``--unlimited``: without them (the
default robot), ``controller_limits_unlimited.json``.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _timing import write_results

from mp_gym.assets import asset_path
from mp_gym.envs import _robots
from mp_gym.envs._controller import CartesianController
from mp_gym.envs._robots import PANDA_ACCELERATION_LIMITS, PANDA_JERK_LIMITS
from mp_gym.envs._scene import DUAL_ARM_Y, SceneBuilder, panda
from mp_gym.envs.dual_panda_panel_rotate import DualPandaPanelRotate
from mp_gym.envs.panda_box_push import PandaBoxPush
from mp_gym.envs.panda_reach import PandaReach
from mp_gym.policies._rotations import (
    minimum_jerk,
    quaternion_angle,
    quaternion_exp,
    quaternion_product,
)

DEMOS = {  # demo file, task, gripper command, whether Y[0] is the start pose
    "PandaReach": ("panda_reach.npz", PandaReach, 1.0, True),
    "PandaBoxPush": ("panda_box_push.npz", PandaBoxPush, -1.0, False),
    "DualPandaPanelRotate": ("dual_panda_panel_rotate.npz", DualPandaPanelRotate, -1.0, False),
}


def tracking(n_arms: int, duration: float = 2.0) -> dict[str, float]:
    """RMS tracking errors (mm, degrees) of the minimum-jerk move with 60° yaw."""
    builder = SceneBuilder()
    ys = [0.0] if n_arms == 1 else [DUAL_ARM_Y, -DUAL_ARM_Y]
    for k, y in enumerate(ys):
        builder.add_arm(panda(), prefix="" if n_arms == 1 else ("left_", "right_")[k],
                        pos=(0.0, y, 0.0))
    scene = builder.compile()
    data = mujoco.MjData(scene.model)
    mujoco.mj_resetDataKeyframe(scene.model, data, scene.home_key)
    mujoco.mj_forward(scene.model, data)
    ctrl = CartesianController(scene.model, data, scene.arms)
    start = ctrl.tcp_state().copy()
    dt = float(scene.model.opt.timestep)
    n = round(duration / dt) + 1
    s, ds, _ = minimum_jerk(np.arange(n) * dt / duration)
    moves = [(np.array([0.1, 0.15, -0.1]), np.pi / 3)] if n_arms == 1 else [
        (np.array([0.1, -0.1, -0.05]), np.pi / 3), (np.array([0.1, 0.1, -0.05]), -np.pi / 3)]
    pos = np.zeros((n, n_arms, 3))
    quat = np.zeros((n, n_arms, 4))
    vel = np.zeros((n, n_arms, 6))
    for a, (dp, yaw) in enumerate(moves):
        pos[:, a] = start[a, :3] + s[:, None] * dp
        quat[:, a] = quaternion_product(quaternion_exp(np.outer(s * yaw, [0, 0, 1])),
                                        start[a, 3:7])
        vel[:, a, :3] = (ds / duration)[:, None] * dp
        vel[:, a, 5] = ds / duration * yaw
    pos_err, ang_err = [], []
    for i in range(n):
        measured = ctrl.tcp_state()
        pos_err.append(np.linalg.norm(measured[:, :3] - pos[i], axis=1))
        ang_err.append(quaternion_angle(measured[:, 3:7], quat[i]))
        ctrl.track(pos[i:i + 1], quat[i:i + 1], vel[i:i + 1])
    return {"position_rms_mm": 1e3 * float(np.sqrt(np.mean(np.square(pos_err)))),
            "orientation_rms_deg": float(np.degrees(np.sqrt(np.mean(np.square(ang_err)))))}


def demo_peaks(task: str) -> dict[str, Any]:
    """Replay every demonstration of ``task``; peaks over all demos and joints."""
    file, cls, gripper, has_start = DEMOS[task]
    env = cls(action_mode="absolute")
    limits_a, limits_j = np.array(PANDA_ACCELERATION_LIMITS), np.array(PANDA_JERK_LIMITS)
    worst = {"acceleration": 0.0, "jerk": 0.0, "measured_acceleration": 0.0}
    peaks_abs = {k: np.zeros(7) for k in worst}
    wins = 0
    with np.load(asset_path("demos", file)) as demos:
        poses_all, contexts, seeds = demos["Y"], demos["contexts"], demos["seeds"]
    for poses, context, seed in zip(poses_all, contexts, seeds, strict=True):
        # the demo's own seed: its start noise and physics (another start makes the first
        # target jump, which is not the demonstration's acceleration)
        env.reset(seed=int(seed), options={"context": context})
        poses = poses.reshape(poses.shape[0], env.n_arms, 7)
        outcome = env.run_targets(poses[1:] if has_start else poses, gripper)
        wins += bool(outcome.success)
        for a in range(env.n_arms):
            peaks = env.controller.peaks(a)
            for key, value in peaks.items():
                peaks_abs[key] = np.maximum(peaks_abs[key], value)
                limit = limits_j if key == "jerk" else limits_a
                worst[key] = max(worst[key], float(np.max(value / limit)))
    env.close()
    return {"demos": len(contexts), "replay_success": wins,
            "peak_over_limit": worst,
            "peaks": {k: v.round(3).tolist() for k, v in peaks_abs.items()}}


def main(argv: list[str] | None = None) -> dict[str, Any]:
    """Measure, print, write the JSON; returns the results."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--unlimited", action="store_true",
                        help="no acceleration/jerk limits on the reference (the default robot)")
    args = parser.parse_args(argv)
    _robots.LIMIT_REFERENCE_RATES = not args.unlimited  # panda() reads it at call time
    results: dict[str, Any] = {"tracking": {"one_arm": tracking(1), "two_arms": tracking(2)},
                               "limited": not args.unlimited}
    for name, value in results["tracking"].items():
        print(f"tracking {name}: {value['position_rms_mm']:.3f} mm RMS, "
              f"{value['orientation_rms_deg']:.4f} deg RMS")
    results["demos"] = {}
    for task in DEMOS:
        results["demos"][task] = demo_peaks(task)
        r = results["demos"][task]
        p = r["peak_over_limit"]
        print(f"{task}: {r['replay_success']}/{r['demos']} replayed successfully; peak / limit: "
              f"reference acceleration {p['acceleration']:.2f}, jerk {p['jerk']:.2f}, "
              f"measured acceleration {p['measured_acceleration']:.2f}")
    name = "controller_limits_unlimited" if args.unlimited else "controller_limits"
    print(f"wrote {write_results(name, results)}")
    return results


if __name__ == "__main__":
    main()
