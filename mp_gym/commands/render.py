"""``mp-gym render``: a video (GIF or MP4) of an episode, rendered headless.

Renders the task's scripted demonstrator on a seeded context with the fast preset (no
shadows, reflections or antialiasing: about 100 frames/s at 320×240 on the CPU). Rendering a
refined policy file arrives with the fit-then-optimize pipeline.
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

NAME = "render"
HELP = "Render an episode of a task's scripted demonstrator to a GIF or MP4 file."

__all__ = ["HELP", "NAME", "add_arguments", "render_demonstrator", "run"]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``mp-gym render``."""
    parser.add_argument("env_id", help="step-based task id, e.g. mp_gym/PandaReach-v0 "
                        "(see mp-gym list)")
    parser.add_argument("--seed", type=int, default=0, help="context seed (default 0)")
    parser.add_argument("--output", type=Path, default=None,
                        help="video file, .gif or .mp4 (default: <task>_seed<seed>.gif)")
    parser.add_argument("--size", type=int, nargs=2, default=(320, 240), metavar=("W", "H"),
                        help="frame size (default 320 240; at most 640 480)")
    parser.add_argument("--every", type=int, default=2,
                        help="keep every n-th control step (default 2: 25 frames/s)")
    parser.add_argument("--camera", default="front", help="scene camera (front, side, top)")
    parser.add_argument("--quality", choices=("fast", "high"), default="fast",
                        help="render preset (high: shadows, reflections, antialiasing; slow)")


def render_demonstrator(env_id: str, seed: int, output: Path, *, size: tuple[int, int],
                        every: int, camera: str, quality: str) -> tuple[Path, dict]:
    """Run the scripted demonstrator of ``env_id`` and write the video; returns (path, info)."""
    os.environ.setdefault("MUJOCO_GL", "egl")
    import importlib

    import gymnasium as gym

    import mp_gym  # noqa: F401  (registers the ids)
    from mp_gym._video import FrameRecorder, write_video
    from mp_gym.envs.demonstrator_success import DEMONSTRATORS

    if env_id not in DEMONSTRATORS:
        raise ValueError(f"no scripted demonstrator for {env_id!r}; known: "
                         f"{', '.join(sorted(DEMONSTRATORS))}")
    module, function = DEMONSTRATORS[env_id].split(":")
    demonstrate = getattr(importlib.import_module(module), function)
    env = gym.make(env_id, render_mode="rgb_array", width=size[0], height=size[1],
                   camera=camera, render_quality=quality).unwrapped
    try:
        with FrameRecorder(env, every=every) as recorder:
            info = demonstrate(env, seed)
        fps = env.metadata["render_fps"] / every
    finally:
        env.close()
    return write_video(output, recorder.frames, fps), info


def run(args: argparse.Namespace) -> int:
    """Render and report; returns the exit code."""
    from mp_gym._checks import check_int

    every = check_int(args.every, "--every", minimum=1)
    output = args.output or Path(f"{args.env_id.split('/')[-1]}_seed{args.seed}.gif")
    start = time.perf_counter()
    path, info = render_demonstrator(args.env_id, args.seed, output, size=tuple(args.size),
                                     every=every, camera=args.camera, quality=args.quality)
    print(f"{args.env_id} seed {args.seed}: success {bool(info.get('is_success'))}; "
          f"wrote {path} in {time.perf_counter() - start:.1f} s")
    return 0
