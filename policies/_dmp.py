"""Dynamical movement primitives in joint or task space: DMP and DMPWithFinalVelocity."""

from __future__ import annotations

import abc
from concurrent.futures import ThreadPoolExecutor
from typing import Any, Self

import numpy as np
import numpy.typing as npt

from mp_gym._checks import check_array, check_int, check_positive
from mp_gym.errors import MPGymError, NonFiniteStateError
from mp_gym.policies import _kernels
from mp_gym.policies._base import (
    DMP_STEP_FUNCTIONS,
    PointToPointMovement,
    WeightsMixin,
    check_dt_pair,
    resolve_step_function,
)
from mp_gym.policies._canonical_system import canonical_system_alpha, phase
from mp_gym.policies._forcing_term import ForcingTerm
from mp_gym.policies._imitation import check_demonstration, demo_derivatives, ridge_regression
from mp_gym.policies._persistence import Persistent, register_persistent
from mp_gym.policies._time_grid import time_grid

__all__ = ["DMP", "DMPWithFinalVelocity", "quintic_goal_coefficients"]

_GOAL_PHASE = 0.01  # z(tau): the phase has decayed to 1 % at the end of the movement
_OVERLAP = 0.8


def _gain_vector(value: Any, n_dims: int, name: str) -> np.ndarray:
    """A gain given as a scalar or per dimension, as a positive vector of length n_dims."""
    array = check_array(value, name, None)
    if array.ndim == 0:
        array = np.full(n_dims, float(array))
    if array.shape != (n_dims,):
        raise ValueError(f"`{name}` must be a scalar or have shape ({n_dims},); got {array.shape}")
    if np.any(array <= 0.0):
        raise ValueError(f"`{name}` must be > 0; got {array.tolist()}")
    return array


def quintic_goal_coefficients(
    execution_time: float,
    start: tuple[np.ndarray, np.ndarray, np.ndarray],
    goal: tuple[np.ndarray, np.ndarray, np.ndarray],
) -> np.ndarray:
    r"""Coefficients of the moving goal of a DMP with final velocity (Mülling et al. 2013).

    The fifth-order polynomial :math:`g_m(t) = \sum_{k=0}^5 b_k t^k` satisfies
    :math:`g_m(0) = y_0, \dot g_m(0) = \dot y_0, \ddot g_m(0) = \ddot y_0` and
    :math:`g_m(\tau) = g, \dot g_m(\tau) = \dot g, \ddot g_m(\tau) = \ddot g`.

    Parameters
    ----------
    execution_time : float
        :math:`\tau`.
    start, goal : tuple of arrays, each shape (n_dims,)
        Position, velocity and acceleration at the start and the end.

    Returns
    -------
    coefficients : array, shape (6, n_dims)
        Row k holds :math:`b_k` for every dimension.
    """
    tau = execution_time
    powers = tau ** np.arange(6)
    M = np.zeros((6, 6))
    M[0, 0], M[1, 1], M[2, 2] = 1.0, 1.0, 2.0
    M[3] = powers
    M[4, 1:] = np.arange(1, 6) * powers[:5]
    M[5, 2:] = np.array([2.0, 6.0, 12.0, 20.0]) * powers[:4]
    rhs = np.vstack([start[0], start[1], start[2], goal[0], goal[1], goal[2]])
    return np.ascontiguousarray(np.linalg.solve(M, rhs))


