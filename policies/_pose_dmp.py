"""Shared implementation of the Cartesian and dual Cartesian DMPs (state, kernel, imitation)."""

from __future__ import annotations

from typing import Any, Self

import numpy as np

from mp_gym._checks import check_array
from mp_gym.policies import _cartesian_kernels
from mp_gym.policies import _rotations as rot
from mp_gym.policies._canonical_system import phase
from mp_gym.policies._imitation import check_demonstration, demo_derivatives, ridge_regression
from mp_gym.policies._kernel_primitive import KernelPrimitive
from mp_gym.policies._pose import angular_velocities, check_quaternions

__all__ = ["CARTESIAN_STEP_FUNCTIONS", "PoseDMPBase", "quaternion_forces"]

#: Step-function names of the Cartesian DMPs and the compiled integrator of the position part
#: each selects (0 semi-implicit Euler, 1 RK4). The orientation always uses Euler sub-steps
#: of ``int_dt``. ``"cython"``/``"python"`` name the old library's (Euler) step functions.
CARTESIAN_STEP_FUNCTIONS = {"rk4": 1, "euler": 0, "rk4-cython": 1, "euler-cython": 0,
                            "cython": 0, "python": 0}
_QUATERNION_STEP_FUNCTIONS = {"cython": 0, "python": 0}
_STATUS_BAD_QUATERNION = 3
_STATUS_BAD_INPUT = 4


