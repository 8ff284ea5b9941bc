"""``mp-gym render``: a video (GIF or MP4) of an episode, rendered headless.

Renders, on the context of ``reset(seed=S)``, the task's scripted demonstrator (default), the
best θ of an ``mp-gym optimize`` run (``--results``) or the deterministic policy of an
``mp-gym train-rl`` model (``--model``), with the fast preset by default (no shadows,
reflections or antialiasing: about 100 frames/s at 320×240 on the CPU). θ and episodic RL
policies run closed loop through the step-based env, as the residual policy does.
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path
from typing import Any

import numpy as np

NAME = "render"
HELP = "Render an episode (scripted demonstrator, CMA-ES θ or RL model) to a GIF or MP4 file."

__all__ = ["HELP", "NAME", "add_arguments", "render_demonstrator", "render_model", "render_results",
           "run"]

EPILOG = """\
examples:
  mp-gym render mp_gym/PandaReach-v0 --seed 3                  the scripted demonstrator
  mp-gym render mp_gym/PandaReach-v0 --results mp_gym_runs/optimize/results.json
  mp-gym render mp_gym/PandaReach-v0 --model mp_gym_runs/train_rl --output reach.mp4
"""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``mp-gym render``."""
    parser.formatter_class = argparse.RawDescriptionHelpFormatter
    parser.epilog = EPILOG
    parser.add_argument("env_id", help="step-based task id, e.g. mp_gym/PandaReach-v0 "
                        "(see mp-gym list)")
    source = parser.add_mutually_exclusive_group()
    source.add_argument("--model", type=Path, default=None,
                        help="RL model of mp-gym train-rl (model.zip, model.json or the run "
                        "folder): render its deterministic policy")
    source.add_argument("--results", type=Path, default=None,
                        help="results.json of mp-gym optimize: render its best θ")
    from mp_gym.commands.evaluate import add_trust_model_argument

    add_trust_model_argument(parser)
    parser.add_argument("--seed", type=int, default=0,
                        help="context seed: the context of reset(seed=S) (default 0)")
    parser.add_argument("--output", type=Path, default=None,
                        help="video file, .gif or .mp4 (default: <task>_seed<seed>.gif)")
    parser.add_argument("--size", type=int, nargs=2, default=(320, 240), metavar=("W", "H"),
                        help="frame size (default 320 240; at most 640 480)")
    parser.add_argument("--every", type=int, default=2,
                        help="keep every n-th control step (default 2: 25 frames/s)")
    parser.add_argument("--camera", default=None,
                        help="scene camera: task (the task's own view, the default), front, "
                        "side, top")
    parser.add_argument("--quality", choices=("fast", "high"), default="fast",
                        help="render preset (high: shadows, reflections, antialiasing; slow)")


def _render_kwargs(size: tuple[int, int], camera: str | None, quality: str) -> dict[str, Any]:
    kwargs = {"width": size[0], "height": size[1], "render_quality": quality}
    return kwargs if camera is None else {**kwargs, "camera": camera}


def render_demonstrator(env_id: str, seed: int, output: Path, *, size: tuple[int, int],
                        every: int, camera: str | None, quality: str) -> tuple[Path, dict]:
    """Run the scripted demonstrator of ``env_id`` and write the video; returns (path, info)."""
    os.environ.setdefault("MUJOCO_GL", "egl")
    import importlib

    import gymnasium as gym

    import mp_gym  # noqa: F401  (registers the ids)
    from mp_gym._video import FrameRecorder, goal_caption, write_video
    from mp_gym.envs.demonstrator_success import DEMONSTRATORS

    if env_id not in DEMONSTRATORS:
        raise ValueError(f"no scripted demonstrator for {env_id!r}; known: "
                         f"{', '.join(sorted(DEMONSTRATORS))}")
    module, function = DEMONSTRATORS[env_id].split(":")
    demonstrate = getattr(importlib.import_module(module), function)
    env = gym.make(env_id, render_mode="rgb_array",
                   **_render_kwargs(size, camera, quality)).unwrapped
    try:
        with FrameRecorder(env, every=every) as recorder:
            info = demonstrate(env, seed)
        fps = env.metadata["render_fps"] / every
    finally:
        env.close()
    return write_video(output, recorder.frames, fps, caption=goal_caption(env_id)), info


def render_results(env_id: str, results: Path, seed: int, output: Path, *,
                   size: tuple[int, int], every: int, camera: str | None, quality: str
                   ) -> tuple[Path, dict]:
    """Run the best θ of an ``mp-gym optimize`` results.json closed loop at the context of
    ``reset(seed=seed)`` and write the video; returns (path, info)."""
    os.environ.setdefault("MUJOCO_GL", "egl")
    from mp_gym._video import goal_caption, write_video
    from mp_gym.commands.evaluate import check_same_env, theta_from_results
    from mp_gym.episodic import make_episodic

    theta, spec = theta_from_results(results)
    check_same_env(env_id, spec.env_id, results)
    env_kwargs = {**spec.env_kwargs, **_render_kwargs(size, camera, quality)}
    episodic = make_episodic(spec.env_id, spec.primitive, mode=spec.mode, learn=spec.learn,
                             objective=spec.objective, env_kwargs=env_kwargs,
                             render_mode="rgb_array")
    try:
        episodic.reset(seed=seed)
        frames, fps, info = episodic.render_episode(np.asarray(theta, dtype=float),
                                                    every=every)
    finally:
        episodic.close()
    return write_video(output, frames, fps, caption=goal_caption(env_id)), info


def render_model(env_id: str, path: Path, seed: int, output: Path, *, size: tuple[int, int],
                 every: int, camera: str | None, quality: str, trust_model: bool = False
                 ) -> tuple[Path, dict]:
    """Run a saved RL model's deterministic policy at the context of ``reset(seed=seed)`` and
    write the video; returns (path, info)."""
    os.environ.setdefault("MUJOCO_GL", "egl")
    from mp_gym._rl._render import record_policy
    from mp_gym._video import goal_caption, write_video
    from mp_gym.commands.evaluate import load_model_for

    model, config = load_model_for(env_id, path, trust_model)
    frames, fps, info = record_policy(model, config, seed, every=every,
                                      render_kwargs=_render_kwargs(size, camera, quality))
    return write_video(output, frames, fps, caption=goal_caption(env_id)), info


def run(args: argparse.Namespace) -> int:
    """Render and report; returns the exit code."""
    from mp_gym._checks import check_int
    from mp_gym._files import check_output_file

    every = check_int(args.every, "--every", minimum=1)
    output = args.output or Path(f"{args.env_id.split('/')[-1]}_seed{args.seed}.gif")
    check_output_file(output)
    options = {"size": tuple(args.size), "every": every, "camera": args.camera,
               "quality": args.quality}
    start = time.perf_counter()
    if args.model is not None:
        what = f"model {args.model}"
        path, info = render_model(args.env_id, args.model, args.seed, output, **options,
                                  trust_model=args.trust_model)
    elif args.results is not None:
        what = f"best θ of {args.results}"
        path, info = render_results(args.env_id, args.results, args.seed, output, **options)
    else:
        what = "scripted demonstrator"
        path, info = render_demonstrator(args.env_id, args.seed, output, **options)
    print(f"{args.env_id} seed {args.seed} ({what}): success {bool(info.get('is_success'))}; "
          f"wrote {path} in {time.perf_counter() - start:.1f} s")
    return 0
