"""Probabilistic dynamic movement primitives (ProDMP, Li et al. 2023).

The DMP transformation system with critical damping (:math:`\\beta_y = \\alpha_y / 4`),

.. math::

    \\tau^2 \\ddot y = \\alpha_y (\\beta_y (g - y) - \\tau \\dot y) + f(z),\\qquad
    f(z) = z \\sum_i w_i \\tilde\\psi_i(z),

is a linear ODE with the double root :math:`r = -\\alpha_y / (2\\tau)`. Its solution is

.. math::

    y(t) = g + \\sum_i w_i \\Phi_i(t) + c_1 e^{rt} + c_2 t e^{rt},\\qquad
    \\Phi_i(t) = e^{rt}\\,(t\\, p_{2,i}(t) - p_{1,i}(t)),

    p_{1,i}(t) = \\int_0^t \\frac{t' e^{-rt'} z(t') \\tilde\\psi_i(z(t'))}{\\tau^2}\\,dt',\\quad
    p_{2,i}(t) = \\int_0^t \\frac{e^{-rt'} z(t') \\tilde\\psi_i(z(t'))}{\\tau^2}\\,dt'

(variation of parameters), and :math:`c_1, c_2` follow from the position and velocity at the
start time :math:`t_b`. The trajectory is therefore affine in the parameters
:math:`\\theta_d = [w_{d,1}, \\dots, w_{d,M}, g_d]`, so a Gaussian over :math:`\\theta` gives a
Gaussian over trajectories (like a ProMP) that starts exactly at the current position and
velocity (like a DMP), which makes replanning smooth.

References
----------
Li, G., Jin, Z., Volpp, M., Otto, F., Lioutikov, R., Neumann, G. (2023). ProDMP: A Unified
Perspective on Dynamic and Probabilistic Movement Primitives. IEEE RA-L 8(4), 2325-2332.
"""

from __future__ import annotations

from typing import Any, Self

import numpy as np
import numpy.typing as npt
from scipy.integrate import cumulative_simpson

from mp_gym._checks import check_array, check_int, check_positive, check_real, check_vector
from mp_gym.errors import NotImitatedError

from ._forcing_term import rbf_centers_and_widths
from ._persistence import Persistent, register_persistent
from ._promp_basis import (
    as_random_state,
    blockwise_variance,
    condition_blockwise,
    observation_cov,
    split_demos,
)
from ._rotations import minimum_jerk

__all__ = ["ProDMP"]

#: Phase at the end of the movement, z(tau) = 0.01 (as for the DMPs).
_GOAL_Z = 0.01
_OVERLAP = 0.8


