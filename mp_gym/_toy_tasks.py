"""A pure-policy toy task (no MuJoCo) for the evaluators and the optimiser.

"Reach a target through a sagging, lagging actuator": a 3-D :class:`~mp_gym.policies.DMP`
imitates a minimum-jerk demonstration from the origin to ``demo_goal``. An episode sets the
DMP's goal to the context (the target position) plus θ's goal offset, rolls the DMP out for
a fixed horizon and passes its positions through a first-order lag with a constant sag (as a
position-controlled arm under gravity would), plus a small seeded noise on the final position.
Imitation (θ = 0) misses every target by about the sag; CMA-ES has to learn the goal offset
that compensates the sag and a duration (or weights) that leave the lag time to settle,
shared by all targets.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.signal import lfilter

from mp_gym._checks import check_array
from mp_gym.policies import DMP, ParameterSpace, generate_minimum_jerk

__all__ = ["ToyReachEpisodes", "ToyReachTask"]


@dataclass(frozen=True)
class ToyReachTask:
    """Factory and description of the toy reaching task (picklable, cheap to send).

    Parameters
    ----------
    demo_goal : tuple of 3 float
        End of the demonstration (m); the centre of the context box.
    context_half_extent : float
        Targets lie in ``demo_goal ± context_half_extent`` per axis (m).
    sag : tuple of 3 float
        Constant offset of the actuator (m).
    lag : float
        Time constant of the actuator (s).
    noise : float
        Standard deviation of the seeded noise on the final position (m).
    success_distance : float
        An episode succeeds when the final distance is below this (m).
    horizon : float
        Episode duration (s); the demonstration lasts ``demo_duration``.
    learn : tuple of str
        Parts of θ (see :class:`~mp_gym.policies.ParameterSpace`).
    n_weights_per_dim : int
    cost_factor : int
        Repeat the rollout this many times per episode (extra work for benchmarks only).
    """

    demo_goal: tuple[float, float, float] = (0.4, 0.2, 0.3)
    context_half_extent: float = 0.05
    sag: tuple[float, float, float] = (0.0, 0.0, -0.02)
    lag: float = 0.08
    noise: float = 0.001
    success_distance: float = 0.01
    demo_duration: float = 1.0
    horizon: float = 1.0
    dt: float = 0.01
    learn: tuple[str, ...] = ("weights", "goal", "duration")
    n_weights_per_dim: int = 5
    cost_factor: int = 1

    def __call__(self) -> ToyReachEpisodes:
        """Build the per-worker episode object (the imitated DMP)."""
        return ToyReachEpisodes(self)

    def imitated_dmp(self) -> DMP:
        """The DMP imitating the minimum-jerk demonstration."""
        Y, _, _ = generate_minimum_jerk(np.zeros(3), np.asarray(self.demo_goal),
                                        self.demo_duration, self.dt)
        T = np.arange(Y.shape[0]) * self.dt
        dmp = DMP(3, execution_time=self.demo_duration, dt=self.dt,
                  n_weights_per_dim=self.n_weights_per_dim)
        return dmp.imitate(T, Y)

    def parameter_space(self) -> ParameterSpace:
        """The θ of the task (θ = 0 is the imitation)."""
        return self.imitated_dmp().parameter_space(self.learn)

    @property
    def theta_size(self) -> int:
        """Length of θ."""
        return self.parameter_space().size

    context_size = 3

    @property
    def context_center(self) -> np.ndarray:
        """The demonstration's goal, shape (3,)."""
        return np.asarray(self.demo_goal, dtype=float)

    def check_contexts(self, contexts: np.ndarray) -> None:
        """Raise ``ValueError`` if a target lies outside the context box."""
        contexts = check_array(contexts, "contexts", (None, 3))
        outside = np.flatnonzero(np.any(np.abs(contexts - self.context_center)
                                        > self.context_half_extent + 1e-12, axis=1))
        if outside.size:
            raise ValueError(
                f"`contexts` rows {outside.tolist()[:10]} lie outside the target box "
                f"{self.demo_goal} ± {self.context_half_extent} m")

    def sample_contexts(self, rng: np.random.Generator, n: int) -> np.ndarray:
        """``n`` targets drawn uniformly from the context box, shape (n, 3)."""
        return self.context_center + rng.uniform(-self.context_half_extent,
                                                 self.context_half_extent, size=(n, 3))


class ToyReachEpisodes:
    """The per-worker object of :class:`ToyReachTask`: ``run(theta, context, seed)``."""

    def __init__(self, task: ToyReachTask) -> None:
        self.task = task
        self.dmp = task.imitated_dmp()
        self.space = self.dmp.parameter_space(task.learn)
        alpha = task.dt / (task.lag + task.dt)
        self._filter = ([alpha], [1.0, alpha - 1.0])
        self._sag = np.asarray(task.sag, dtype=float)

    def run(self, theta: np.ndarray, context: np.ndarray, seed: int
            ) -> tuple[float, dict[str, Any]]:
        """One episode; returns ``-final_distance`` and ``{"is_success", "final_distance"}``."""
        weights, goal, tau = self.space.config(theta)
        goal = np.asarray(context, dtype=float) + (goal - self.space.base_goal)
        self.dmp.set_weights(weights)
        self.dmp.configure(goal_y=goal)
        self.dmp.execution_time_ = tau
        for _ in range(self.task.cost_factor):
            _, Y = self.dmp.open_loop(run_t=self.task.horizon)
        return self._outcome(Y, context, seed)

    def run_batch(self, thetas: np.ndarray, contexts: np.ndarray, seeds: np.ndarray
                  ) -> list[tuple[float, dict[str, Any]]]:
        """Several episodes in one compiled rollout (``open_loop_batch``); equals ``run``."""
        W, G, taus = self.space.batch(thetas)
        G = np.asarray(contexts, dtype=float) + (G - self.space.base_goal)
        for _ in range(self.task.cost_factor):
            _, Y = self.dmp.open_loop_batch(W, G, taus, run_t=self.task.horizon)
        return [self._outcome(Y[i], contexts[i], int(seeds[i])) for i in range(len(seeds))]

    def _outcome(self, Y: np.ndarray, context: np.ndarray, seed: int
                 ) -> tuple[float, dict[str, Any]]:
        b, a = self._filter
        X = lfilter(b, a, Y, axis=0)  # plant starts at rest at the origin, like the DMP
        noise = np.random.default_rng(seed).normal(0.0, self.task.noise, 3)
        final = X[-1] + self._sag + noise
        distance = float(math.dist(final, context))
        return -distance, {"is_success": distance < self.task.success_distance,
                           "final_distance": distance}
