"""Shared implementation of the primitives that run on a compiled kernel object.

:class:`KernelPrimitive` owns the meta-parameters, the forcing term and the kernel, keeps
them in sync, and implements time, stepping, open loop, batched open loop and persistence.
The DMP family (``_dmp.py``) and the Cartesian family (``_pose_dmp.py``) differ only in the
hooks listed on the class.
"""

from __future__ import annotations

import abc
from concurrent.futures import ThreadPoolExecutor
from typing import Any, Self

import numpy as np
import numpy.typing as npt

from mp_gym._checks import check_array, check_int, check_positive
from mp_gym.errors import NonFiniteStateError
from mp_gym.policies._base import (
    PointToPointMovement,
    WeightsMixin,
    check_dt_pair,
    check_gains,
    resolve_step_function,
)
from mp_gym.policies._canonical_system import canonical_system_alpha
from mp_gym.policies._forcing_term import ForcingTerm
from mp_gym.policies._persistence import Persistent
from mp_gym.policies._time_grid import check_time_grid, time_grid

__all__ = ["MAX_STATE_MAGNITUDE", "KernelPrimitive"]

#: ``open_loop`` and ``open_loop_batch`` raise :class:`NonFiniteStateError` when a position or
#: velocity leaves this magnitude (e.g. weights of 1e300); ``step`` checks only for NaN/inf.
MAX_STATE_MAGNITUDE = 1e12
_GOAL_PHASE = 0.01  # z(tau): the phase has decayed to 1 % at the end of the movement
_OVERLAP = 0.8
_META_NAMES = ("start_y", "start_yd", "start_ydd", "goal_y", "goal_yd", "goal_ydd")


def _is_fast_vector(value: Any, shape: tuple[int]) -> bool:
    """A C-contiguous float64 ndarray of the given shape (no copy or check needed)."""
    return (value.__class__ is np.ndarray and value.shape == shape
            and value.dtype == np.float64 and value.flags.c_contiguous)


