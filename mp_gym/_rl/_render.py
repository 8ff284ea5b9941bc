"""Frames of one episode of a θ or of a learned RL policy (for ``mp-gym render``)."""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["record_policy", "record_theta"]


def record_theta(episodic: Any, theta: Any, context: Any, *, every: int
                 ) -> tuple[list[np.ndarray], float, dict[str, Any]]:
    """Run θ at ``context`` closed loop on ``episodic`` and keep every ``every``-th frame.

    Parameters
    ----------
    episodic : EpisodicMPEnv
        Made with ``render_mode="rgb_array"`` (see :meth:`EpisodicMPEnv.render_episode`).
    theta : array_like, shape (theta_size,)
    context : array_like, shape (context_size,)
    every : int

    Returns
    -------
    frames : list of arrays (H, W, 3) uint8
    fps : float
        Frame rate of the video in real time.
    info : dict
        The episode's last ``info`` (``is_success``, metrics) with ``episode_return``.
    """
    return episodic.render_episode(theta, context, every=every)


def record_policy(model: Any, config: Any, seed: int, *, every: int,
                  render_kwargs: dict[str, Any]
                  ) -> tuple[list[np.ndarray], float, dict[str, Any]]:
    """One episode of a trained model's deterministic policy at the context of
    ``reset(seed=seed)``; returns ``(frames, fps, info)`` as :func:`record_theta`.

    Episodic model: the policy's θ at that context, run closed loop. Residual model: the
    residual env stepped with ``model.predict(obs, deterministic=True)``.

    Parameters
    ----------
    model : stable_baselines3 PPO or SAC
    config : RLConfig
        The model's configuration (task, mode, options).
    seed : int
    every : int
    render_kwargs : dict
        Options of the step-based env for rendering: ``width``, ``height``, ``camera``,
        ``render_quality``.
    """
    from mp_gym._rl._setup import make_env, policy_thetas
    from mp_gym._video import FrameRecorder

    if config.mode == "episodic":
        rl_env = make_env(config, env_kwargs={"render_mode": "rgb_array", **render_kwargs})
        try:
            episodic = rl_env.unwrapped
            context, _ = episodic.reset(seed=seed)
            theta = policy_thetas(model, rl_env, context[None])[0]
            frames, fps, info = record_theta(episodic, theta, context, every=every)
        finally:
            rl_env.close()
        info["context"] = context.tolist()
        return frames, fps, info
    env = make_env(config, render_mode="rgb_array", env_kwargs=render_kwargs)
    try:
        obs, _ = env.reset(seed=seed)
        total, done, info = 0.0, False, {}
        with FrameRecorder(env.env, every=every) as recorder:
            while not done:
                action, _ = model.predict(obs, deterministic=True)
                obs, reward, terminated, truncated, info = env.step(action)
                total += float(reward)
                done = terminated or truncated
        fps = env.env.metadata["render_fps"] / every
        info["episode_return"] = total
        info["context"] = env.context.tolist()
    finally:
        env.close()
    return recorder.frames, fps, info
