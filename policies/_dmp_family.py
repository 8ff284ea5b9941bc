"""Shared implementation of the DMP family (DMP, DMPWithFinalVelocity) on the compiled kernel."""

from __future__ import annotations

import abc
from typing import Any

import numpy as np
import numpy.typing as npt

from mp_gym._checks import check_array, check_int
from mp_gym.policies import _kernels
from mp_gym.policies._base import DMP_STEP_FUNCTIONS
from mp_gym.policies._imitation import demo_derivatives, ridge_regression
from mp_gym.policies._kernel_primitive import KernelPrimitive

__all__ = ["DMPFamily", "quintic_goal_coefficients"]

_NDARRAY = np.ndarray
_F64 = np.dtype(np.float64)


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


class DMPFamily(KernelPrimitive):
    """Shared implementation of :class:`DMP` and :class:`DMPWithFinalVelocity`."""

    _goal_mode = 0
    _step_functions = DMP_STEP_FUNCTIONS
    _default_step_function = "rk4"

    def __init__(self, n_dims: int, execution_time: float, dt: float, n_weights_per_dim: int,
                 int_dt: float, p_gain: float, smooth_scaling: bool, alpha_y: Any,
                 beta_y: Any) -> None:
        n_dims = check_int(n_dims, "n_dims", minimum=1)
        super().__init__(n_dims, n_dims, execution_time, dt, n_weights_per_dim, int_dt, p_gain,
                         smooth_scaling, alpha_y, beta_y)

    # -- hooks of KernelPrimitive --------------------------------------------------------------
    def _make_kernel(self, n_dims: int, n_vel_dims: int) -> Any:
        return _kernels.DMPKernel(n_dims, self.n_weights_per_dim)

    def _init_extra(self) -> None:
        self._goal_poly = np.zeros((6, self.n_dims))

    def _kernel_arrays(self, weights: np.ndarray) -> dict[str, np.ndarray]:
        return {**super()._kernel_arrays(weights), "goal_poly": self._goal_poly}

    @property
    def _coupling_dims(self) -> int:
        return self.n_dims

    def _meta_changed(self) -> None:
        if self._goal_mode == 1:
            self._goal_poly[...] = quintic_goal_coefficients(
                self._execution_time,
                (self._start_y, self._start_yd, self._start_ydd),
                (self._goal_y, self._goal_yd, self._goal_ydd),
            )
        self._kernel.set_scalars(self._execution_time, self.forcing_term.alpha_z, self.p_gain,
                                 self.smooth_scaling, self._goal_mode)

    def _run_batch(self, T: np.ndarray, W: np.ndarray, G: np.ndarray, taus: np.ndarray,
                   Y: np.ndarray, integrator: int) -> int:
        polys = np.zeros((W.shape[0], 6, self.n_dims))
        if self._goal_mode == 1:
            for i in range(W.shape[0]):
                polys[i] = quintic_goal_coefficients(
                    taus[i], (self._start_y, self._start_yd, self._start_ydd),
                    (G[i], self._goal_yd, self._goal_ydd))
        return self._kernel.open_loop_batch(T, W, G, taus, polys, self._start_yd, Y,
                                            integrator)

    @property
    def last_t(self) -> float | None:
        """Time of the previous step (None before the first step)."""
        value = self._kernel.last_t
        return None if value != value else value

    @last_t.setter
    def last_t(self, value: float | None) -> None:
        self._kernel.last_t = float("nan") if value is None else value

    # -- execution -----------------------------------------------------------------------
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
        tracking term, an acceleration :math:`k_p (y - y_{measured}) / \\Delta t` that pushes
        the reference ahead of a lagging robot so it catches up, and ``last_yd`` is not used
        (only its shape is checked), the behaviour of ``movement_primitives.dmp.DMP``.
        The first call after construction starts from ``start_y``/``start_yd``;
        :meth:`reset` restarts.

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
        # the hot path: a few identity and shape checks, everything else in the kernel
        integrator = self._step_functions.get(step_function or self._default_step_function)
        if integrator is None:
            integrator = self._integrator(step_function)  # raises, listing the valid names
        shape = self._shape
        if last_y.__class__ is not _NDARRAY or last_y.shape != shape or last_y.dtype is not _F64:
            last_y = check_array(last_y, "last_y", shape)
        if last_yd.__class__ is not _NDARRAY or last_yd.shape != shape:
            check_array(last_yd, "last_yd", shape)
        if not (self._weights_ready and self.initialized
                and self.forcing_term.weights_ is self._bound_weights):
            self._prepare()
            if not self.initialized:
                self._start_state()
        if coupling_term is not None:
            self._check_coupling(coupling_term)
        status, y, yd = self._kernel.step(last_y, integrator, coupling_term)
        if status == _kernels.STATUS_BAD_INPUT:
            raise ValueError("`last_y` must contain only finite values (no NaN or inf)")
        if status:
            self._raise_non_finite("step")
        return y, yd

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
        return self._open_loop(run_t, coupling_term, step_function, return_velocities)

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
        self._set_fitted_weights(ridge_regression(X, F, regularization_coefficient))

    def _configure_from_demo(self, Y: np.ndarray, Yd: np.ndarray, Ydd: np.ndarray) -> None:
        self.configure(start_y=Y[0], goal_y=Y[-1])

    # -- persistence protocol ------------------------------------------------------------
    def _constructor_args(self) -> dict[str, Any]:
        return {"n_dims": self.n_dims, **super()._constructor_args(), "p_gain": self.p_gain}

    def _rollout(self) -> np.ndarray:
        """A deterministic trajectory (used by the persistence round-trip test)."""
        _, Y, Yd = self.open_loop(return_velocities=True)
        return np.hstack([Y, Yd])
