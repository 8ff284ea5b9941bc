"""State-following DMP: a spring-damper that follows a sequence of via-points."""

from __future__ import annotations

import math
from typing import Any, Self

import numpy as np
import numpy.typing as npt

from mp_gym._checks import check_array, check_int, check_positive, check_real
from mp_gym.errors import NonFiniteStateError
from mp_gym.policies import _kernels
from mp_gym.policies._base import PointToPointMovement, WeightsMixin, check_dt_pair, check_gains
from mp_gym.policies._canonical_system import canonical_system_alpha, phase
from mp_gym.policies._forcing_term import rbf_centers_and_widths
from mp_gym.policies._imitation import check_demonstration, demo_derivatives, ridge_regression
from mp_gym.policies._persistence import Persistent, register_persistent
from mp_gym.policies._time_grid import check_time_grid, time_grid

__all__ = ["StateFollowingDMP", "StateFollowingForcingTerm"]

_OVERLAP = 0.1


class StateFollowingForcingTerm:
    r"""Via-points ``viapoints`` (n_viapoints, n_dims) and their normalised phase RBFs.

    The RBF centres are the phases of the times :math:`i \tau / n` (i < n), the widths are
    chosen so that neighbours overlap at ``overlap`` (the layout of
    ``movement_primitives.dmp._state_following_dmp.StateFollowingForcingTerm``).

    Parameters
    ----------
    n_dims : int
    n_viapoints : int
        >= 2.
    goal_t, start_t : float
        End and start of the movement.
    overlap : float
        In (0, 1); the DMP uses 0.1.
    alpha_z : float
        Canonical-system constant.
    """

    def __init__(self, n_dims: int, n_viapoints: int, goal_t: float, start_t: float,
                 overlap: float, alpha_z: float) -> None:
        n_dims = check_int(n_dims, "n_dims", minimum=1)
        self.n_viapoints = check_int(n_viapoints, "n_viapoints")
        if self.n_viapoints < 2:
            raise ValueError(f"The number of viapoints must be > 1! `n_viapoints` got "
                             f"{self.n_viapoints}")
        self.goal_t, self.start_t = check_real(goal_t, "goal_t"), check_real(start_t, "start_t")
        if self.start_t >= self.goal_t:
            raise ValueError(f"Goal must be chronologically after start! goal_t={goal_t}, "
                             f"start_t={start_t}")
        self.overlap = check_positive(overlap, "overlap")
        self.alpha_z = check_positive(alpha_z, "alpha_z")
        self.execution_time = self.goal_t - self.start_t
        self.centers, self.widths = rbf_centers_and_widths(self.n_viapoints, self.alpha_z,
                                                           self.overlap, last_at_end=False)
        # stored transposed, (n_dims, n_viapoints), the layout of forcing-term weights
        self.weights_ = np.zeros((n_dims, self.n_viapoints))

    @property
    def viapoints(self) -> np.ndarray:
        """Via-points, shape (n_viapoints, n_dims) (a view)."""
        return self.weights_.T

    @property
    def shape(self) -> tuple[int, int]:
        return self.weights_.shape

    def __call__(self, t: npt.ArrayLike, int_dt: float = 0.001) -> np.ndarray:
        """Normalised activations at time(s) ``t``, shape (n_steps, n_viapoints).

        ``int_dt`` is accepted for compatibility and not used.
        """
        z = np.atleast_1d(phase(t, self.alpha_z, self.goal_t, self.start_t))
        psi = np.exp(-self.widths[:, np.newaxis] * (z[np.newaxis] - self.centers[:, np.newaxis])
                     ** 2)
        return (psi / psi.sum(axis=0)).T


