"""A ProMP over TCP poses with the episodic env's θ interface (weights, goal, duration).

:class:`~mp_gym.policies.ProMP` is a distribution over the weights of a basis-function model
with no goal or duration parameters of its own. :class:`PoseProMP` wraps its *mean* as a
deterministic pose primitive with the same methods the episodic env uses on a DMP
(``imitate``, ``configure(start_y, goal_y)``, ``parameter_space``, ``open_loop``):

.. math::

    y(t) = \\Phi(t / \\tau)^\\top w, \\qquad
    p(t) = y_{pos}(t) + s(t)\\, \\Delta p, \\qquad
    q(t) = \\operatorname{Exp}(s(t)\\, \\Delta r) \\otimes \\operatorname{normalise}(y_{quat}(t))

with :math:`s(t)` the minimum-jerk phase of :math:`t / \\tau` (Flash & Hogan 1985), so the
goal offset :math:`(\\Delta p, \\Delta r)` moves the end of the movement and leaves its start;
after :math:`\\tau` the last pose holds. θ = 0 is the imitated mean.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any, Self

import numpy as np
import numpy.typing as npt

from mp_gym._checks import check_array, check_positive
from mp_gym._episodic._theta_layout import PARTS, ThetaLayout
from mp_gym.policies._rotations import (
    minimum_jerk,
    quaternion_conjugate,
    quaternion_exp,
    quaternion_log,
    quaternion_product,
)

__all__ = ["PoseProMP", "PoseProMPSpace"]


class PoseProMP:
    """The mean of a ProMP over one TCP pose (7: position, quaternion wxyz) as a primitive.

    Parameters
    ----------
    execution_time : float
        Duration τ (s) of the movement.
    dt : float
        Sample time (s) of :meth:`open_loop`.
    n_weights_per_dim : int
        Basis functions per dimension.
    """

    def __init__(self, execution_time: float = 1.0, dt: float = 0.01,
                 n_weights_per_dim: int = 10) -> None:
        self.execution_time_ = check_positive(execution_time, "execution_time")
        self.dt = check_positive(dt, "dt")
        self.n_weights_per_dim = n_weights_per_dim
        self.goal_offset = np.zeros(6)

    def imitate(self, T: npt.ArrayLike, Y: npt.ArrayLike) -> Self:
        """Fit the ProMP to one demonstration (n,), (n, 7); the weights are its mean.

        With one demonstration the mean of the EM fit is the ridge regression of the weights
        (:meth:`ProMP.weights`); the regression is used directly (measured: 0.02 s instead of
        10 s for PandaPickPlace's 40 basis functions per dimension, which matters where the
        contextual imitation is fitted per context).
        """
        from mp_gym.policies import ProMP

        T = check_array(T, "T", (None,))
        Y = check_array(Y, "Y", (T.size, 7))
        self.promp = ProMP(7, self.n_weights_per_dim)
        self.weights = self.promp.weights(T, Y)
        self.execution_time_ = float(T[-1])
        self._end = self._mean(np.array([self.execution_time_]))[0]
        return self

    def _mean(self, times: np.ndarray) -> np.ndarray:
        tau = self.execution_time_
        T = np.append(np.clip(times, 0.0, tau), tau)  # the phase is t / max(T) = t / τ
        return self.promp.trajectory_from_weights(T, self.weights)[:-1]

    def configure(self, start_y: Any = None, goal_y: npt.ArrayLike | None = None) -> Self:
        """Move the goal (7,) of the mean (the start stays the imitated one)."""
        if goal_y is not None:
            goal = check_array(goal_y, "goal_y", (7,))
            end_q = self._end[3:] / np.linalg.norm(self._end[3:])
            rotation = quaternion_log(quaternion_product(goal[3:], quaternion_conjugate(end_q)))
            self.goal_offset = np.concatenate([goal[:3] - self._end[:3], rotation])
        return self

    @property
    def goal_y(self) -> np.ndarray:
        """The pose the movement ends at (7,)."""
        return self.open_loop(run_t=self.execution_time_)[1][-1]

    def open_loop(self, run_t: float | None = None, coupling_term: Any = None
                  ) -> tuple[np.ndarray, np.ndarray]:
        """Times (n,) and poses (n, 7) of the mean from 0 to ``run_t`` (default τ)."""
        run_t = self.execution_time_ if run_t is None else run_t
        times = self.dt * np.arange(round(run_t / self.dt) + 1)
        Y = self._mean(times)
        s = minimum_jerk(times / self.execution_time_)[0][:, None]
        Y[:, :3] += s * self.goal_offset[:3]
        q = Y[:, 3:] / np.linalg.norm(Y[:, 3:], axis=1, keepdims=True)
        Y[:, 3:] = quaternion_product(quaternion_exp(s * self.goal_offset[3:]), q)
        return times, Y

    def parameter_space(self, learn: Sequence[str] = PARTS, **kwargs: Any) -> PoseProMPSpace:
        """θ of this primitive (θ = 0: its current weights, goal offset and duration)."""
        return PoseProMPSpace(self, learn, **kwargs)


class PoseProMPSpace(ThetaLayout):
    """θ = [weight offsets / scale | goal offset (3 m + 3 rad) | log duration scale].

    The weight scale is the RMS of the imitated weights of each dimension (at least 1e-3).
    Attributes as :class:`~mp_gym.policies.ParameterSpace`: ``size``, ``lower``, ``upper``,
    ``names``, ``learn``.
    """

    def __init__(self, primitive: PoseProMP, learn: Sequence[str] = PARTS, *,
                 weight_bound: float = 3.0, goal_bound: float = 0.1,
                 duration_bounds: tuple[float, float] = (0.5, 2.0)) -> None:
        self.base_weights = primitive.weights.copy()
        self.base_goal_offset = primitive.goal_offset.copy()
        self.base_execution_time = primitive.execution_time_
        W = self.base_weights.reshape(7, -1)
        rms = np.maximum(np.sqrt(np.mean(W**2, axis=1)), 1e-3)
        self.weight_scale = np.repeat(rms, W.shape[1])
        sizes = {"weights": W.size, "goal": 6, "duration": 1}
        self._lay_out(learn, sizes, weight_bound, goal_bound, duration_bounds)

    def apply(self, primitive: PoseProMP, theta: npt.ArrayLike) -> PoseProMP:
        """Configure ``primitive`` with θ; returns it."""
        theta = check_array(theta, "theta", (self.size,))
        primitive.weights = self.base_weights.copy()
        primitive.goal_offset = self.base_goal_offset.copy()
        primitive.execution_time_ = self.base_execution_time
        if "weights" in self.slices:
            primitive.weights += self.weight_scale * theta[self.slices["weights"]]
        if "goal" in self.slices:
            primitive.goal_offset += theta[self.slices["goal"]]
        if "duration" in self.slices:
            primitive.execution_time_ *= math.exp(float(theta[self.slices["duration"]][0]))
        return primitive
