"""Run PandaReach's scripted demonstrator, check its feasibility and save a GIF of it.

For a few seeded contexts the script resets ``mp_gym/PandaReach-v0``, generates the scripted
demonstration (minimum-jerk position, slerp orientation), checks it kinematically with
``check_trajectory`` and executes it in the env with delta actions; it prints the end errors
and writes a GIF of the first episode rendered headless with the fast preset.

    python examples/reach_with_demonstrator.py --output-dir /tmp/reach
    python examples/reach_with_demonstrator.py --quick --output-dir /tmp/reach
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")

import gymnasium as gym
import imageio.v2 as imageio

import mp_gym  # noqa: F401  (registers the ids)
from mp_gym.envs import check_trajectory
from mp_gym.envs.panda_reach import demonstrate, poses_to_actions


def run(quick: bool = False, output_dir: Path = Path(".")) -> dict:
    """Run the demonstrations; return the success count and the GIF path."""
    seeds = [0] if quick else [0, 1, 2]
    size = (96, 96) if quick else (320, 240)
    every = 10 if quick else 3
    env = gym.make(
        "mp_gym/PandaReach-v0", render_mode="rgb_array", width=size[0], height=size[1]
    ).unwrapped
    output_dir.mkdir(parents=True, exist_ok=True)
    gif = output_dir / "panda_reach.gif"
    successes, frames = 0, []
    for seed in seeds:
        env.reset(seed=seed)
        times, poses = demonstrate(env, start=env.target_pose(0))  # the randomised start
        report = check_trajectory(poses, times)
        info = {}
        for k, action in enumerate(poses_to_actions(env, poses)):
            _, _, _, truncated, info = env.step(action)
            if seed == seeds[0] and k % every == 0:
                frames.append(env.render())
            if truncated:
                break
        successes += bool(info["is_success"])
        print(
            f"seed {seed}: context {env.context.round(3)}, feasible {report.feasible}, "
            f"end error {1e3 * info['position_error']:.2f} mm / "
            f"{info['angle_error']:.4f} rad, success {info['is_success']}"
        )
    env.close()
    imageio.mimsave(gif, frames, duration=every * env.dt, loop=0)
    print(f"{successes}/{len(seeds)} successful; GIF written to {gif}")
    return {"successes": successes, "episodes": len(seeds), "gif": gif}


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="tiny budget (CI smoke run)")
    parser.add_argument("--output-dir", type=Path, default=Path("."))
    args = parser.parse_args()
    run(quick=args.quick, output_dir=args.output_dir)