@register_persistent
class StateFollowingDMP(WeightsMixin, PointToPointMovement, Persistent):
    r"""DMP that follows via-points activated over the phase (Vidakovic et al. 2019).

    .. math::

        \tau'^2 \ddot y = \sum_i \tilde\psi_i(z)\, \alpha_y \left(\beta_y (v_i - y)
        - \tau' \dot y\right) + C_t, \qquad \tau' = \tau / 2

    with normalised Gaussians :math:`\tilde\psi_i` over the phase (neighbours overlap at 0.1)
    and via-points :math:`v_i`, the weights of this primitive (``get_weights`` returns them
    flattened per dimension, shape (n_dims * n_viapoints,)). Semi-implicit Euler, compiled.
    :meth:`step` integrates from the passed state, as in the old library; unlike it,
    :meth:`imitate` is implemented (least squares for the via-points) and ``get_weights``
    works.

    Parameters
    ----------
    n_dims : int
    execution_time : float
        :math:`\tau` > 0.
    dt : float, optional
    n_viapoints : int, optional
        >= 2.
    int_dt : float, optional
    alpha_y, beta_y : float or array-like, shape (n_dims,), optional
    """

    def __init__(self, n_dims: int, execution_time: float, dt: float = 0.01,
                 n_viapoints: int = 10, int_dt: float = 0.001, alpha_y: Any = 25.0,
                 beta_y: Any = 6.25) -> None:
        n_dims = check_int(n_dims, "n_dims", minimum=1)
        super().__init__(n_dims, n_dims)
        self.execution_time = check_positive(execution_time, "execution_time")
        self.dt_, self.int_dt = check_dt_pair(dt, int_dt)
        check_time_grid(self.execution_time, self.dt_)
        self.n_viapoints = check_int(n_viapoints, "n_viapoints")
        self.alpha_y = check_gains(alpha_y, n_dims, "alpha_y")
        self.beta_y = check_gains(beta_y, n_dims, "beta_y")
        self.alpha_z = canonical_system_alpha(0.01, self.execution_time, 0.0)
        self.forcing_term = StateFollowingForcingTerm(n_dims, self.n_viapoints,
                                                      self.execution_time, 0.0, _OVERLAP,
                                                      self.alpha_z)
        self._kernel = _kernels.DMPKernel(n_dims, self.n_viapoints)
        self._kernel.bind(alpha_y=self.alpha_y, beta_y=self.beta_y,
                          centers=self.forcing_term.centers, widths=self.forcing_term.widths,
                          weights=self.forcing_term.weights_, start_y=self._start_y,
                          goal_y=self._goal_y)
        self._kernel.set_scalars(self.execution_time, self.alpha_z, 0.0, False, 0)
        self._kernel.int_dt = self.int_dt

    @property
    def execution_time_(self) -> float:
        """Duration :math:`\tau`; setting it rescales the movement in time, keeping weights."""
        return self.execution_time

    @execution_time_.setter
    def execution_time_(self, execution_time: float) -> None:
        self.execution_time = check_positive(execution_time, "execution_time_")
        self._kernel.set_scalars(self.execution_time, self.alpha_z, 0.0, False, 0)

    def reset(self) -> Self:
        """Reset time to 0."""
        self.t = 0.0
        self.last_t = None
        return self

    def _integrate(self, T: np.ndarray, y: np.ndarray, yd: np.ndarray, coupling_term: Any
                   ) -> tuple[np.ndarray, np.ndarray]:
        self._require_weights()
        Y = np.empty((T.shape[0], self.n_dims))
        Yd = np.empty_like(Y)
        Y[0], Yd[0] = y, yd
        status = _kernels.state_following_rollout(self._kernel, T, Y, Yd, coupling_term)
        if status:
            raise NonFiniteStateError("StateFollowingDMP: the state became non-finite (NaN or inf)")
        return Y, Yd

    def step(self, last_y: npt.ArrayLike, last_yd: npt.ArrayLike, coupling_term: Any = None
             ) -> tuple[np.ndarray, np.ndarray]:
        """Advance ``dt_`` from the given state.

        Returns
        -------
        y, yd : array, shape (n_dims,) (copies, never the primitive's own arrays)
        """
        y = check_array(last_y, "last_y", (self.n_dims,))
        yd = check_array(last_yd, "last_yd", (self.n_dims,))
        Y, Yd = self._integrate(np.array([self.t, self.t + self.dt_]), y, yd, coupling_term)
        self.last_t = self.t
        self.t += self.dt_
        return Y[1], Yd[1]

    def open_loop(self, run_t: float | None = None, coupling_term: Any = None
                  ) -> tuple[np.ndarray, np.ndarray]:
        """Roll out from ``start_y`` at rest.

        Returns
        -------
        T : array, shape (n_steps,)
        Y : array, shape (n_steps, n_dims)
        """
        run_t = self.execution_time if run_t is None else check_positive(run_t, "run_t")
        T = time_grid(run_t, self.dt_)
        Y, _ = self._integrate(T, self._start_y, np.zeros(self.n_dims), coupling_term)
        return T, Y

    def imitate(self, T: npt.ArrayLike, Y: npt.ArrayLike, regularization_coefficient: float = 0.0,
                allow_final_velocity: bool = False) -> Self:
        r"""Fit the via-points to a demonstration by (ridge) least squares.

        The dynamics are linear in the via-points:
        :math:`\sum_i \tilde\psi_i(z_t) v_i = y_t + (\tau' \dot y_t + \tau'^2 \ddot y_t /
        \alpha_y) / \beta_y`, solved per dimension over the demonstration's phase.

        Returns
        -------
        self
        """
        T, Y = check_demonstration(T, Y, self.n_dims)
        Yd, Ydd = demo_derivatives(T, Y, allow_final_velocity)
        tau2 = 0.5 * (T[-1] - T[0])
        target = Y + (tau2 * Yd + tau2**2 * Ydd / self.alpha_y) / self.beta_y
        z = phase(T, self.alpha_z, T[-1], T[0])
        psi = np.exp(-self.forcing_term.widths[:, None]
                     * (z[None] - self.forcing_term.centers[:, None]) ** 2)
        X = psi / psi.sum(axis=0)
        self.forcing_term.weights_[...] = ridge_regression(X, target, regularization_coefficient)
        self._weights_ready = True
        self.configure(start_y=Y[0], goal_y=Y[-1])
        return self

    def _constructor_args(self) -> dict[str, Any]:
        return {"n_dims": self.n_dims, "execution_time": self.execution_time, "dt": self.dt_,
                "n_viapoints": self.n_viapoints, "int_dt": self.int_dt,
                "alpha_y": self.alpha_y.tolist(), "beta_y": self.beta_y.tolist()}

    def _state(self) -> dict[str, Any]:
        return {"start_y": self._start_y.copy(), "goal_y": self._goal_y.copy(),
                "weights": self.forcing_term.weights_.copy(),
                "weights_ready": self._weights_ready}

    def _restore_state(self, state: dict[str, Any]) -> None:
        self.configure(start_y=state["start_y"], goal_y=state["goal_y"])
        self.forcing_term.weights_[...] = check_array(state["weights"], "weights",
                                                      self.forcing_term.shape)
        self._weights_ready = True  # files of older versions may say False: zero weights

    def _rollout(self) -> np.ndarray:
        return self.open_loop()[1]

    @classmethod
    def _example(cls, rng: np.random.Generator) -> StateFollowingDMP:
        T = np.linspace(0.0, 1.0, 51)
        Y = np.column_stack([np.sin(math.pi * T) ** 2, T**2]) + 0.01 * rng.normal(size=(51, 2))
        return cls(2, execution_time=1.0, dt=0.02, n_viapoints=6).imitate(T, Y)
