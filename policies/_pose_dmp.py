"""Shared implementation of the Cartesian and dual Cartesian DMPs (state, kernel, imitation)."""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor
from typing import Any, Self

import numpy as np
import numpy.typing as npt

from mp_gym._checks import check_array, check_int, check_positive
from mp_gym.errors import MPGymError
from mp_gym.policies import _cartesian_kernels
from mp_gym.policies._base import PointToPointMovement, WeightsMixin, check_dt_pair
from mp_gym.policies._canonical_system import canonical_system_alpha, phase
from mp_gym.policies._forcing_term import ForcingTerm
from mp_gym.policies._imitation import check_demonstration, demo_derivatives, ridge_regression
from mp_gym.policies._persistence import Persistent
from mp_gym.policies._pose import (
    angular_velocities,
    check_quaternions,
    quaternion_conjugate,
    quaternion_log,
    quaternion_product,
)
from mp_gym.policies._time_grid import time_grid

__all__ = ["CARTESIAN_STEP_FUNCTIONS", "PoseDMPBase"]

#: Step-function names of the Cartesian DMPs and the compiled integrator of the position part
#: each selects (0 semi-implicit Euler, 1 RK4). The orientation always uses Euler sub-steps
#: of ``int_dt``. ``"cython"``/``"python"`` name the old library's (Euler) step functions.
CARTESIAN_STEP_FUNCTIONS = {"rk4": 1, "euler": 0, "rk4-cython": 1, "euler-cython": 0,
                            "cython": 0, "python": 0}
_QUATERNION_STEP_FUNCTIONS = ("cython", "python")
_GOAL_PHASE = 0.01
_OVERLAP = 0.8
_STATUS_BAD_QUATERNION = 3
_STATUS_BAD_INPUT = 4


def _resolve(name: Any, valid: dict[str, int]) -> int:
    try:
        return valid[name]
    except (KeyError, TypeError):
        names = ", ".join(repr(k) for k in valid)
        raise ValueError(f"`step_function` must be one of {names}; got {name!r}") from None


def _gain_vector(value: Any, n: int, name: str) -> np.ndarray:
    array = check_array(value, name, None)
    if array.ndim == 0:
        array = np.full(n, float(array))
    if array.shape != (n,):
        raise ValueError(f"`{name}` must be a scalar or have shape ({n},); got {array.shape}")
    if np.any(array <= 0.0):
        raise ValueError(f"`{name}` must be > 0; got {array.tolist()}")
    return array


