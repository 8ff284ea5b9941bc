"""Episodic RL view of an episodic MP env: context in [-1, 1], θ in CMA-ES search units."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
import numpy.typing as npt
from gymnasium import spaces

from mp_gym._checks import check_array

__all__ = ["EpisodicRLEnv"]


class EpisodicRLEnv(gym.Wrapper):
    """One step = one episode: the agent maps the context to θ (episodic RL, e.g. PPO).

    Wraps an :class:`~mp_gym.episodic.EpisodicMPEnv` with two fixed affine maps, so that a
    Gaussian policy with unit noise and zero mean starts where CMA-ES starts:

    - observation: the context mapped from its box ``[context_low, context_high]`` to
      ``[-1, 1]`` (``obs = 2 (c - low) / (high - low) - 1``; constant entries map to 0); a
      normalisation from the known bounds, so nothing has to be learnt or saved for it;
    - action: ``a = θ / s`` with ``s`` the task's initial CMA-ES standard deviations
      (:attr:`~mp_gym.episodic.EpisodicMPEnv.search_stdevs`, from the success tolerances):
      unit noise on ``a`` is the first CMA-ES generation's search distribution and ``a = 0``
      is the imitation. The Box is θ's finite bounds divided by ``s``.

    Reward, termination and ``info`` are those of the episodic env (``terminated=True`` after
    every step); ``info["theta"]`` holds the θ that ran.

    Parameters
    ----------
    env : EpisodicMPEnv
    """

    def __init__(self, env: Any) -> None:
        super().__init__(env)
        base = env.unwrapped
        self.scale = np.asarray(base.search_stdevs, dtype=float).copy()
        if self.scale.shape != (base.theta_size,) or not np.all(self.scale > 0):
            raise ValueError(f"search standard deviations must be {base.theta_size} positive "
                             f"values; got {self.scale}")
        self._low = base.context_low
        self._span = base.context_high - base.context_low
        self._fixed = self._span <= 0
        self.observation_space = spaces.Box(-1.0, 1.0, shape=self._low.shape, dtype=np.float64)
        self.action_space = spaces.Box(base.action_space.low / self.scale,
                                       base.action_space.high / self.scale, dtype=np.float64)

    def observe(self, context: npt.ArrayLike) -> np.ndarray:
        """Observation (context_size,) of a context (in the task's context box)."""
        context = np.asarray(context, dtype=float)
        span = np.where(self._fixed, 1.0, self._span)
        obs = 2.0 * (context - self._low) / span - 1.0
        return np.where(self._fixed, 0.0, np.clip(obs, -1.0, 1.0))

    def theta(self, action: npt.ArrayLike) -> np.ndarray:
        """θ (theta_size,) of an action (clipped to the action Box, as the env clips θ)."""
        action = check_array(action, "action", self.action_space.shape)
        return np.clip(action, self.action_space.low, self.action_space.high) * self.scale

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None
              ) -> tuple[np.ndarray, dict[str, Any]]:
        """Sample (or take ``options["context"]``) the context; observe it in [-1, 1]."""
        context, info = self.env.reset(seed=seed, options=options)
        return self.observe(context), info

    def step(self, action: npt.ArrayLike) -> tuple[np.ndarray, float, bool, bool, dict]:
        """Run the episode of θ = ``action`` · scale at the current context."""
        theta = self.theta(action)
        context, reward, terminated, truncated, info = self.env.step(theta)
        info["theta"] = theta
        return self.observe(context), float(reward), terminated, truncated, info
