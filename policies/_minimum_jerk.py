"""Minimum-jerk trajectories between two states at rest."""

from __future__ import annotations

import math
from typing import Any, Self

import numpy as np
import numpy.typing as npt

from mp_gym._checks import check_array, check_int, check_positive
from mp_gym.policies._base import PointToPointMovement
from mp_gym.policies._persistence import Persistent, register_persistent
from mp_gym.policies._rotations import minimum_jerk
from mp_gym.policies._time_grid import check_time_grid

__all__ = ["MinimumJerkTrajectory", "generate_minimum_jerk"]


def generate_minimum_jerk(
    start: npt.ArrayLike, goal: npt.ArrayLike, execution_time: float = 1.0, dt: float = 0.01
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    r"""Minimum-jerk trajectory from ``start`` to ``goal``, at rest at both ends.

    The minimiser of :math:`\int_0^\tau \dddot{x}^2 dt` (Flash and Hogan 1985) in closed form,
    :math:`x(t) = x_0 + (g - x_0)(10 s^3 - 15 s^4 + 6 s^5)` with :math:`s = t / \tau`,
    sampled at :math:`t_i = i \Delta t` for :math:`i = 0 \ldots \lfloor \tau / \Delta t \rfloor`.

    Parameters
    ----------
    start, goal : array-like, shape (n_dims,)
    execution_time : float, optional
        :math:`\tau` > 0.
    dt : float, optional
        Sampling step > 0.

    Returns
    -------
    X, Xd, Xdd : array, shape (n_steps, n_dims)
        Positions, velocities and accelerations.
    """
    x0 = check_array(start, "start", (None,))
    g = check_array(goal, "goal", None)
    if g.shape != x0.shape:
        raise ValueError(f"Shape of initial state {x0.shape} and goal {g.shape} must be equal "
                         "(`start` and `goal`)")
    tau = check_positive(execution_time, "execution_time")
    dt = check_positive(dt, "dt")
    n_steps = math.floor(tau / dt + 1e-9) + 1
    s, ds, dds = minimum_jerk((np.arange(n_steps) * dt / tau)[:, np.newaxis])
    d = g - x0
    X = x0 + d * s
    Xd = d * ds / tau
    Xdd = d * dds / tau**2
    return X, Xd, Xdd


@register_persistent
class MinimumJerkTrajectory(PointToPointMovement, Persistent):
    """Minimum-jerk movement with the step/open-loop interface of the primitives.

    Parameters
    ----------
    n_dims : int
        State dimensions.
    execution_time : float
        Duration > 0.
    dt : float, optional
        Step size > 0.
    """

    def __init__(self, n_dims: int, execution_time: float, dt: float = 0.01) -> None:
        super().__init__(check_int(n_dims, "n_dims", minimum=1), n_dims)
        self.execution_time = check_positive(execution_time, "execution_time")
        self.dt = check_positive(dt, "dt")
        check_time_grid(self.execution_time, self.dt)
        self.step_idx = 0
        self._trajectory: tuple[np.ndarray, np.ndarray] | None = None

    def _meta_changed(self) -> None:
        self._trajectory = None

    def _constructor_args(self) -> dict[str, Any]:
        return {"n_dims": self.n_dims, "execution_time": self.execution_time, "dt": self.dt}

    def _state(self) -> dict[str, Any]:
        return {"start_y": self._start_y.copy(), "goal_y": self._goal_y.copy()}

    def _restore_state(self, state: dict[str, Any]) -> None:
        self.configure(start_y=state["start_y"], goal_y=state["goal_y"])

    def _rollout(self) -> np.ndarray:
        return self.open_loop()[1]

    @classmethod
    def _example(cls, rng: np.random.Generator) -> MinimumJerkTrajectory:
        mj = cls(2, execution_time=0.5, dt=0.01)
        return mj.configure(start_y=rng.normal(size=2), goal_y=rng.normal(size=2))

    def reset(self) -> Self:
        """Restart from the first sample."""
        self.step_idx = 0
        self.t = 0.0
        return self

    def step(self, last_y: npt.ArrayLike, last_yd: npt.ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """Next sample (the measured state is ignored; after the end the goal is held).

        Returns
        -------
        y, yd : array, shape (n_dims,)
        """
        check_array(last_y, "last_y", (self.n_dims,))
        check_array(last_yd, "last_yd", (self.n_dims,))
        if self._trajectory is None:
            X, Xd, _ = generate_minimum_jerk(self.start_y, self.goal_y, self.execution_time,
                                             self.dt)
            self._trajectory = (X, Xd)
        X, Xd = self._trajectory
        i = min(self.step_idx, len(X) - 1)
        self.step_idx += 1
        self.t = i * self.dt
        return X[i].copy(), Xd[i].copy()

    def open_loop(self, run_t: float | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Times and positions over ``execution_time`` (or ``run_t``, holding the goal).

        Returns
        -------
        T : array, shape (n_steps,)
        Y : array, shape (n_steps, n_dims)
        """
        X, _, _ = generate_minimum_jerk(self.start_y, self.goal_y, self.execution_time, self.dt)
        run_t = self.execution_time if run_t is None else check_positive(run_t, "run_t")
        n_steps = math.floor(run_t / self.dt + 1e-9) + 1
        idx = np.minimum(np.arange(n_steps), len(X) - 1)
        return np.arange(n_steps) * self.dt, X[idx]
