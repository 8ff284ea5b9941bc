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

__all__ = ["MinimumJerkTrajectory", "generate_minimum_jerk", "replanned_minimum_jerk"]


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
    x0, g, tau, dt, n_steps = _check_endpoints(start, goal, execution_time, dt)
    s, ds, dds = minimum_jerk((np.arange(n_steps) * dt / tau)[:, np.newaxis])
    d = g - x0
    X = x0 + d * s
    Xd = d * ds / tau
    Xdd = d * dds / tau**2
    return X, Xd, Xdd


def _check_endpoints(
    start: npt.ArrayLike, goal: npt.ArrayLike, execution_time: float, dt: float
) -> tuple[np.ndarray, np.ndarray, float, float, int]:
    x0 = check_array(start, "start", (None,))
    g = check_array(goal, "goal", None)
    if g.shape != x0.shape:
        raise ValueError(f"Shape of initial state {x0.shape} and goal {g.shape} must be equal "
                         "(`start` and `goal`)")
    tau = check_positive(execution_time, "execution_time")
    dt = check_positive(dt, "dt")
    return x0, g, tau, dt, math.floor(tau / dt + 1e-9) + 1


def replanned_minimum_jerk(
    start: npt.ArrayLike, goal: npt.ArrayLike, execution_time: float = 1.0, dt: float = 0.01
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    r"""Receding-horizon minimum jerk: the samples of ``movement_primitives``' planner.

    Sample :math:`i \geq 1` advances the previous sample's state :math:`(x, \dot x, \ddot x)`
    by :math:`\Delta t` along the quintic that reaches :math:`(g, 0, 0)` after the horizon
    :math:`h_i = \tau - i \Delta t` (the boundary-value quintic of Flash and Hogan 1985,
    re-solved every step); once :math:`h_i < \Delta t` the goal is held. The horizon is one
    step shorter than the time left, so the goal is reached at :math:`\tau - \Delta t` and
    the velocity peaks about 1.3 % above the exact profile of :func:`generate_minimum_jerk`
    (1.90 instead of 1.875 from 0 to 1 in 1 s). This is the trajectory that
    :class:`MinimumJerkTrajectory` steps through, as in ``movement_primitives`` 0.9.1, whose
    users record and replay these samples. The last approach step uses a relative tolerance
    of 1e-9 on :math:`h_i \geq \Delta t` (the old planner can skip it by round-off and stop
    short of the goal).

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
        Positions, velocities and accelerations, ``n_steps = 1 + floor(tau / dt)``.
    """
    x0, g, tau, dt, n_steps = _check_endpoints(start, goal, execution_time, dt)
    out = np.zeros((3, n_steps, *x0.shape))
    x, v, a = x0.copy(), np.zeros_like(x0), np.zeros_like(x0)
    out[0, 0] = x
    for i in range(1, n_steps):
        h = tau - i * dt
        if h >= dt * (1.0 - 1e-9):
            # residuals at the horizon of the part fixed by the current state ...
            dist = g - x - h * (v + 0.5 * h * a)
            vel = -h * (v + h * a)
            acc = -(h * h) * a
            # ... give the free cubic, quartic and quintic coefficients (scaled by h^k)
            c3 = 10.0 * dist - 4.0 * vel + 0.5 * acc
            c4 = -15.0 * dist + 7.0 * vel - acc
            c5 = 6.0 * dist - 3.0 * vel + 0.5 * acc
            u = dt / h
            x = x + dt * (v + 0.5 * dt * a) + u**3 * (c3 + u * (c4 + u * c5))
            v = v + dt * a + u**2 * (3.0 * c3 + u * (4.0 * c4 + 5.0 * u * c5)) / h
            a = a + u * (6.0 * c3 + u * (12.0 * c4 + 20.0 * u * c5)) / (h * h)
        out[:, i] = x, v, a
    return out[0], out[1], out[2]


@register_persistent
class MinimumJerkTrajectory(PointToPointMovement, Persistent):
    """Minimum-jerk movement with the step/open-loop interface of the primitives.

    It steps through the samples of :func:`replanned_minimum_jerk`, the receding-horizon
    planner of ``movement_primitives`` 0.9.1 (same samples to round-off; the exact quintic
    is :func:`generate_minimum_jerk`).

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
            X, Xd, _ = replanned_minimum_jerk(self.start_y, self.goal_y, self.execution_time,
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
        X, _, _ = replanned_minimum_jerk(self.start_y, self.goal_y, self.execution_time, self.dt)
        run_t = self.execution_time if run_t is None else check_positive(run_t, "run_t")
        n_steps = math.floor(run_t / self.dt + 1e-9) + 1
        idx = np.minimum(np.arange(n_steps), len(X) - 1)
        return np.arange(n_steps) * self.dt, X[idx]