class _DMPFamily(WeightsMixin, PointToPointMovement, Persistent, abc.ABC):
    """Shared implementation of :class:`DMP` and :class:`DMPWithFinalVelocity`."""

    _goal_mode = 0
    _default_step_function = "rk4"

    def __init__(
        self,
        n_dims: int,
        execution_time: float,
        dt: float,
        n_weights_per_dim: int,
        int_dt: float,
        p_gain: float,
        smooth_scaling: bool,
        alpha_y: Any,
        beta_y: Any,
    ) -> None:
        n_dims = check_int(n_dims, "n_dims", minimum=1)
        self.n_weights_per_dim = check_int(n_weights_per_dim, "n_weights_per_dim", minimum=2)
        self._kernel = _kernels.DMPKernel(n_dims, self.n_weights_per_dim)
        super().__init__(n_dims, n_dims)
        self._execution_time = check_positive(execution_time, "execution_time")
        self._dt, self.int_dt = check_dt_pair(dt, int_dt)
        self.p_gain = check_positive(p_gain, "p_gain", allow_zero=True)
        self.smooth_scaling = bool(smooth_scaling)
        self.alpha_y = _gain_vector(alpha_y, n_dims, "alpha_y")
        self.beta_y = _gain_vector(beta_y, n_dims, "beta_y")
        alpha_z = canonical_system_alpha(_GOAL_PHASE, self._execution_time, 0.0)
        self.forcing_term = ForcingTerm(
            n_dims, self.n_weights_per_dim, self._execution_time, 0.0, _OVERLAP, alpha_z
        )
        self._goal_poly = np.zeros((6, n_dims))
        self._shape = (n_dims,)
        self._bound_weights: np.ndarray | None = None
        self._bind()
        self._kernel.dt = self._dt
        self._kernel.int_dt = self.int_dt
        self.initialized = False

    # -- kernel synchronisation -------------------------------------------------------------
    def _bind(self) -> None:
        weights = self.forcing_term.weights_
        if not (
            isinstance(weights, np.ndarray)
            and weights.dtype == np.float64
            and weights.shape == self.forcing_term.shape
            and weights.flags.c_contiguous
        ):
            weights = self.forcing_term.weights_ = check_array(
                weights, "forcing_term.weights_", self.forcing_term.shape
            )
        self._kernel.bind(
            alpha_y=self.alpha_y,
            beta_y=self.beta_y,
            centers=self.forcing_term.centers,
            widths=self.forcing_term.widths,
            weights=weights,
            start_y=self._start_y,
            goal_y=self._goal_y,
            goal_poly=self._goal_poly,
        )
        self._bound_weights = weights
        self._meta_changed()

    def _meta_changed(self) -> None:
        if self._goal_mode == 1:
            self._goal_poly[...] = quintic_goal_coefficients(
                self._execution_time,
                (self._start_y, self._start_yd, self._start_ydd),
                (self._goal_y, self._goal_yd, self._goal_ydd),
            )
        self._kernel.set_scalars(
            self._execution_time,
            self.forcing_term.alpha_z,
            self.p_gain,
            self.smooth_scaling,
            self._goal_mode,
        )

    def _weights_changed(self) -> None:
        self._kernel.invalidate()

    def _prepare(self) -> None:
        """Checks before integrating: weights exist, kernel sees the current arrays."""
        self._require_weights()
        if self.forcing_term.weights_ is not self._bound_weights:
            self._bind()

    # -- time ----------------------------------------------------------------------------
    @property
    def t(self) -> float:
        """Current time of the stepwise execution."""
        return self._kernel.t

    @t.setter
    def t(self, value: float) -> None:
        self._kernel.t = value

    @property
    def last_t(self) -> float | None:
        """Time of the previous step (None before the first step)."""
        value = self._kernel.last_t
        return None if value != value else value

    @last_t.setter
    def last_t(self, value: float | None) -> None:
        self._kernel.last_t = float("nan") if value is None else value

    @property
    def execution_time_(self) -> float:
        """Duration :math:`\\tau`; setting it rescales the movement in time, keeping weights."""
        return self._execution_time

    @execution_time_.setter
    def execution_time_(self, execution_time: float) -> None:
        self._execution_time = check_positive(execution_time, "execution_time_")
        self.forcing_term.goal_t = self.forcing_term.start_t + self._execution_time
        self._meta_changed()

    @property
    def dt_(self) -> float:
        """Time between two :meth:`step` calls (and between ``open_loop`` samples)."""
        return self._dt

    @dt_.setter
    def dt_(self, dt: float) -> None:
        self._dt = check_positive(dt, "dt_")
        self._kernel.dt = self._dt

    @property
    def current_y(self) -> np.ndarray:
        """State of the stepwise execution, shape (n_dims,) (a copy)."""
        return self._kernel.current_y.copy()

    @property
    def current_yd(self) -> np.ndarray:
        """Velocity of the stepwise execution, shape (n_dims,) (a copy)."""
        return self._kernel.current_yd.copy()

    def reset(self) -> Self:
        """Reset time to 0 and the stepwise state to the start state."""
        self._kernel.reset(self._start_yd)
        self.t = 0.0
        self.last_t = None
        self.initialized = True
        return self

    # -- execution -----------------------------------------------------------------------
    def _check_coupling(self, coupling_term: Any) -> None:
        if coupling_term is None:
            return
        if not callable(getattr(coupling_term, "coupling", None)):
            raise ValueError(
                "`coupling_term` must have a method coupling(y, yd) -> (cd, cdd); "
                f"got {type(coupling_term).__name__}"
            )
        required = getattr(coupling_term, "required_n_dims", None)
        if required is not None and required != self.n_dims:
            raise ValueError(
                f"{type(coupling_term).__name__} couples {required} dimensions; this "
                f"{type(self).__name__} has n_dims={self.n_dims}"
            )

    def step(
        self,
        last_y: npt.ArrayLike,
        last_yd: npt.ArrayLike,
        coupling_term: Any = None,
        step_function: str | None = None,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Advance the primitive by ``dt_``.

        RK4 starts each step from the forcing term it evaluated at the end of the previous
        one; every change through the API (``set_weights``, ``imitate``, ``configure``,
        ``execution_time_``, ``reset``) drops that cache, so write weights with
        :meth:`set_weights` rather than into ``forcing_term.weights_`` in place.

        The primitive integrates its own state: ``last_y`` is used only for the p-gain
        tracking term :math:`k_p (y - y_{measured}) / \\Delta t` and ``last_yd`` is only
        validated (the behaviour of ``movement_primitives.dmp.DMP``). The first call after
        construction starts from ``start_y``/``start_yd``; :meth:`reset` restarts.

        Parameters
        ----------
        last_y, last_yd : array-like, shape (n_dims,)
            Measured position and velocity.
        coupling_term : object, optional
            Object with ``coupling(y, yd) -> (cd, cdd)``. The built-in coupling terms run
            inside the compiled step; any other object is called back (slower).
        step_function : str, optional
            ``"rk4"`` or ``"euler"`` (aliases ``"rk4-cython"``, ``"euler-cython"``).

        Returns
        -------
        y, yd : array, shape (n_dims,)
            New position and velocity (copies).
        """
        integrator = DMP_STEP_FUNCTIONS.get(step_function or self._default_step_function)
        if integrator is None:
            integrator = resolve_step_function(step_function)  # raises, listing the names
        if not (last_y.__class__ is np.ndarray and last_y.shape == self._shape
                and last_y.dtype == np.float64 and last_y.flags.c_contiguous):
            last_y = check_array(last_y, "last_y", self._shape)
        if not (last_yd.__class__ is np.ndarray and last_yd.shape == self._shape):
            check_array(last_yd, "last_yd", self._shape)
        if not self._weights_ready or self.forcing_term.weights_ is not self._bound_weights:
            self._prepare()
        if coupling_term is not None:
            self._check_coupling(coupling_term)
        if not self.initialized:
            self.reset()
        status, y, yd = self._kernel.step(last_y, integrator, coupling_term)
        if status:
            self._raise_status(status, "step")
        return y, yd

    def _raise_status(self, status: int, where: str) -> None:
        if status == 3:
            raise ValueError("`last_y` must contain only finite values (no NaN or inf)")
        if status == 2:
            raise NonFiniteStateError(
                f"{type(self).__name__}.{where}: the state became non-finite (NaN or inf); "
                "check the gains, dt/int_dt and the coupling term"
            )
        raise MPGymError(f"{type(self).__name__}.{where}: kernel failed with status {status}")

    def open_loop(
        self,
        run_t: float | None = None,
        coupling_term: Any = None,
        step_function: str | None = None,
        *,
        return_velocities: bool = False,
    ) -> tuple[np.ndarray, np.ndarray] | tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Roll out from the start state without feedback.

        Parameters
        ----------
        run_t : float, optional
            Duration of the rollout, default ``execution_time_``; may be longer or shorter.
        coupling_term : object, optional
            See :meth:`step`.
        step_function : str, optional
            See :meth:`step`.
        return_velocities : bool, optional
            Also return the velocities.

        Returns
        -------
        T : array, shape (n_steps,)
            Times, as :func:`~mp_gym.policies.time_grid` (the same as repeated ``step``).
        Y : array, shape (n_steps, n_dims)
            Positions.
        Yd : array, shape (n_steps, n_dims)
            Velocities, only with ``return_velocities``.
        """
        integrator = resolve_step_function(step_function or self._default_step_function)
        run_t = self._execution_time if run_t is None else check_positive(run_t, "run_t")
        self._prepare()
        self._check_coupling(coupling_term)
        T = time_grid(run_t, self._dt)
        Y = np.empty((T.shape[0], self.n_dims))
        Yd = np.empty_like(Y)
        Y[0] = self._start_y
        Yd[0] = self._start_yd
        status = self._kernel.open_loop(T, Y, Yd, integrator, coupling_term)
        if status:
            self._raise_status(status, "open_loop")
        return (T, Y, Yd) if return_velocities else (T, Y)

    def open_loop_batch(
        self,
        weights: npt.ArrayLike,
        goals: npt.ArrayLike | None = None,
        execution_times: npt.ArrayLike | None = None,
        run_t: float | None = None,
        coupling_term: Any = None,
        step_function: str | None = None,
        n_threads: int = 1,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Roll out a population of parameter vectors in one compiled call (GIL released).

        Parameters
        ----------
        weights : array-like, shape (n_members, n_weights)
            One flat weight vector per member.
        goals : array-like, shape (n_members, n_dims), optional
            Goal per member (default: ``goal_y`` for all).
        execution_times : array-like, shape (n_members,), optional
            Duration per member (default: ``execution_time_``).
        run_t : float, optional
            Duration of every rollout, default the largest execution time.
        coupling_term : built-in coupling term, optional
            Only the compiled coupling terms of this module are accepted here.
        step_function : str, optional
            See :meth:`step`.
        n_threads : int, optional
            Split the population over this many threads.

        Returns
        -------
        T : array, shape (n_steps,)
        Y : array, shape (n_members, n_steps, n_dims)
            Members whose state became non-finite raise; nothing is returned half-filled.
        """
        integrator = resolve_step_function(step_function or self._default_step_function)
        W = check_array(weights, "weights", (None, self.n_weights))
        n_members = W.shape[0]
        if n_members == 0:
            raise ValueError("`weights` must contain at least one member; got shape (0, ...)")
        G = (np.tile(self._goal_y, (n_members, 1)) if goals is None
             else check_array(goals, "goals", (n_members, self.n_dims)))
        taus = (np.full(n_members, self._execution_time) if execution_times is None
                else check_array(execution_times, "execution_times", (n_members,)))
        if np.any(taus <= 0.0):
            raise ValueError("`execution_times` must all be > 0")
        run_t = float(taus.max()) if run_t is None else check_positive(run_t, "run_t")
        n_threads = check_int(n_threads, "n_threads", minimum=1)
        spec = None if coupling_term is None else getattr(coupling_term, "_kernel_spec", None)
        if coupling_term is not None and spec is None:
            raise ValueError(
                "open_loop_batch accepts only the built-in (compiled) coupling terms; "
                f"got {type(coupling_term).__name__} — use open_loop for Python coupling terms"
            )
        self._check_coupling(coupling_term)
        self._prepare()
        polys = np.zeros((n_members, 6, self.n_dims))
        if self._goal_mode == 1:
            for i in range(n_members):
                polys[i] = quintic_goal_coefficients(
                    taus[i], (self._start_y, self._start_yd, self._start_ydd),
                    (G[i], self._goal_yd, self._goal_ydd))
        self._kernel.set_coupling(*(spec if spec is not None else (0, np.zeros(1))))
        T = time_grid(run_t, self._dt)
        Y = np.empty((n_members, T.shape[0], self.n_dims))
        chunks = np.array_split(np.arange(n_members), min(n_threads, n_members))

        def run(idx: np.ndarray) -> int:
            lo, hi = int(idx[0]), int(idx[-1]) + 1
            return self._kernel.open_loop_batch(
                T, W[lo:hi], G[lo:hi], taus[lo:hi], polys[lo:hi], self._start_yd,
                Y[lo:hi], integrator)

        if len(chunks) == 1:
            failures = run(chunks[0])
        else:
            with ThreadPoolExecutor(len(chunks)) as pool:
                failures = sum(pool.map(run, chunks))
        if failures:
            bad = np.flatnonzero(~np.isfinite(Y).all(axis=(1, 2)))
            raise NonFiniteStateError(
                f"open_loop_batch: {failures} member(s) diverged (non-finite state): "
                f"indices {bad.tolist()[:10]}"
            )
        return T, Y

    # -- imitation -----------------------------------------------------------------------
    @abc.abstractmethod
    def _forces(self, T: np.ndarray, Y: np.ndarray, Yd: np.ndarray, Ydd: np.ndarray,
                tau: float) -> np.ndarray:
        """Target forces of the forcing term for a demonstration, shape (n_steps, n_dims)."""

    def _fit(self, T: np.ndarray, Y: np.ndarray, allow_final_velocity: bool,
             regularization_coefficient: float) -> None:
        # the final-velocity DMP needs accurate end derivatives: they are meta-parameters
        moving_goal = self._goal_mode == 1
        Yd, Ydd = demo_derivatives(T, Y, allow_final_velocity, moving_goal,
                                   edge_order=2 if moving_goal else 1)
        tau = T[-1] - T[0]
        self._configure_from_demo(Y, Yd, Ydd)
        F = self._forces(T, Y, Yd, Ydd, tau)
        X = self.forcing_term.design_matrix(T)
        self.forcing_term.weights_[...] = ridge_regression(X, F, regularization_coefficient)
        self._weights_ready = True
        self._weights_changed()
        self._meta_changed()

    def _configure_from_demo(self, Y: np.ndarray, Yd: np.ndarray, Ydd: np.ndarray) -> None:
        self.configure(start_y=Y[0], goal_y=Y[-1])

    # -- persistence protocol ------------------------------------------------------------
    def _constructor_args(self) -> dict[str, Any]:
        return {
            "n_dims": self.n_dims,
            "execution_time": self._execution_time,
            "dt": self._dt,
            "n_weights_per_dim": self.n_weights_per_dim,
            "int_dt": self.int_dt,
            "p_gain": self.p_gain,
            "alpha_y": self.alpha_y.tolist(),
            "beta_y": self.beta_y.tolist(),
        }

    def _state(self) -> dict[str, Any]:
        state: dict[str, Any] = {name: getattr(self, "_" + name).copy() for name in (
            "start_y", "start_yd", "start_ydd", "goal_y", "goal_yd", "goal_ydd")}
        state["weights_ready"] = self._weights_ready
        state["weights"] = self.forcing_term.weights_.copy()
        return state

    def _restore_state(self, state: dict[str, Any]) -> None:
        self.configure(**{k: state[k] for k in (
            "start_y", "start_yd", "start_ydd", "goal_y", "goal_yd", "goal_ydd")})
        self.t = 0.0
        self.forcing_term.weights_[...] = check_array(
            state["weights"], "weights", self.forcing_term.shape)
        self._weights_ready = bool(state["weights_ready"])
        self._weights_changed()

    def _rollout(self) -> np.ndarray:
        """A deterministic trajectory (used by the persistence round-trip test)."""
        _, Y, Yd = self.open_loop(return_velocities=True)
        return np.hstack([Y, Yd])


@register_persistent
class DMP(_DMPFamily):
    r"""Dynamical movement primitive (Ijspeert et al. 2013).

    Transformation system (eq. 2.1), with the smooth-scaling term of Pastor et al. (2009)
    underlined (only with ``smooth_scaling=True``):

    .. math::

        \tau^2 \ddot{y} = \alpha_y \left(\beta_y (g - y) - \tau \dot{y}
        - \underline{\beta_y (g - y_0) z}\right) + f(z) + C_t

    Parameters
    ----------
    n_dims : int
        State dimensions.
    execution_time : float, optional
        :math:`\tau` (s), > 0.
    dt : float, optional
        Time between :meth:`step` calls, > 0.
    n_weights_per_dim : int, optional
        Basis functions per dimension, >= 2.
    int_dt : float, optional
        Euler sub-step, > 0 (RK4 takes one step per ``dt``).
    p_gain : float, optional
        Gain of the tracking term, >= 0.
    smooth_scaling : bool, optional
        Interpolate between the old and the new goal scaling (no jump when the goal moves).
    alpha_y, beta_y : float or array-like, shape (n_dims,), optional
        Gains of the transformation system, > 0.

    Examples
    --------
    >>> import numpy as np
    >>> T = np.linspace(0.0, 1.0, 101)
    >>> Y = np.column_stack([np.sin(np.pi * T) ** 2, T ** 2 * (3 - 2 * T)])
    >>> dmp = DMP(n_dims=2, execution_time=1.0, dt=0.01, n_weights_per_dim=20)
    >>> T2, Y2 = dmp.imitate(T, Y).open_loop()
    >>> Y2.shape
    (101, 2)
    >>> bool(np.abs(Y2 - Y).max() < 0.01)
    True
    """

    def __init__(
        self,
        n_dims: int,
        execution_time: float = 1.0,
        dt: float = 0.01,
        n_weights_per_dim: int = 10,
        int_dt: float = 0.001,
        p_gain: float = 0.0,
        smooth_scaling: bool = False,
        alpha_y: Any = 25.0,
        beta_y: Any = 6.25,
    ) -> None:
        super().__init__(n_dims, execution_time, dt, n_weights_per_dim, int_dt, p_gain,
                         smooth_scaling, alpha_y, beta_y)

    def imitate(
        self,
        T: npt.ArrayLike,
        Y: npt.ArrayLike,
        regularization_coefficient: float = 0.0,
        allow_final_velocity: bool = False,
    ) -> Self:
        r"""Learn the weights and set start and goal from one demonstration.

        Target forces (Ijspeert et al. 2013, eq. 2.9; smooth-scaling term underlined):

        .. math::

            f_t = \tau^2 \ddot{y}_t - \alpha_y \left(\beta_y (g - y_t) - \tau \dot{y}_t
            - \underline{\beta_y (g - y_0) z_t}\right)

        with :math:`\tau = T_{-1} - T_0`, derivatives by central differences, then ridge
        regression on the basis functions.

        Parameters
        ----------
        T : array-like, shape (n_steps,)
            Strictly increasing times (integers work; never modified).
        Y : array-like, shape (n_steps, n_dims)
            Positions (never modified).
        regularization_coefficient : float, optional
            Ridge coefficient :math:`\lambda \ge 0`.
        allow_final_velocity : bool, optional
            Keep the demonstrated final velocity instead of zeroing it.

        Returns
        -------
        self
        """
        T, Y = check_demonstration(T, Y, self.n_dims)
        self._fit(T, Y, allow_final_velocity, regularization_coefficient)
        return self

    def _forces(self, T: np.ndarray, Y: np.ndarray, Yd: np.ndarray, Ydd: np.ndarray,
                tau: float) -> np.ndarray:
        g, y0 = Y[-1], Y[0]
        inner = self.beta_y * (g - Y) - tau * Yd
        if self.smooth_scaling:
            z = phase(T, self.forcing_term.alpha_z, T[-1], T[0])
            inner = inner - self.beta_y * (g - y0) * z[:, np.newaxis]
        return tau**2 * Ydd - self.alpha_y * inner

    def _constructor_args(self) -> dict[str, Any]:
        return {**super()._constructor_args(), "smooth_scaling": self.smooth_scaling}

    @classmethod
    def _example(cls, rng: np.random.Generator) -> DMP:
        T = np.linspace(0.0, 1.0, 51)
        Y = np.cumsum(rng.normal(size=(51, 3)), axis=0) * 0.01
        return cls(3, execution_time=1.0, dt=0.02, n_weights_per_dim=8).imitate(T, Y)


@register_persistent
class DMPWithFinalVelocity(_DMPFamily):
    r"""DMP that reaches a goal velocity, with a moving quintic goal (Mülling et al. 2013).

    .. math::

        \tau^2 \ddot{y} = \alpha_y \left(\beta_y (g_m - y) + \tau (\dot g_m - \dot y)\right)
        + f(z) + C_t + \tau^2 \ddot g_m

    where :math:`g_m(t)` is the quintic from :math:`(y_0, \dot y_0, \ddot y_0)` at 0 to
    :math:`(g, \dot g, \ddot g)` at :math:`\tau` (:func:`quintic_goal_coefficients`, solved
    once per change of a meta-parameter, not every step); after :math:`\tau`,
    :math:`g_m = g` and its derivatives are 0. The default integrator is Euler, as in the
    old library; ``step_function="rk4"`` is available.

    Parameters
    ----------
    n_dims, execution_time, dt, n_weights_per_dim, int_dt, p_gain, alpha_y, beta_y
        As for :class:`DMP` (smooth scaling is built into the moving goal).
    """

    _goal_mode = 1
    _default_step_function = "euler"

    def __init__(
        self,
        n_dims: int,
        execution_time: float = 1.0,
        dt: float = 0.01,
        n_weights_per_dim: int = 10,
        int_dt: float = 0.001,
        p_gain: float = 0.0,
        alpha_y: Any = 25.0,
        beta_y: Any = 6.25,
    ) -> None:
        super().__init__(n_dims, execution_time, dt, n_weights_per_dim, int_dt, p_gain,
                         False, alpha_y, beta_y)

    def imitate(
        self, T: npt.ArrayLike, Y: npt.ArrayLike, regularization_coefficient: float = 0.0
    ) -> Self:
        r"""Learn the weights and all six meta-parameters from one demonstration.

        Target forces with the moving goal :math:`g_m` of the demonstration:

        .. math::

            f_t = \tau^2 \ddot{y}_t - \alpha_y \left(\beta_y (g_m - y_t)
            + \tau (\dot g_m - \dot y_t)\right) - \tau^2 \ddot g_m

        Derivatives by central differences with second-order one-sided ones at the ends
        (the old library used forward differences, which lag by half a step); the final
        velocity and acceleration are kept.

        Parameters
        ----------
        T : array-like, shape (n_steps,)
        Y : array-like, shape (n_steps, n_dims)
        regularization_coefficient : float, optional

        Returns
        -------
        self
        """
        T, Y = check_demonstration(T, Y, self.n_dims)
        self._fit(T, Y, True, regularization_coefficient)
        return self

    def _configure_from_demo(self, Y: np.ndarray, Yd: np.ndarray, Ydd: np.ndarray) -> None:
        self.configure(start_y=Y[0], start_yd=Yd[0], start_ydd=Ydd[0],
                       goal_y=Y[-1], goal_yd=Yd[-1], goal_ydd=Ydd[-1])

    def _forces(self, T: np.ndarray, Y: np.ndarray, Yd: np.ndarray, Ydd: np.ndarray,
                tau: float) -> np.ndarray:
        coefficients = quintic_goal_coefficients(
            tau, (Y[0], Yd[0], Ydd[0]), (Y[-1], Yd[-1], Ydd[-1]))
        t = (T - T[0])[:, np.newaxis]
        k = np.arange(6)
        G = (t ** k) @ coefficients
        Gd = (k[1:] * t ** (k[1:] - 1)) @ coefficients[1:]
        Gdd = (k[2:] * (k[2:] - 1) * t ** (k[2:] - 2)) @ coefficients[2:]
        return (tau**2 * Ydd - self.alpha_y * (self.beta_y * (G - Y) + tau * (Gd - Yd))
                - tau**2 * Gdd)

    @classmethod
    def _example(cls, rng: np.random.Generator) -> DMPWithFinalVelocity:
        T = np.linspace(0.0, 1.0, 51)
        Y = np.column_stack([T**2, np.sin(T)]) + 0.01 * rng.normal(size=(51, 2))
        return cls(2, execution_time=1.0, dt=0.02, n_weights_per_dim=8).imitate(T, Y)