class KernelPrimitive(WeightsMixin, PointToPointMovement, Persistent, abc.ABC):
    """Base of the DMP-like primitives that run on a compiled kernel.

    Subclasses set ``_step_functions`` and ``_default_step_function`` and implement
    ``_make_kernel()``, ``_kernel_arrays(weights)``, ``_meta_changed()``,
    ``_run_batch(T, W, G, taus, Y, integrator)``, ``_check_goals(G)`` and
    ``_coupling_dims`` (the size of the state a coupling term acts on).
    """

    _step_functions: dict[str, int]
    _default_step_function = "rk4"
    _coupling_dims: int

    def __init__(self, n_dims: int, n_vel_dims: int, execution_time: float, dt: float,
                 n_weights_per_dim: int, int_dt: float, p_gain: float, smooth_scaling: bool,
                 alpha_y: Any, beta_y: Any) -> None:
        self.n_weights_per_dim = check_int(n_weights_per_dim, "n_weights_per_dim")
        if self.n_weights_per_dim < 2:
            raise ValueError("The number of weights per dimension must be > 1! "
                             f"`n_weights_per_dim` got {self.n_weights_per_dim}")
        self._kernel = self._make_kernel(n_dims, n_vel_dims)
        super().__init__(n_dims, n_vel_dims)
        self._execution_time = check_positive(execution_time, "execution_time")
        self._dt, self.int_dt = check_dt_pair(dt, int_dt)
        check_time_grid(self._execution_time, self._dt)
        self.p_gain = check_positive(p_gain, "p_gain", allow_zero=True)
        self.smooth_scaling = bool(smooth_scaling)
        self.alpha_y = check_gains(alpha_y, n_vel_dims, "alpha_y")
        self.beta_y = check_gains(beta_y, n_vel_dims, "beta_y")
        alpha_z = canonical_system_alpha(_GOAL_PHASE, self._execution_time, 0.0)
        self.forcing_term = ForcingTerm(n_vel_dims, self.n_weights_per_dim,
                                        self._execution_time, 0.0, _OVERLAP, alpha_z)
        self._bound_weights: np.ndarray | None = None
        self._init_extra()
        self._bind()
        self._kernel.dt = self._dt
        self._kernel.int_dt = self.int_dt
        self.initialized = False

    # -- hooks -------------------------------------------------------------------------------
    @abc.abstractmethod
    def _make_kernel(self, n_dims: int, n_vel_dims: int) -> Any:
        """The compiled kernel object (a ``cdef class`` holding the state)."""

    def _kernel_arrays(self, weights: np.ndarray) -> dict[str, np.ndarray]:
        return {"alpha_y": self.alpha_y, "beta_y": self.beta_y,
                "centers": self.forcing_term.centers, "widths": self.forcing_term.widths,
                "weights": weights, "start_y": self._start_y, "goal_y": self._goal_y}

    def _init_extra(self) -> None:
        """Allocate subclass arrays that ``_kernel_arrays`` binds (before the first bind)."""

    def _check_goals(self, goals: np.ndarray) -> np.ndarray:
        return goals

    @abc.abstractmethod
    def _run_batch(self, T: np.ndarray, W: np.ndarray, G: np.ndarray, taus: np.ndarray,
                   Y: np.ndarray, integrator: int) -> int:
        """Fill ``Y`` for the members ``W, G, taus``; returns the number that diverged."""

    # -- kernel synchronisation ---------------------------------------------------------------
    def _bind(self) -> None:
        weights = self.forcing_term.weights_
        if not (isinstance(weights, np.ndarray) and weights.dtype == np.float64
                and weights.shape == self.forcing_term.shape and weights.flags.c_contiguous):
            weights = self.forcing_term.weights_ = check_array(
                weights, "forcing_term.weights_", self.forcing_term.shape)
        self._kernel.bind(**self._kernel_arrays(weights))
        self._bound_weights = weights
        self._meta_changed()

    def _weights_changed(self) -> None:
        invalidate = getattr(self._kernel, "invalidate", None)
        if invalidate is not None:
            invalidate()

    def _prepare(self) -> None:
        """Checks before integrating: weights exist, kernel sees the current arrays."""
        self._require_weights()
        if self.forcing_term.weights_ is not self._bound_weights:
            self._bind()

    # -- scalars the kernel reads --------------------------------------------------------------
    @property
    def smooth_scaling(self) -> bool:
        """Smooth goal scaling (Pastor et al. 2009); may be switched at any time."""
        return self._smooth_scaling

    @smooth_scaling.setter
    def smooth_scaling(self, value: bool) -> None:
        self._smooth_scaling = bool(value)
        self._scalars_changed()

    @property
    def p_gain(self) -> float:
        """Gain of the tracking term, >= 0."""
        return self._p_gain

    @p_gain.setter
    def p_gain(self, value: float) -> None:
        self._p_gain = check_positive(value, "p_gain", allow_zero=True)
        self._scalars_changed()

    def _scalars_changed(self) -> None:
        if "forcing_term" in self.__dict__:  # not during __init__
            self._weights_changed()
            self._meta_changed()

    # -- time ---------------------------------------------------------------------------------
    @property
    def t(self) -> float:
        """Current time of the stepwise execution."""
        return self._kernel.t

    @t.setter
    def t(self, value: float) -> None:
        self._kernel.t = value

    @property
    def execution_time_(self) -> float:
        """Duration :math:`\\tau`; setting it rescales the movement in time, keeping weights."""
        return self._execution_time

    @execution_time_.setter
    def execution_time_(self, execution_time: float) -> None:
        execution_time = check_positive(execution_time, "execution_time_")
        check_time_grid(execution_time, self._dt, "execution_time_")
        self._execution_time = execution_time
        self.forcing_term.goal_t = self.forcing_term.start_t + self._execution_time
        self._meta_changed()

    @property
    def dt_(self) -> float:
        """Time between two :meth:`step` calls (and between ``open_loop`` samples)."""
        return self._dt

    @dt_.setter
    def dt_(self, dt: float) -> None:
        dt = check_positive(dt, "dt_")
        check_time_grid(self._execution_time, dt)
        self._dt = dt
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

    def _start_state(self) -> None:
        """First step: start from ``start_y``/``start_yd`` at the current time ``t``.

        ``configure(t=...)`` before the first step fast-forwards the phase (as in
        ``movement_primitives``); :meth:`reset` also sets ``t`` back to 0.
        """
        t, last_t = self.t, self.last_t
        self._kernel.reset(self._start_yd)
        self.t, self.last_t = t, last_t
        self.initialized = True

    # -- execution ----------------------------------------------------------------------------
    def _integrator(self, step_function: str | None) -> int:
        integrator = self._step_functions.get(step_function or self._default_step_function)
        if integrator is None:
            integrator = resolve_step_function(step_function, self._step_functions)  # raises
        return integrator

    def _check_coupling(self, coupling_term: Any) -> None:
        if coupling_term is None:
            return
        if not callable(getattr(coupling_term, "coupling", None)):
            raise ValueError(
                "`coupling_term` must have a method coupling(y, yd) -> (cd, cdd); "
                f"got {type(coupling_term).__name__}")
        required = getattr(coupling_term, "required_n_dims", None)
        if required is not None and required != self._coupling_dims:
            raise ValueError(
                f"{type(coupling_term).__name__} couples {required} dimensions; couplings of "
                f"this {type(self).__name__} act on {self._coupling_what}")

    @property
    def _coupling_what(self) -> str:
        return f"{self._coupling_dims} dimensions"

    def _raise_non_finite(self, where: str) -> None:
        raise NonFiniteStateError(
            f"{type(self).__name__}.{where}: the state became non-finite (NaN or inf); "
            "check the gains, dt/int_dt and the coupling term")

    def _checked_state(self, last_y: Any, last_yd: Any) -> tuple[np.ndarray, np.ndarray]:
        """``last_y``/``last_yd`` as kernel-ready arrays (the common case costs nothing)."""
        if not _is_fast_vector(last_y, self._shape):
            last_y = check_array(last_y, "last_y", self._shape)
        if not _is_fast_vector(last_yd, self._vel_shape):
            last_yd = check_array(last_yd, "last_yd", self._vel_shape)
        if not self._weights_ready or self.forcing_term.weights_ is not self._bound_weights:
            self._prepare()
        if not self.initialized:
            self._start_state()
        return last_y, last_yd

    def _open_loop(self, run_t: float | None, coupling_term: Any, step_function: str | None,
                   return_velocities: bool) -> tuple[np.ndarray, ...]:
        integrator = self._integrator(step_function)
        run_t = self._execution_time if run_t is None else check_positive(run_t, "run_t")
        self._prepare()
        self._check_coupling(coupling_term)
        T = time_grid(run_t, self._dt)
        Y = np.empty((T.shape[0], self.n_dims))
        Yd = np.empty((T.shape[0], self.n_vel_dims))
        Y[0] = self._start_y
        Yd[0] = self._start_yd
        if self._kernel.open_loop(T, Y, Yd, integrator, coupling_term):
            self._raise_non_finite("open_loop")
        peak = max(float(np.abs(Y).max()), float(np.abs(Yd).max()))
        if peak > MAX_STATE_MAGNITUDE:
            raise NonFiniteStateError(
                f"{type(self).__name__}.open_loop: the state reached |{peak:.3g}|, beyond the "
                f"bound MAX_STATE_MAGNITUDE = {MAX_STATE_MAGNITUDE:g}; check the weights and gains")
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
            One flat weight vector per member (the layout of :meth:`get_weights`).
        goals : array-like, shape (n_members, n_dims), optional
            Goal per member (default: ``goal_y`` for all).
        execution_times : array-like, shape (n_members,), optional
            Duration per member (default: ``execution_time_``).
        run_t : float, optional
            Duration of every rollout, default the largest execution time.
        coupling_term : built-in coupling term, optional
            Only the compiled coupling terms are accepted here (no Python callbacks).
        step_function : str, optional
            See :meth:`step`.
        n_threads : int, optional
            Split the population over this many threads.

        Returns
        -------
        T : array, shape (n_steps,)
        Y : array, shape (n_members, n_steps, n_dims)

        Raises
        ------
        NonFiniteStateError
            If a member's state became non-finite (nothing is returned half-filled).
        """
        integrator = self._integrator(step_function)
        W = check_array(weights, "weights", (None, self.n_weights))
        n_members = W.shape[0]
        if n_members == 0:
            raise ValueError("`weights` must contain at least one member; got shape (0, ...)")
        G = (np.tile(self._goal_y, (n_members, 1)) if goals is None
             else self._check_goals(check_array(goals, "goals", (n_members, self.n_dims))))
        taus = (np.full(n_members, self._execution_time) if execution_times is None
                else check_array(execution_times, "execution_times", (n_members,)))
        if np.any(taus <= 0.0):
            raise ValueError("`execution_times` must all be > 0")
        run_t = float(taus.max()) if run_t is None else check_positive(run_t, "run_t")
        n_threads = check_int(n_threads, "n_threads", minimum=1)
        spec = None if coupling_term is None else getattr(coupling_term, "_kernel_spec", None)
        if coupling_term is not None and spec is None:
            raise ValueError(
                "open_loop_batch accepts only the built-in (compiled) coupling terms; got "
                f"{type(coupling_term).__name__} — use open_loop for Python coupling terms")
        self._check_coupling(coupling_term)
        self._prepare()
        self._kernel.set_coupling(*(spec if spec is not None else (0, np.zeros(1))))
        T = time_grid(run_t, self._dt)
        Y = np.empty((n_members, T.shape[0], self.n_dims))
        chunks = np.array_split(np.arange(n_members), min(n_threads, n_members))

        def run(idx: np.ndarray) -> int:
            lo, hi = int(idx[0]), int(idx[-1]) + 1
            return self._run_batch(T, W[lo:hi], G[lo:hi], taus[lo:hi], Y[lo:hi], integrator)

        if len(chunks) == 1:
            failures = run(chunks[0])
        else:
            with ThreadPoolExecutor(len(chunks)) as pool:
                failures = sum(pool.map(run, chunks))
        if not failures and np.abs(Y).max() > MAX_STATE_MAGNITUDE:
            failures = int((np.abs(Y).max(axis=(1, 2)) > MAX_STATE_MAGNITUDE).sum())
        if failures:
            bad = np.flatnonzero(~(np.isfinite(Y) & (np.abs(Y) <= MAX_STATE_MAGNITUDE))
                                 .all(axis=(1, 2)))
            raise NonFiniteStateError(
                f"open_loop_batch: {failures} member(s) diverged (non-finite state): "
                f"indices {bad.tolist()[:10]}")
        return T, Y

    # -- imitation ----------------------------------------------------------------------------
    def _set_fitted_weights(self, weights: np.ndarray) -> None:
        self.forcing_term.weights_[...] = weights
        self._weights_ready = True
        self._weights_changed()
        self._meta_changed()

    # -- persistence protocol ------------------------------------------------------------------
    def _constructor_args(self) -> dict[str, Any]:
        return {"execution_time": self._execution_time, "dt": self._dt,
                "n_weights_per_dim": self.n_weights_per_dim, "int_dt": self.int_dt,
                "alpha_y": self.alpha_y.tolist(), "beta_y": self.beta_y.tolist()}

    def _state(self) -> dict[str, Any]:
        state: dict[str, Any] = {name: getattr(self, "_" + name).copy() for name in _META_NAMES}
        state["weights_ready"] = self._weights_ready
        state["weights"] = self.forcing_term.weights_.copy()
        return state

    def _restore_state(self, state: dict[str, Any]) -> None:
        self.configure(**{k: state[k] for k in _META_NAMES})
        self.t = 0.0
        self.forcing_term.weights_[...] = check_array(
            state["weights"], "weights", self.forcing_term.shape)
        self._weights_ready = True  # files of older versions may say False: zero weights
        self._weights_changed()
