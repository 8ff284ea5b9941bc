"""Spring-damper attractors: the transformation system of a DMP without forcing term."""

from __future__ import annotations

from typing import Any, Self

import numpy as np
import numpy.typing as npt

from mp_gym._checks import check_array, check_int, check_positive
from mp_gym.errors import NonFiniteStateError
from mp_gym.policies import _kernels
from mp_gym.policies._base import PointToPointMovement, check_dt_pair
from mp_gym.policies._dmp import DMP
from mp_gym.policies._persistence import Persistent, register_persistent
from mp_gym.policies._time_grid import time_grid

__all__ = ["SpringDamper", "SpringDamperOrientation"]


def _damping(k: Any, c: Any) -> tuple[float, float]:
    """Spring constant and damping; ``c=None`` gives critical damping :math:`2\\sqrt{k}`."""
    k = check_positive(k, "k")
    c = 2.0 * np.sqrt(k) if c is None else check_positive(c, "c")
    return float(k), float(c)


def _check_unit_quaternion(value: npt.ArrayLike, name: str) -> np.ndarray:
    q = check_array(value, name, (4,), hint="(qw, qx, qy, qz)")
    norm = np.linalg.norm(q)
    if abs(norm - 1.0) > 1e-6:
        raise ValueError(
            f"`{name}` must be a unit quaternion (qw, qx, qy, qz); got norm {norm:.6g}")
    return q / norm


class _MetaState(Persistent):
    """Persistence of attractors whose only state is their start and goal."""

    def _state(self) -> dict[str, Any]:
        return {"start_y": self._start_y.copy(), "start_yd": self._start_yd.copy(),
                "goal_y": self._goal_y.copy()}

    def _restore_state(self, state: dict[str, Any]) -> None:
        self.configure(start_y=state["start_y"], start_yd=state["start_yd"],
                       goal_y=state["goal_y"])

    def _rollout(self) -> np.ndarray:
        return self.open_loop(1.0)[1]


@register_persistent
class SpringDamper(_MetaState, PointToPointMovement):
    r"""Critically damped (by default) spring towards the goal, integrated with Euler.

    .. math::

        \ddot{y} = k (g - y) - c \dot{y} + C_t

    Runs on the compiled DMP kernel (a DMP with :math:`\tau = 1`, :math:`\alpha_y = c`,
    :math:`\beta_y = k / c` and no forcing term). :meth:`step` integrates from the passed
    state (``last_y``, ``last_yd``), as the old library does.

    Parameters
    ----------
    n_dims : int
    dt : float, optional
        Step size > 0.
    k : float, optional
        Spring constant > 0.
    c : float, optional
        Damping > 0; default :math:`2\sqrt{k}` (critical damping).
    int_dt : float, optional
        Euler sub-step > 0.
    """

    def __init__(self, n_dims: int, dt: float = 0.01, k: float = 1.0, c: float | None = None,
                 int_dt: float = 0.001) -> None:
        super().__init__(check_int(n_dims, "n_dims", minimum=1), n_dims)
        self.dt, self.int_dt = check_dt_pair(dt, int_dt)
        self.k, self.c = _damping(k, c)
        self._dmp = DMP(n_dims, execution_time=1.0, dt=self.dt, n_weights_per_dim=2,
                        int_dt=self.int_dt, alpha_y=self.c, beta_y=self.k / self.c)
        self._dmp.set_weights(np.zeros(2 * n_dims))

    def _meta_changed(self) -> None:
        self._dmp.configure(start_y=self._start_y, start_yd=self._start_yd, goal_y=self._goal_y)

    def _constructor_args(self) -> dict[str, Any]:
        return {"n_dims": self.n_dims, "dt": self.dt, "k": self.k, "c": self.c,
                "int_dt": self.int_dt}

    @classmethod
    def _example(cls, rng: np.random.Generator) -> SpringDamper:
        sd = cls(2, dt=0.02, k=float(rng.uniform(5.0, 20.0)))
        return sd.configure(start_y=rng.normal(size=2), goal_y=rng.normal(size=2))

    def reset(self) -> Self:
        """Reset time to 0."""
        self.t = 0.0
        self.last_t = None
        return self

    def step(self, last_y: npt.ArrayLike, last_yd: npt.ArrayLike, coupling_term: Any = None
             ) -> tuple[np.ndarray, np.ndarray]:
        """Advance ``dt`` from the given state.

        Parameters
        ----------
        last_y, last_yd : array-like, shape (n_dims,)
        coupling_term : object, optional
            ``coupling(y, yd) -> (cd, cdd)``.

        Returns
        -------
        y, yd : array, shape (n_dims,)
        """
        y = check_array(last_y, "last_y", (self.n_dims,))
        yd = check_array(last_yd, "last_yd", (self.n_dims,))
        kernel = self._dmp._kernel
        kernel.current_y[...] = y
        kernel.current_yd[...] = yd
        self._dmp.initialized = True
        self._dmp.t = self.t
        y, yd = self._dmp.step(y, yd, coupling_term=coupling_term, step_function="euler")
        self.last_t = self.t
        self.t = self._dmp.t
        return y, yd

    def open_loop(self, run_t: float = 1.0, coupling_term: Any = None
                  ) -> tuple[np.ndarray, np.ndarray]:
        """Roll out from the start state for ``run_t`` seconds.

        Returns
        -------
        T : array, shape (n_steps,)
        Y : array, shape (n_steps, n_dims)
        """
        return self._dmp.open_loop(run_t=run_t, coupling_term=coupling_term,
                                   step_function="euler")


