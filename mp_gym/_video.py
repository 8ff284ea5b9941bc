"""Recording episodes as GIF or MP4 (headless; MUJOCO_GL=egl is set before mujoco loads)."""

from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["GOAL_CAPTIONS", "VIDEO_SUFFIXES", "FrameRecorder", "caption_frames", "goal_caption",
           "write_video"]

VIDEO_SUFFIXES = (".gif", ".mp4")

GOAL_CAPTIONS = {
    "PandaReach": "Goal: bring the gripper to the green sphere and turn it like the sphere's "
                  "coloured axes",
    "PandaBoxPush": "Goal: push the orange box with the rod onto the green square and turn it "
                    "like the square",
    "DualPandaPanelRotate": "Goal: both arms grip the blue panel at its handles, lift it and "
                            "turn it onto the green outline",
    "PandaPickPlace": "Goal: pick up the cube and place it at the green marker (on the table: "
                      "let go; in the air: hold it)",
    "PandaDoorOpen": "Goal: lift the door's lever to unlatch it, then pull the door open",
}
"""One line per task saying what a frame shows (keyed by the task's class name)."""


def goal_caption(env_id: str) -> str | None:
    """The caption of a task id (step-based or episodic: ``mp_gym/PandaReach-ProMP-v0``)."""
    name = env_id.split("/")[-1].rsplit("-v", 1)[0].split("-")[0]
    return GOAL_CAPTIONS.get(name)


def _wrap(text: str, font: object, width: float) -> list[str]:
    lines: list[str] = []
    for word in text.split():
        if lines and font.getlength(f"{lines[-1]} {word}") <= width:  # type: ignore[attr-defined]
            lines[-1] += f" {word}"
        else:
            lines.append(word)
    return lines


def caption_frames(frames: list[np.ndarray], text: str) -> list[np.ndarray]:
    """Frames (H, W, 3) uint8 with ``text`` on a dark band across the top (Pillow).

    The text is wrapped to the frame width; the font size scales with it (11 px at 320 px).
    """
    from PIL import Image, ImageDraw, ImageFont

    out = []
    for frame in frames:
        width = frame.shape[1]
        size = max(9, round(width / 29))
        font = ImageFont.load_default(size=size)
        lines = _wrap(text, font, width - 8)
        image = Image.fromarray(np.ascontiguousarray(frame[..., :3]))
        draw = ImageDraw.Draw(image, "RGBA")
        draw.rectangle((0, 0, width, len(lines) * (size + 3) + 4), fill=(0, 0, 0, 170))
        for i, line in enumerate(lines):
            draw.text((4, 2 + i * (size + 3)), line, fill=(255, 255, 255, 255), font=font)
        out.append(np.asarray(image))
    return out


class FrameRecorder:
    """Render every ``every``-th step of an env while some code drives it.

    Used as a context manager around code that calls ``env.step`` (a scripted demonstrator,
    a policy rollout): the instance's ``step`` is wrapped for the duration and restored after.

    Parameters
    ----------
    env : MPGymEnv
        Unwrapped env with ``render_mode="rgb_array"``.
    every : int, optional
        Keep one frame out of ``every`` steps.
    """

    def __init__(self, env: Any, every: int = 1) -> None:
        if getattr(env, "render_mode", None) != "rgb_array":
            raise ValueError("FrameRecorder needs an env made with render_mode='rgb_array'")
        if every < 1:
            raise ValueError(f"`every` must be >= 1; got {every}")
        self.env = env
        self.every = every
        self.frames: list[np.ndarray] = []
        self._count = 0
        self._step: Callable[..., Any] | None = None

    def __enter__(self) -> FrameRecorder:
        self._step = self.env.step

        def step(action: Any) -> Any:
            result = self._step(action)
            if self._count % self.every == 0:
                self.frames.append(self.env.render())
            self._count += 1
            return result

        self.env.step = step
        return self

    def __exit__(self, *exc: object) -> None:
        del self.env.step  # the instance attribute; the class method is visible again


def write_video(path: str | os.PathLike[str], frames: list[np.ndarray], fps: float, *,
                caption: str | None = None) -> Path:
    """Write RGB frames (H, W, 3) uint8 to a GIF or an MP4 file; returns the path.

    MP4 needs the ``imageio-ffmpeg`` package (a dependency of mp_gym), GIF only Pillow.
    ``caption`` is drawn across the top of every frame (:func:`caption_frames`).
    """
    import imageio

    path = Path(path)
    if path.suffix.lower() not in VIDEO_SUFFIXES:
        raise ValueError(f"video file must end in {' or '.join(VIDEO_SUFFIXES)}; got {path.name}")
    if not frames:
        raise ValueError("no frames to write")
    path.parent.mkdir(parents=True, exist_ok=True)
    if caption:
        frames = caption_frames(frames, caption)
    stack = np.stack(frames)
    if path.suffix.lower() == ".gif":
        imageio.v3.imwrite(path, stack, duration=1000.0 / fps, loop=0)
    else:  # through imageio-ffmpeg, which bundles an ffmpeg binary
        # H.264 players want sizes divisible by 16: pad with the border pixels
        pad_h, pad_w = (-stack.shape[1]) % 16, (-stack.shape[2]) % 16
        stack = np.pad(stack, ((0, 0), (0, pad_h), (0, pad_w), (0, 0)), mode="edge")
        imageio.v2.mimwrite(path, list(stack), fps=fps, codec="libx264", quality=7,
                            macro_block_size=16)
    return path