@register_persistent
class ProDMP(Persistent):
    """Probabilistic DMP: Gaussian parameters, closed-form trajectories, smooth start.

    Parameters
    ----------
    n_dims : int
    execution_time : float, optional (default: 1.0)
        :math:`\\tau`.
    dt : float, optional (default: 0.01)
        Step of :meth:`open_loop`.
    n_weights_per_dim : int, optional (default: 10)
        M; each dimension has M + 1 parameters (the weights and the goal).
    alpha_y, beta_y : float, optional (default: 25.0, 6.25)
        Gains; ProDMP needs critical damping, ``beta_y == alpha_y / 4``.
    n_integration_steps : int, optional (default: 2000)
        Steps per :math:`\\tau` of the cumulative Simpson rule for :math:`p_1, p_2`
        (relative error ~1e-10 at the default).

    Attributes
    ----------
    weight_mean_ : ndarray, shape (n_dims * (M + 1),)
        Dimension-major ``[w_1..w_M, g]`` per dimension.
    weight_cov_ : ndarray, shape (n_dims * (M + 1), n_dims * (M + 1))
    start_y_, start_yd_ : ndarray, shape (n_dims,)
        Default start state (mean over the demonstrations' starts).
    """

    def __init__(self, n_dims: int, execution_time: float = 1.0, dt: float = 0.01,
                 n_weights_per_dim: int = 10, alpha_y: float = 25.0, beta_y: float = 6.25,
                 n_integration_steps: int = 2000) -> None:
        self.n_dims = check_int(n_dims, "n_dims", minimum=1)
        self.execution_time = check_positive(execution_time, "execution_time")
        self.dt = check_positive(dt, "dt")
        self.n_weights_per_dim = check_int(n_weights_per_dim, "n_weights_per_dim", minimum=2)
        self.alpha_y = check_positive(alpha_y, "alpha_y")
        self.beta_y = check_positive(beta_y, "beta_y")
        if not np.isclose(self.beta_y, self.alpha_y / 4.0, rtol=1e-12, atol=0.0):
            raise ValueError(f"ProDMP needs critical damping, `beta_y` == alpha_y / 4 = "
                             f"{self.alpha_y / 4.0}; got {self.beta_y}")
        self.n_integration_steps = check_int(n_integration_steps, "n_integration_steps",
                                             minimum=10)
        self.n_params_per_dim = self.n_weights_per_dim + 1
        self.n_weights = self.n_dims * self.n_params_per_dim
        self.alpha_z = -np.log(_GOAL_Z)

    # --- closed-form basis ---------------------------------------------------------------
    def _particular(self, T: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Position and velocity basis without the homogeneous part, shape (n, M + 1)."""
        tau = self.execution_time
        r = -self.alpha_y / (2.0 * tau)
        t_end = max(tau, float(T.max()))
        grid = np.union1d(np.linspace(0.0, t_end, int(np.ceil(self.n_integration_steps
                                                                  * t_end / tau)) + 1), T)
        z = np.exp(-self.alpha_z * grid / tau)
        centers, widths = rbf_centers_and_widths(self.n_weights_per_dim, self.alpha_z,
                                                 _OVERLAP)
        psi = np.exp(-widths * (z[:, None] - centers) ** 2)
        forcing = z[:, None] * psi / psi.sum(axis=1, keepdims=True) / tau**2
        growth = np.exp(-r * grid)[:, None]
        p1 = cumulative_simpson(grid[:, None] * growth * forcing, x=grid, axis=0, initial=0.0)
        p2 = cumulative_simpson(growth * forcing, x=grid, axis=0, initial=0.0)
        idx = np.searchsorted(grid, T)
        t = T[:, None]
        decay = np.exp(r * t)
        p1, p2 = p1[idx], p2[idx]
        pos = decay * (t * p2 - p1)
        # d/dt[y2 p2 - y1 p1] = y2' p2 - y1' p1 (the integrand terms cancel)
        vel = (1.0 + r * t) * decay * p2 - r * decay * p1
        ones = np.ones((len(T), 1))
        return np.hstack([pos, ones]), np.hstack([vel, 0.0 * ones])

    def _design(self, T: npt.ArrayLike, start_t: float) -> tuple[np.ndarray, ...]:
        """``y(t) = A(t) theta_d + B(t) [y_b, yd_b]`` and the same for velocities."""
        T = check_array(T, "T", (None,))
        if T.size == 0 or T.min() < 0.0:
            raise ValueError("`T` must be a non-empty array of times >= 0")
        start_t = check_real(start_t, "start_t")
        if start_t < 0.0:
            raise ValueError(f"`start_t` must be >= 0; got {start_t}")
        r = -self.alpha_y / (2.0 * self.execution_time)
        P, Pd = self._particular(np.append(T, start_t))
        t = T[:, None]
        hom = np.hstack([np.exp(r * t), t * np.exp(r * t)])
        hom_d = np.hstack([r * np.exp(r * t), (1.0 + r * t) * np.exp(r * t)])
        e_b = np.exp(r * start_t)
        at_start = np.array([[e_b, start_t * e_b], [r * e_b, (1.0 + r * start_t) * e_b]])
        B_inv = np.linalg.inv(at_start)  # 2x2 with determinant exp(2 r t_b) > 0
        boundary = np.vstack([P[-1], Pd[-1]])  # particular solution at t_b, (2, M + 1)
        A = P[:-1] - hom @ B_inv @ boundary
        Ad = Pd[:-1] - hom_d @ B_inv @ boundary
        return A, Ad, hom @ B_inv, hom_d @ B_inv

    def _theta(self, weights: np.ndarray) -> np.ndarray:
        return weights.reshape((*weights.shape[:-1], self.n_dims, self.n_params_per_dim))

    def _start(self, start_y: Any, start_yd: Any) -> tuple[np.ndarray, np.ndarray]:
        if start_y is None:
            self._require()
            start_y = self.start_y_
        if start_yd is None:
            start_yd = self.start_yd_ if hasattr(self, "start_yd_") else np.zeros(self.n_dims)
        return (check_vector(start_y, "start_y", self.n_dims),
                check_vector(start_yd, "start_yd", self.n_dims))

    def trajectory_from_weights(
        self, T: npt.ArrayLike, weights: npt.ArrayLike, start_y: npt.ArrayLike | None = None,
        start_yd: npt.ArrayLike | None = None, start_t: float = 0.0,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Positions and velocities, each (n_steps, n_dims), for parameters ``weights``.

        The trajectory passes through ``start_y`` with velocity ``start_yd`` at ``start_t``.
        """
        A, Ad, B, Bd = self._design(T, start_t)
        y_b, yd_b = self._start(start_y, start_yd)
        theta = self._theta(check_vector(weights, "weights", self.n_weights))
        boundary = np.vstack([y_b, yd_b])
        return A @ theta.T + B @ boundary, Ad @ theta.T + Bd @ boundary

    # --- learning ------------------------------------------------------------------------
    def imitate(self, Ts: npt.ArrayLike, Ys: npt.ArrayLike,
                regularization_coefficient: float = 1e-10, cov_regularization: float = 1e-10,
                ) -> Self:
        """Fit parameters to each demonstration and a Gaussian over them.

        Each demonstration is fitted by ridge regression of the affine closed form, started
        from its own first position and velocity (second-order finite difference). The
        Gaussian is the sample mean and covariance of the fits plus
        ``cov_regularization * I`` (documented regularisation: one demonstration or identical
        ones give a tiny, not singular, covariance).

        Parameters
        ----------
        Ts : array-like, shape (n_demos, n_steps) or (n_steps,)
            Times in seconds, starting at 0.
        Ys : array-like, shape (n_demos, n_steps, n_dims) or list of (n_steps_k, n_dims)
        regularization_coefficient : float, optional (default: 1e-10)
        cov_regularization : float, optional (default: 1e-10)

        Returns
        -------
        self : ProDMP
        """
        lam = check_positive(regularization_coefficient, "regularization_coefficient",
                             allow_zero=True)
        reg = check_positive(cov_regularization, "cov_regularization", allow_zero=True)
        times, demos = split_demos(Ts, Ys, self.n_dims)
        thetas, starts, start_vels = [], [], []
        for T, Y in zip(times, demos, strict=True):
            theta, yd_0 = self._fit_single(Y, T, lam)
            thetas.append(theta)
            starts.append(Y[0])
            start_vels.append(yd_0)
        W = np.array(thetas)
        mean = W.mean(axis=0)
        cov = (W - mean).T @ (W - mean) / len(W) + reg * np.eye(self.n_weights)
        self.from_weight_distribution(mean, cov)
        self.start_y_ = np.mean(starts, axis=0)
        self.start_yd_ = np.mean(start_vels, axis=0)
        return self

    def _fit_single(self, Y: np.ndarray, T: np.ndarray | None = None,
                    lam: float = 1e-10) -> tuple[np.ndarray, np.ndarray]:
        """Ridge fit of one demonstration; returns (theta, start velocity)."""
        T = np.linspace(0.0, self.execution_time, len(Y)) if T is None else T
        if len(T) < 3:
            raise ValueError("every demonstration needs at least 3 steps")
        Yd = np.gradient(Y, T, axis=0, edge_order=2)
        A, _, B, _ = self._design(T, float(T[0]))
        rhs = Y - B @ np.vstack([Y[0], Yd[0]])
        gram = A.T @ A + lam * np.eye(self.n_params_per_dim)
        return np.linalg.lstsq(gram, A.T @ rhs, rcond=None)[0].T.ravel(), Yd[0]

    def from_weight_distribution(self, mean: npt.ArrayLike, cov: npt.ArrayLike) -> Self:
        """Set the Gaussian over the parameters (copies; ``cov`` is symmetrised)."""
        n = self.n_weights
        self.weight_mean_ = check_vector(mean, "mean", n, hint="(n_dims * (M + 1))")
        cov = check_array(cov, "cov", (n, n))
        self.weight_cov_ = 0.5 * (cov + cov.T)
        if not hasattr(self, "start_y_"):
            self.start_y_ = np.zeros(self.n_dims)
            self.start_yd_ = np.zeros(self.n_dims)
        return self

    def _require(self) -> None:
        if not hasattr(self, "weight_mean_"):
            raise NotImitatedError("This ProDMP has no parameter distribution: call "
                                   "`imitate` or `from_weight_distribution` first")

    # --- distribution of trajectories ----------------------------------------------------
    def mean_trajectory(self, T: npt.ArrayLike, start_y: npt.ArrayLike | None = None,
                        start_yd: npt.ArrayLike | None = None,
                        start_t: float = 0.0) -> np.ndarray:
        """Mean positions, shape (n_steps, n_dims), starting from the given state."""
        self._require()
        return self.trajectory_from_weights(T, self.weight_mean_, start_y, start_yd,
                                            start_t)[0]

    def var_trajectory(self, T: npt.ArrayLike, start_t: float = 0.0) -> np.ndarray:
        """Variance of positions, shape (n_steps, n_dims) (the start state is given)."""
        self._require()
        return blockwise_variance(self._design(T, start_t)[0], self.weight_cov_, self.n_dims)

    def sample_trajectories(self, T: npt.ArrayLike, n_samples: int, random_state: Any,
                            start_y: npt.ArrayLike | None = None,
                            start_yd: npt.ArrayLike | None = None,
                            start_t: float = 0.0) -> np.ndarray:
        """Sampled positions, shape (n_samples, n_steps, n_dims)."""
        self._require()
        n_samples = check_int(n_samples, "n_samples", minimum=0)
        A, _, B, _ = self._design(T, start_t)
        y_b, yd_b = self._start(start_y, start_yd)
        rng = as_random_state(random_state)
        thetas = self._theta(rng.multivariate_normal(self.weight_mean_, self.weight_cov_,
                                                     n_samples))
        return np.einsum("ti,sdi->std", A, thetas) + (B @ np.vstack([y_b, yd_b]))[None]

    def condition_position(
        self, y_mean: npt.ArrayLike, y_cov: npt.ArrayLike | None = None, t: float = 0.0,
        start_y: npt.ArrayLike | None = None, start_yd: npt.ArrayLike | None = None,
        start_t: float = 0.0,
    ) -> ProDMP:
        """Condition the parameters on passing ``y_mean`` at time ``t`` (a via-point).

        The position at ``t`` is :math:`y_d(t) = a(t)^\\top \\theta_d + b(t)^\\top
        [y_b, \\dot y_b]_d` for the given start state, so the ProMP update (Paraschos 2013,
        eqs. 5-6) applies with :math:`a(t)` as the basis and the start term removed from the
        observation.

        Parameters
        ----------
        y_mean : array-like, shape (n_dims,)
        y_cov : array-like, shape (n_dims, n_dims), scalar or None (zero)
        t : float
            Time of the via-point in seconds.
        start_y, start_yd, start_t
            Start state the trajectories will use (defaults: the learned start at 0).

        Returns
        -------
        conditional : ProDMP
            A new ProDMP with the same start; ``self`` is unchanged.
        """
        self._require()
        y = check_vector(y_mean, "y_mean", self.n_dims)
        cov_y = observation_cov(y_cov, self.n_dims)
        A, _, B, _ = self._design(np.array([check_real(t, "t")]), start_t)
        y_b, yd_b = self._start(start_y, start_yd)
        offset = B[0] @ np.vstack([y_b, yd_b])
        new = ProDMP(**self._constructor_args())
        new.start_y_, new.start_yd_ = y_b.copy(), yd_b.copy()
        new.weight_mean_, new.weight_cov_ = condition_blockwise(
            self.weight_mean_, self.weight_cov_, A[0], self.n_dims, y - offset, cov_y)
        return new

    # --- DMP-like access (used by the state-space propagation) ---------------------------
    def get_weights(self) -> np.ndarray:
        """Mean parameters (a copy), shape (n_weights,)."""
        self._require()
        return self.weight_mean_.copy()

    def set_weights(self, weights: npt.ArrayLike) -> Self:
        """Set the mean parameters (the covariance is kept, or 0 if there is none).

        Returns
        -------
        self
            As in the DMP family.
        """
        w = check_vector(weights, "weights", self.n_weights)
        cov = self.weight_cov_ if hasattr(self, "weight_cov_") else np.zeros((len(w), len(w)))
        self.from_weight_distribution(w, cov)
        return self

    def open_loop(self) -> tuple[np.ndarray, np.ndarray]:
        """Mean trajectory from the default start on ``arange(0, tau + dt/2, dt)``."""
        T = np.arange(0.0, self.execution_time + 0.5 * self.dt, self.dt)
        return T, self.mean_trajectory(T)

    # --- persistence ---------------------------------------------------------------------
    def _constructor_args(self) -> dict[str, Any]:
        return {"n_dims": self.n_dims, "execution_time": self.execution_time, "dt": self.dt,
                "n_weights_per_dim": self.n_weights_per_dim, "alpha_y": self.alpha_y,
                "beta_y": self.beta_y, "n_integration_steps": self.n_integration_steps}

    def _state(self) -> dict[str, Any]:
        if not hasattr(self, "weight_mean_"):
            return {}
        return {"weight_mean_": self.weight_mean_, "weight_cov_": self.weight_cov_,
                "start_y_": self.start_y_, "start_yd_": self.start_yd_}

    def _restore_state(self, state: dict[str, Any]) -> None:
        if not state:
            return
        self.start_y_ = check_vector(state["start_y_"], "start_y_", self.n_dims)
        self.start_yd_ = check_vector(state["start_yd_"], "start_yd_", self.n_dims)
        self.from_weight_distribution(state["weight_mean_"], state["weight_cov_"])

    def _rollout(self) -> np.ndarray:
        return self.open_loop()[1]

    @classmethod
    def _example(cls, rng: np.random.Generator) -> ProDMP:
        T = np.linspace(0.0, 1.0, 51)
        shape = minimum_jerk(T / T[-1])[0]
        Ys = shape[None, :, None] * rng.uniform(0.5, 1.0, (4, 1, 2))
        return cls(2, n_weights_per_dim=5, n_integration_steps=200).imitate(T, Ys)