@register_persistent
class SpringDamperOrientation(_MetaState, PointToPointMovement):
    r"""Spring-damper on unit quaternions (the quaternion DMP of Ude et al. 2014 without f).

    .. math::

        \dot\omega = k \operatorname{Log}(g \otimes \bar{q}) - c \omega, \quad
        q \leftarrow \operatorname{Exp}(\Delta t\, \omega) \otimes q

    State: quaternion (qw, qx, qy, qz), velocity: angular velocity (3,). Coupling terms are
    not supported here (the old library accepted them; none of its terms applies to this
    class).

    Parameters
    ----------
    dt : float, optional
    k : float, optional
    c : float, optional
        Default :math:`2\sqrt{k}`.
    int_dt : float, optional
    """

    def __init__(self, dt: float = 0.01, k: float = 1.0, c: float | None = None,
                 int_dt: float = 0.001) -> None:
        super().__init__(4, 3)
        self.dt, self.int_dt = check_dt_pair(dt, int_dt)
        self.k, self.c = _damping(k, c)
        self._start_y[0] = 1.0
        self._goal_y[0] = 1.0

    def _check_meta(self, name: str, value: np.ndarray) -> np.ndarray:
        if name in ("start_y", "goal_y"):
            return _check_unit_quaternion(value, name)
        return value

    def _constructor_args(self) -> dict[str, Any]:
        return {"dt": self.dt, "k": self.k, "c": self.c, "int_dt": self.int_dt}

    @classmethod
    def _example(cls, rng: np.random.Generator) -> SpringDamperOrientation:
        q = rng.normal(size=4)
        return cls(dt=0.02, k=9.0).configure(goal_y=q / np.linalg.norm(q))

    def reset(self) -> Self:
        """Reset time to 0."""
        self.t = 0.0
        self.last_t = None
        return self

    def _integrate(self, T: np.ndarray, q: np.ndarray, omega: np.ndarray
                 ) -> tuple[np.ndarray, np.ndarray]:
        Q = np.empty((T.shape[0], 4))
        W = np.empty((T.shape[0], 3))
        Q[0], W[0] = q, omega
        _kernels.orientation_spring_damper_rollout(T, Q, W, self._goal_y, self.k, self.c,
                                                   self.int_dt)
        if not np.isfinite(Q).all():
            raise NonFiniteStateError("SpringDamperOrientation: the state became non-finite")
        return Q, W

    def step(self, last_y: npt.ArrayLike, last_yd: npt.ArrayLike, coupling_term: Any = None
             ) -> tuple[np.ndarray, np.ndarray]:
        """Advance ``dt`` from the given orientation and angular velocity.

        Returns
        -------
        q : array, shape (4,)
        omega : array, shape (3,)
        """
        if coupling_term is not None:
            raise ValueError("SpringDamperOrientation does not support coupling terms")
        q = _check_unit_quaternion(last_y, "last_y")
        omega = check_array(last_yd, "last_yd", (3,))
        Q, W = self._integrate(np.array([self.t, self.t + self.dt]), q, omega)
        self.last_t = self.t
        self.t += self.dt
        return Q[1], W[1]

    def open_loop(self, run_t: float = 1.0, coupling_term: Any = None
                  ) -> tuple[np.ndarray, np.ndarray]:
        """Roll out from the start orientation for ``run_t`` seconds.

        Returns
        -------
        T : array, shape (n_steps,)
        Q : array, shape (n_steps, 4)
        """
        if coupling_term is not None:
            raise ValueError("SpringDamperOrientation does not support coupling terms")
        T = time_grid(check_positive(run_t, "run_t"), self.dt)
        Q, _ = self._integrate(T, self._start_y, self._start_yd)
        return T, Q