class PoseDMPBase(KernelPrimitive):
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
        super().__init__(7 * a, 6 * a, execution_time, dt, n_weights_per_dim, int_dt, p_gain,
                         smooth_scaling, alpha_y, beta_y)

    # -- hooks of KernelPrimitive --------------------------------------------------------------
    def _make_kernel(self, n_dims: int, n_vel_dims: int) -> Any:
        return _cartesian_kernels.PoseDMPKernel(self._n_arms, self.n_weights_per_dim)

    def _init_extra(self) -> None:
        for arm in range(self._n_arms):  # identity orientations: valid before configure
            self._start_y[7 * arm + 3] = self._goal_y[7 * arm + 3] = 1.0

    @property
    def _coupling_dims(self) -> int:
        return 3 if self._n_arms == 1 else 14

    @property
    def _coupling_what(self) -> str:
        return "the 3-D position" if self._n_arms == 1 else "the 14-D dual state"

    def _quaternion_slices(self) -> list[slice]:
        return [slice(7 * arm + 3, 7 * arm + 7) for arm in range(self._n_arms)]

    def _check_meta(self, name: str, value: np.ndarray) -> np.ndarray:
        if name in ("start_y", "goal_y"):
            for sl in self._quaternion_slices():
                value[sl] = check_quaternions(value[sl], f"{name}[{sl.start}:{sl.stop}]")
        return value

    def _check_goals(self, goals: np.ndarray) -> np.ndarray:
        # normalised exactly as configure(goal_y=...) does
        for sl in self._quaternion_slices():
            goals[:, sl] = check_quaternions(goals[:, sl], f"goals[:, {sl.start}:{sl.stop}]")
        return goals

    def _meta_changed(self) -> None:
        self._kernel.set_scalars(self._execution_time, self.forcing_term.alpha_z, self.p_gain,
                                 self.smooth_scaling)

    def _run_batch(self, T: np.ndarray, W: np.ndarray, G: np.ndarray, taus: np.ndarray,
                   Y: np.ndarray, integrator: int) -> int:
        return self._kernel.open_loop_batch(T, W, G, taus, self._start_yd, Y, integrator)

    # goal offsets for ParameterSpace: position offsets and rotation vectors per arm
    @property
    def _goal_offset_dims(self) -> int:
        return 6 * self._n_arms

    @staticmethod
    def _apply_goal_offset(goal: np.ndarray, offset: np.ndarray) -> np.ndarray:
        goal = goal.copy()
        for arm in range(goal.shape[0] // 7):
            p, v = 7 * arm, 6 * arm
            goal[p:p + 3] += offset[v:v + 3]
            goal[p + 3:p + 7] = rot.quaternion_product(
                rot.quaternion_exp(offset[v + 3:v + 6]), goal[p + 3:p + 7])
        return goal

    @staticmethod
    def _goal_offset_of(base_goal: np.ndarray, goal: np.ndarray) -> np.ndarray:
        offset = np.empty(6 * (goal.shape[0] // 7))
        for arm in range(goal.shape[0] // 7):
            p, v = 7 * arm, 6 * arm
            offset[v:v + 3] = goal[p:p + 3] - base_goal[p:p + 3]
            offset[v + 3:v + 6] = rot.quaternion_log(rot.quaternion_product(
                goal[p + 3:p + 7], rot.quaternion_conjugate(base_goal[p + 3:p + 7])))
        return offset

    # -- execution -------------------------------------------------------------------------
    def _raise_status(self, status: int, where: str, last_y: Any = None,
                      last_yd: Any = None) -> None:
        if status in (_STATUS_BAD_QUATERNION, _STATUS_BAD_INPUT):
            self._check_state(last_y, last_yd)  # raises the detailed ValueError
        self._raise_non_finite(where)

    def _check_state(self, last_y: Any, last_yd: Any) -> tuple[np.ndarray, np.ndarray]:
        hint = "[pose_left, pose_right]" if self.n_dims == 14 else "(x, y, z, qw, qx, qy, qz)"
        last_y = check_array(last_y, "last_y", (self.n_dims,), hint=hint)
        last_yd = check_array(last_yd, "last_yd", (self.n_vel_dims,))
        for sl in self._quaternion_slices():
            check_quaternions(last_y[sl], f"last_y[{sl.start}:{sl.stop}]")
        return last_y, last_yd

    def _step(self, last_y: Any, last_yd: Any, coupling_term: Any,
              step_function: str | None) -> tuple[np.ndarray, np.ndarray]:
        integrator = self._integrator(step_function)
        # fast path: the kernel checks finiteness and unit quaternions (status 3, 4)
        last_y, last_yd = self._checked_state(last_y, last_yd)
        if coupling_term is not None:
            self._check_coupling(coupling_term)
        self.last_t = self.t
        status = self._kernel.step(last_y, last_yd, integrator, coupling_term)
        if status:
            self._raise_status(status, "step", last_y, last_yd)
        _advance_clock(coupling_term, self.t)
        return self._kernel.current_y.copy(), self._kernel.current_yd.copy()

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
            inner_p = beta[:3] * (P[-1] - P) - tau * Pd
            if self.smooth_scaling:
                inner_p = inner_p - beta[:3] * (P[-1] - P[0]) * z
            F[:, v:v + 3] = tau**2 * Pdd - alpha[:3] * inner_p
            F[:, v + 3:v + 6] = quaternion_forces(T, Q, alpha[3:], beta[3:], z,
                                                  allow_final_velocity, self.smooth_scaling)[0]
        X = self.forcing_term.design_matrix(T)
        self.configure(start_y=Y[0], goal_y=Y[-1])
        self._set_fitted_weights(ridge_regression(X, F, regularization_coefficient))
        return self

    # -- persistence protocol --------------------------------------------------------------
    def _constructor_args(self) -> dict[str, Any]:
        return {**super()._constructor_args(), "smooth_scaling": self.smooth_scaling}

    def _rollout(self) -> np.ndarray:
        return self.open_loop()[1]


def quaternion_forces(T: np.ndarray, Q: np.ndarray, alpha: np.ndarray, beta: np.ndarray,
                      z: np.ndarray, allow_final_velocity: bool, smooth_scaling: bool
                      ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    r"""Target forces of a quaternion DMP for one demonstrated orientation trajectory.

    :math:`f_t = \tau^2 \dot\omega_t - \alpha_y (\beta_y \operatorname{Log}(g \otimes
    \bar q_t) - \tau \omega_t - \underline{\beta_y \operatorname{Log}(g \otimes \bar q_0)
    z_t})` (Ude et al. 2014, smooth scaling underlined).

    Parameters
    ----------
    T : array, shape (n_steps,)
    Q : array, shape (n_steps, 4)
        Unit quaternions (w, x, y, z).
    alpha, beta : array, shape (3,)
    z : array, shape (n_steps, 1)
        Phase at ``T``.

    Returns
    -------
    F, Qd, Qdd : array, shape (n_steps, 3)
        Forces, angular velocities and accelerations (final acceleration zeroed, final
        velocity too unless ``allow_final_velocity``).
    """
    tau = T[-1] - T[0]
    Qd = angular_velocities(T, Q)
    if not allow_final_velocity:
        Qd[-1] = 0.0
    Qdd = np.gradient(Qd, T, axis=0)
    Qdd[-1] = 0.0
    error = rot.quaternion_log(rot.quaternion_product(Q[-1], rot.quaternion_conjugate(Q)))
    inner_q = beta * error - tau * Qd
    if smooth_scaling:
        inner_q = inner_q - beta * error[0] * z
    return tau**2 * Qdd - alpha * inner_q, Qd, Qdd


def _advance_clock(coupling_term: Any, t: float) -> None:
    # couplings with a clock (CouplingTermDualCartesianTrajectory) follow the primitive's time
    if coupling_term is not None and hasattr(coupling_term, "_follow_time"):
        coupling_term._follow_time(t)