class PoseDMPBase(WeightsMixin, PointToPointMovement, Persistent):
    """Shared implementation of :class:`CartesianDMP` (one arm) and DualCartesianDMP (two).

    Per arm the state is ``(x, y, z, qw, qx, qy, qz)`` and the velocity
    ``(vx, vy, vz, ωx, ωy, ωz)``; weights, gains and forcing term use the velocity layout.
    """

    _n_arms = 1
    _step_functions = CARTESIAN_STEP_FUNCTIONS
    _default_step_function = "rk4"

    def __init__(self, execution_time: float, dt: float, n_weights_per_dim: int, int_dt: float,
                 p_gain: float, smooth_scaling: bool, alpha_y: Any, beta_y: Any) -> None:
        a = self._n_arms
        super().__init__(7 * a, 6 * a)
        self._execution_time = check_positive(execution_time, "execution_time")
        self._dt, self.int_dt = check_dt_pair(dt, int_dt)
        self.n_weights_per_dim = check_int(n_weights_per_dim, "n_weights_per_dim", minimum=2)
        self.p_gain = check_positive(p_gain, "p_gain", allow_zero=True)
        self.smooth_scaling = bool(smooth_scaling)
        self.alpha_y = _gain_vector(alpha_y, 6 * a, "alpha_y")
        self.beta_y = _gain_vector(beta_y, 6 * a, "beta_y")
        for arm in range(a):  # identity orientations, so the state is valid before configure
            self._start_y[7 * arm + 3] = self._goal_y[7 * arm + 3] = 1.0
        alpha_z = canonical_system_alpha(_GOAL_PHASE, self._execution_time, 0.0)
        self.forcing_term = ForcingTerm(6 * a, self.n_weights_per_dim, self._execution_time,
                                        0.0, _OVERLAP, alpha_z)
        self._kernel = _cartesian_kernels.PoseDMPKernel(a, self.n_weights_per_dim)
        self._bound_weights: np.ndarray | None = None
        self._bind()
        self._kernel.dt = self._dt
        self._kernel.int_dt = self.int_dt
        self.initialized = False

    # -- validation and kernel synchronisation ----------------------------------------------
    def _quaternion_slices(self) -> list[slice]:
        return [slice(7 * arm + 3, 7 * arm + 7) for arm in range(self._n_arms)]

    def _check_meta(self, name: str, value: np.ndarray) -> np.ndarray:
        if name in ("start_y", "goal_y"):
            for sl in self._quaternion_slices():
                value[sl] = check_quaternions(value[sl], f"{name}[{sl.start}:{sl.stop}]")
        return value

    def _bind(self) -> None:
        weights = self.forcing_term.weights_
        if not (isinstance(weights, np.ndarray) and weights.dtype == np.float64
                and weights.shape == self.forcing_term.shape and weights.flags.c_contiguous):
            weights = self.forcing_term.weights_ = check_array(
                weights, "forcing_term.weights_", self.forcing_term.shape)
        self._kernel.bind(alpha_y=self.alpha_y, beta_y=self.beta_y,
                          centers=self.forcing_term.centers, widths=self.forcing_term.widths,
                          weights=weights, start_y=self._start_y, goal_y=self._goal_y)
        self._bound_weights = weights
        self._meta_changed()

    def _meta_changed(self) -> None:
        self._kernel.set_scalars(self._execution_time, self.forcing_term.alpha_z, self.p_gain,
                                 self.smooth_scaling)

    def _prepare(self) -> None:
        self._require_weights()
        if self.forcing_term.weights_ is not self._bound_weights:
            self._bind()

    # -- time ------------------------------------------------------------------------------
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
        """Velocity of the stepwise execution, shape (n_vel_dims,) (a copy)."""
        return self._kernel.current_yd.copy()

    def reset(self) -> Self:
        """Reset time to 0 and the stepwise state to the start state."""
        self._kernel.reset(self._start_yd)
        self.t = 0.0
        self.last_t = None
        self.initialized = True
        return self

    # -- execution -------------------------------------------------------------------------
    def _check_coupling(self, coupling_term: Any) -> None:
        if coupling_term is None:
            return
        if not callable(getattr(coupling_term, "coupling", None)):
            raise ValueError("`coupling_term` must have a method coupling(y, yd) -> (cd, cdd); "
                             f"got {type(coupling_term).__name__}")
        expected = 3 if self._n_arms == 1 else 14
        required = getattr(coupling_term, "required_n_dims", None)
        if required is not None and required != expected:
            what = "the 3-D position" if expected == 3 else "the 14-D dual state"
            raise ValueError(f"{type(coupling_term).__name__} couples {required} dimensions; "
                             f"{type(self).__name__} couplings act on {what}")

    def _raise_status(self, status: int, where: str, last_y: Any = None,
                      last_yd: Any = None) -> None:
        if status in (_STATUS_BAD_QUATERNION, _STATUS_BAD_INPUT):
            self._check_state(last_y, last_yd)  # raises the detailed ValueError
        raise MPGymError(f"{type(self).__name__}.{where}: the state became non-finite (NaN or "
                         "inf); check the gains, dt/int_dt and the coupling term")

    def _check_state(self, last_y: Any, last_yd: Any) -> tuple[np.ndarray, np.ndarray]:
        hint = "[pose_left, pose_right]" if self.n_dims == 14 else "(x, y, z, qw, qx, qy, qz)"
        last_y = check_array(last_y, "last_y", (self.n_dims,), hint=hint)
        last_yd = check_array(last_yd, "last_yd", (self.n_vel_dims,))
        for sl in self._quaternion_slices():
            check_quaternions(last_y[sl], f"last_y[{sl.start}:{sl.stop}]")
        return last_y, last_yd

    def _step(self, last_y: Any, last_yd: Any, coupling_term: Any,
              step_function: str | None) -> tuple[np.ndarray, np.ndarray]:
        integrator = _resolve(step_function or self._default_step_function,
                              self._step_functions)
        # fast path: the kernel checks finiteness and unit quaternions (status 3, 4)
        if not (type(last_y) is np.ndarray and last_y.shape == (self.n_dims,)
                and last_y.dtype == np.float64 and last_y.flags.c_contiguous):
            last_y = check_array(last_y, "last_y", (self.n_dims,))
        if not (type(last_yd) is np.ndarray and last_yd.shape == (self.n_vel_dims,)
                and last_yd.dtype == np.float64 and last_yd.flags.c_contiguous):
            last_yd = check_array(last_yd, "last_yd", (self.n_vel_dims,))
        if not self._weights_ready or self.forcing_term.weights_ is not self._bound_weights:
            self._prepare()
        if coupling_term is not None:
            self._check_coupling(coupling_term)
        if not self.initialized:
            self.reset()
        self.last_t = self.t
        self._kernel.t = self.t
        status = self._kernel.step(last_y, last_yd, integrator, coupling_term)
        self.t = self._kernel.t
        if status:
            self._raise_status(status, "step", last_y, last_yd)
        _advance_clock(coupling_term, self.t)
        return self._kernel.current_y.copy(), self._kernel.current_yd.copy()

    def _open_loop(self, run_t: float | None, coupling_term: Any, step_function: str | None,
                   return_velocities: bool) -> tuple[np.ndarray, ...]:
        integrator = _resolve(step_function or self._default_step_function,
                              self._step_functions)
        run_t = self._execution_time if run_t is None else check_positive(run_t, "run_t")
        self._prepare()
        self._check_coupling(coupling_term)
        T = time_grid(run_t, self._dt)
        Y = np.empty((T.shape[0], self.n_dims))
        Yd = np.empty((T.shape[0], self.n_vel_dims))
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
            One flat weight vector per member (layout of :meth:`get_weights`).
        goals : array-like, shape (n_members, n_dims), optional
            Goal pose(s) per member, unit quaternions (default: ``goal_y`` for all).
        execution_times : array-like, shape (n_members,), optional
            Duration per member (default: ``execution_time_``).
        run_t : float, optional
            Duration of every rollout, default the largest execution time.
        coupling_term : built-in dual coupling term, optional
            Only the compiled dual coupling terms (DualCartesianDMP); none for CartesianDMP.
        step_function : str, optional
            See :meth:`step`.
        n_threads : int, optional
            Split the population over this many threads.

        Returns
        -------
        T : ndarray, shape (n_steps,)
        Y : ndarray, shape (n_members, n_steps, n_dims)
        """
        integrator = _resolve(step_function or self._default_step_function,
                              self._step_functions)
        W = check_array(weights, "weights", (None, self.n_weights))
        n_members = W.shape[0]
        if n_members == 0:
            raise ValueError("`weights` must contain at least one member; got shape (0, ...)")
        if goals is None:
            G = np.tile(self._goal_y, (n_members, 1))
        else:  # normalised exactly as configure(goal_y=...) does
            G = check_array(goals, "goals", (n_members, self.n_dims))
            for sl in self._quaternion_slices():
                G[:, sl] = check_quaternions(G[:, sl], f"goals[:, {sl.start}:{sl.stop}]")
        taus = (np.full(n_members, self._execution_time) if execution_times is None
                else check_array(execution_times, "execution_times", (n_members,)))
        if np.any(taus <= 0.0):
            raise ValueError("`execution_times` must all be > 0")
        run_t = float(taus.max()) if run_t is None else check_positive(run_t, "run_t")
        n_threads = check_int(n_threads, "n_threads", minimum=1)
        spec = None if coupling_term is None else getattr(coupling_term, "_kernel_spec", None)
        if coupling_term is not None and (spec is None or self._n_arms == 1):
            raise ValueError("open_loop_batch accepts only the built-in dual coupling terms; "
                             f"got {type(coupling_term).__name__} for {type(self).__name__}")
        self._check_coupling(coupling_term)
        self._prepare()
        self._kernel.set_coupling(*(spec if spec is not None else (0, np.zeros(1))))
        T = time_grid(run_t, self._dt)
        Y = np.empty((n_members, T.shape[0], self.n_dims))
        chunks = np.array_split(np.arange(n_members), min(n_threads, n_members))

        def run(idx: np.ndarray) -> int:
            lo, hi = int(idx[0]), int(idx[-1]) + 1
            return self._kernel.open_loop_batch(T, W[lo:hi], G[lo:hi], taus[lo:hi],
                                                self._start_yd, Y[lo:hi], integrator)

        if len(chunks) == 1:
            failures = run(chunks[0])
        else:
            with ThreadPoolExecutor(len(chunks)) as pool:
                failures = sum(pool.map(run, chunks))
        if failures:
            bad = np.flatnonzero(~np.isfinite(Y).all(axis=(1, 2)))
            raise MPGymError(f"open_loop_batch: {failures} member(s) diverged (non-finite "
                             f"state): indices {bad.tolist()[:10]}")
        return T, Y

    # -- imitation -------------------------------------------------------------------------
    def _imitate(self, T: Any, Y: Any, regularization_coefficient: float,
                 allow_final_velocity: bool) -> Self:
        hint = "(x, y, z, qw, qx, qy, qz) per arm"
        T, Y = check_demonstration(T, Y, self.n_dims, hint=hint)
        for sl in self._quaternion_slices():
            Y[:, sl] = check_quaternions(Y[:, sl], f"Y[:, {sl.start}:{sl.stop}]")
        tau = T[-1] - T[0]
        z = phase(T, self.forcing_term.alpha_z, T[-1], T[0])[:, np.newaxis]
        F = np.empty((len(T), self.n_vel_dims))
        for arm in range(self._n_arms):
            p, v = 7 * arm, 6 * arm
            alpha, beta = self.alpha_y[v:v + 6], self.beta_y[v:v + 6]
            P, Q = Y[:, p:p + 3], Y[:, p + 3:p + 7]
            Pd, Pdd = demo_derivatives(T, P, allow_final_velocity)
            Qd = angular_velocities(T, Q)
            if not allow_final_velocity:
                Qd[-1] = 0.0
            Qdd = np.gradient(Qd, T, axis=0)
            Qdd[-1] = 0.0
            error = quaternion_log(quaternion_product(Q[-1], quaternion_conjugate(Q)))
            inner_p = beta[:3] * (P[-1] - P) - tau * Pd
            inner_q = beta[3:] * error - tau * Qd
            if self.smooth_scaling:
                inner_p = inner_p - beta[:3] * (P[-1] - P[0]) * z
                inner_q = inner_q - beta[3:] * error[0] * z
            F[:, v:v + 3] = tau**2 * Pdd - alpha[:3] * inner_p
            F[:, v + 3:v + 6] = tau**2 * Qdd - alpha[3:] * inner_q
        X = self.forcing_term.design_matrix(T)
        self.configure(start_y=Y[0], goal_y=Y[-1])
        self.forcing_term.weights_[...] = ridge_regression(X, F, regularization_coefficient)
        self._weights_ready = True
        self._meta_changed()
        return self

    # -- persistence protocol --------------------------------------------------------------
    def _constructor_args(self) -> dict[str, Any]:
        return {"execution_time": self._execution_time, "dt": self._dt,
                "n_weights_per_dim": self.n_weights_per_dim, "int_dt": self.int_dt,
                "smooth_scaling": self.smooth_scaling, "alpha_y": self.alpha_y.tolist(),
                "beta_y": self.beta_y.tolist()}

    def _state(self) -> dict[str, Any]:
        state: dict[str, Any] = {name: getattr(self, "_" + name).copy() for name in (
            "start_y", "start_yd", "start_ydd", "goal_y", "goal_yd", "goal_ydd")}
        state["weights_ready"] = self._weights_ready
        state["weights"] = self.forcing_term.weights_.copy()
        return state

    def _restore_state(self, state: dict[str, Any]) -> None:
        self.configure(**{k: state[k] for k in (
            "start_y", "start_yd", "start_ydd", "goal_y", "goal_yd", "goal_ydd")})
        self.forcing_term.weights_[...] = check_array(state["weights"], "weights",
                                                      self.forcing_term.shape)
        self._weights_ready = bool(state["weights_ready"])

    def _rollout(self) -> np.ndarray:
        return self.open_loop()[1]


def _advance_clock(coupling_term: Any, t: float) -> None:
    # couplings with a clock (CouplingTermDualCartesianTrajectory) follow the primitive's time
    if coupling_term is not None and hasattr(coupling_term, "_follow_time"):
        coupling_term._follow_time(t)
