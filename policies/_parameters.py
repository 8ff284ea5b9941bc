"""One flat parameter vector θ per primitive, for black-box search and RL.

θ = [scaled weight offsets | goal offsets | log duration scale], each part optional. θ = 0
reproduces the primitive as it was when the space was created (e.g. right after
``imitate``), and the bounds are finite so that optimisers and Gymnasium ``Box`` spaces can
use them.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any, NamedTuple

import numpy as np
import numpy.typing as npt

from mp_gym._checks import check_array, check_choice, check_positive

__all__ = ["PARAMETER_PARTS", "ParameterSpace", "PrimitiveConfig"]

#: The parts a parameter vector can contain, in this order.
PARAMETER_PARTS = ("weights", "goal", "duration")


class PrimitiveConfig(NamedTuple):
    """The configuration that a parameter vector stands for."""

    weights: np.ndarray
    goal: np.ndarray
    execution_time: float


class ParameterSpace:
    """Maps a flat θ to a primitive's weights, goal and duration, and back.

    Parameters
    ----------
    primitive : DMP-like primitive with weights
        The reference: its current weights, goal and execution time are θ = 0.
    learn : sequence of {"weights", "goal", "duration"}
        Parts of θ, in the order of :data:`PARAMETER_PARTS`.
    weight_scale : float or array-like, shape (n_weights,), optional
        θ units per weight. Default: the RMS of the reference weights of each dimension
        (at least 1 % of the largest RMS, and at least 1e-3).
    weight_bound : float, optional
        Bound of the weight part of θ (in units of ``weight_scale``).
    goal_bound : float or array-like, optional
        Bound of the goal offsets (metres, or radians for rotation offsets).
    duration_bounds : (float, float), optional
        Range of the duration scale :math:`\\tau / \\tau_0`; θ holds its logarithm.

    Attributes
    ----------
    size : int
    slices : dict of str to slice
    lower, upper : array, shape (size,)
    names : list of str
        A label for every entry of θ.
    """

    def __init__(self, primitive: Any, learn: Sequence[str] = PARAMETER_PARTS, *,
                 weight_scale: npt.ArrayLike | None = None, weight_bound: float = 3.0,
                 goal_bound: npt.ArrayLike = 0.1,
                 duration_bounds: tuple[float, float] = (0.5, 2.0)) -> None:
        if isinstance(learn, str) or not len(learn):
            raise ValueError(f"`learn` must be a non-empty sequence of {PARAMETER_PARTS}; "
                             f"got {learn!r}")
        for part in learn:
            check_choice(part, "learn", PARAMETER_PARTS)
        self.learn = tuple(p for p in PARAMETER_PARTS if p in learn)
        self.base_weights = primitive.get_weights()
        self.base_goal = np.array(primitive.goal_y, dtype=float)
        self.base_execution_time = float(primitive.execution_time_)
        self._primitive_type = type(primitive)
        self._goal_dims = int(primitive._goal_offset_dims)
        weight_dims = primitive._weights_array().shape[0]
        self.weight_scale = self._default_scale(weight_dims) if weight_scale is None else \
            np.broadcast_to(check_array(weight_scale, "weight_scale", None),
                            self.base_weights.shape).copy()
        if np.any(self.weight_scale <= 0):
            raise ValueError("`weight_scale` must be > 0")
        weight_bound = check_positive(weight_bound, "weight_bound")
        goal_bound = np.broadcast_to(check_array(goal_bound, "goal_bound", None),
                                     (self._goal_dims,)).copy()
        lo, hi = (check_positive(v, "duration_bounds") for v in duration_bounds)
        if not lo < 1.0 < hi:
            raise ValueError(
                f"`duration_bounds` must contain 1 (lo < 1 < hi); got {duration_bounds}")
        sizes = {"weights": self.base_weights.size, "goal": self._goal_dims, "duration": 1}
        bounds = {"weights": np.full(self.base_weights.size, weight_bound),
                  "goal": np.abs(goal_bound), "duration": None}
        self.slices: dict[str, slice] = {}
        lower, upper, self.names = [], [], []
        offset = 0
        for part in self.learn:
            self.slices[part] = slice(offset, offset + sizes[part])
            offset += sizes[part]
            if part == "duration":
                lower.append([math.log(lo)])
                upper.append([math.log(hi)])
                self.names.append("log_duration_scale")
            else:
                lower.append(-bounds[part])
                upper.append(bounds[part])
                self.names += [f"{part}[{i}]" for i in range(sizes[part])]
        self.size = offset
        self.lower = np.concatenate(lower)
        self.upper = np.concatenate(upper)

    def _default_scale(self, weight_dims: int) -> np.ndarray:
        W = self.base_weights.reshape(weight_dims, -1)
        rms = np.sqrt(np.mean(W**2, axis=1))
        floor = max(1e-3, 0.01 * float(rms.max(initial=0.0)))
        return np.repeat(np.maximum(rms, floor), W.shape[1])

    def check_theta(self, theta: npt.ArrayLike, name: str = "theta") -> np.ndarray:
        """θ as a finite vector of length ``size`` (not clipped)."""
        return check_array(theta, name, (self.size,))

    def config(self, theta: npt.ArrayLike) -> PrimitiveConfig:
        """The weights, goal and duration that θ stands for."""
        theta = self.check_theta(theta)
        weights = self.base_weights.copy()
        goal = self.base_goal.copy()
        tau = self.base_execution_time
        if "weights" in self.slices:
            weights = weights + self.weight_scale * theta[self.slices["weights"]]
        if "goal" in self.slices:
            goal = self._primitive_type._apply_goal_offset(self.base_goal,
                                                           theta[self.slices["goal"]])
        if "duration" in self.slices:
            tau = tau * math.exp(float(theta[self.slices["duration"]][0]))
        return PrimitiveConfig(weights, goal, tau)

    def apply(self, primitive: Any, theta: npt.ArrayLike) -> Any:
        """Configure ``primitive`` with θ; returns it."""
        weights, goal, tau = self.config(theta)
        primitive.set_weights(weights)
        primitive.configure(goal_y=goal)
        primitive.execution_time_ = tau
        return primitive

    def theta_of(self, primitive: Any) -> np.ndarray:
        """The θ that reproduces the primitive's current weights, goal and duration."""
        parts = []
        for part in self.learn:
            if part == "weights":
                parts.append((primitive.get_weights() - self.base_weights) / self.weight_scale)
            elif part == "goal":
                parts.append(self._primitive_type._goal_offset_of(self.base_goal,
                                                                  np.asarray(primitive.goal_y)))
            else:
                parts.append([math.log(primitive.execution_time_ / self.base_execution_time)])
        return np.concatenate(parts)

    def batch(self, thetas: npt.ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Weights, goals and durations of a population, for ``open_loop_batch``.

        Returns
        -------
        weights : array, shape (n_members, n_weights)
        goals : array, shape (n_members, n_dims)
        execution_times : array, shape (n_members,)
        """
        thetas = check_array(thetas, "thetas", (None, self.size))
        configs = [self.config(theta) for theta in thetas]
        return (np.array([c.weights for c in configs]), np.array([c.goal for c in configs]),
                np.array([c.execution_time for c in configs]))
