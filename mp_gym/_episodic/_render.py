"""Frames of one closed-loop episode of the episodic env (for GIFs and videos)."""

from __future__ import annotations

from typing import Any

import numpy as np
import numpy.typing as npt

from mp_gym._checks import check_int

__all__ = ["render_episode"]


def render_episode(env: Any, theta: npt.ArrayLike, context: npt.ArrayLike, every: int
                   ) -> tuple[list[np.ndarray], float, dict[str, Any]]:
    """Frames of one closed-loop episode of θ at ``context``, every ``every``-th control step.

    Parameters
    ----------
    env : EpisodicMPEnv
        The episodic env; its step-based env must render ``"rgb_array"``.
    theta : array_like, shape (theta_size,)
    context : array_like, shape (context_size,)
    every : int
        Keep every ``every``-th control step's frame (>= 1).

    Returns
    -------
    frames : list of ndarray, each (height, width, 3)
    fps : float
        The frame rate that plays the episode in real time.
    info : dict
        The episode's info, with ``episode_return``.
    """
    from mp_gym._video import FrameRecorder

    if env.env.render_mode != "rgb_array":
        raise ValueError(f"render_episode needs render_mode='rgb_array'; got "
                         f"{env.env.render_mode!r}")
    every = check_int(every, "every", minimum=1)
    with FrameRecorder(env.env, every=every) as recorder:
        episode_return, info = env.run_episode(theta, context, execution="closed_loop")
    env._episode_ran = True
    info.setdefault("episode_return", episode_return)
    return recorder.frames, env.env.metadata["render_fps"] / every, info
