"""Probabilistic movement primitives (ProMP), via-points and blending.

A ProMP (Paraschos et al. 2013) is a Gaussian distribution over the weights of a normalised
radial basis function model. Positions are linear in the weights,

.. math::

    y_d(s) = \\tilde\\phi(s)^\\top w_d, \\qquad w \\sim \\mathcal{N}(\\mu_w, \\Sigma_w),

with the phase :math:`s = t / \\max(T)` in :math:`[0, 1]`. The weight vector is ordered
dimension-major: ``w[d * M + i]`` is weight ``i`` of dimension ``d``.

References
----------
Paraschos, A., Daniel, C., Peters, J., Neumann, G. (2013). Probabilistic movement primitives.
NeurIPS 26.
Lazaric, A., Ghavamzadeh, M. (2010). Bayesian multi-task reinforcement learning. ICML.
"""

from __future__ import annotations

from typing import Any, Self

import numpy as np
import numpy.typing as npt

from mp_gym._checks import check_array, check_int, check_positive, check_real, check_vector
from mp_gym.errors import NotImitatedError

from ._persistence import Persistent, register_persistent
from ._promp_basis import (
    as_random_state,
    blockwise_variance,
    condition_blockwise,
    observation_cov,
    phase_of,
    rbf_basis,
    rbf_point,
    split_demos,
)
from ._promp_em import em_weight_distribution

__all__ = ["ProMP"]
@register_persistent
class ProMP(Persistent):
    """Probabilistic movement primitive (Paraschos et al. 2013).

    Parameters
    ----------
    n_dims : int
        Number of state dimensions D.
    n_weights_per_dim : int, optional (default: 10)
        Number of basis functions M per dimension.

    Attributes
    ----------
    weight_mean_ : ndarray, shape (D * M,)
        Mean of the weight distribution (also available as ``weight_mean``).
    weight_cov_ : ndarray, shape (D * M, D * M)
        Covariance of the weight distribution (also ``weight_cov``).
    variance_ : float
        Observation noise variance estimated by :meth:`imitate`.
    n_iter_ : int
        EM iterations used by the last :meth:`imitate`.

    Notes
    -----
    Every method that takes times normalises them by their maximum, so a ProMP has no absolute
    duration. Velocities are derivatives with respect to real time, :math:`\\dot y = dy/ds /
    \\max(T)` (movement_primitives 0.9.1 returns :math:`dy/ds`; both agree when
    ``max(T) == 1``). Using the distribution before :meth:`imitate` or
    :meth:`from_weight_distribution` raises :class:`~mp_gym.errors.NotImitatedError`.

    Differences from movement_primitives 0.9.1 (deliberate):

    - velocities are :math:`d/dt`, not :math:`d/ds` (equal when ``max(T) == 1``);
    - the distribution must be learned or set before use (``NotImitatedError``), instead of
      defaulting to zero mean and identity covariance; :meth:`imitate` returns ``self`` and
      always starts EM from that default;
    - time arrays are never modified (the old library normalised them in place) and integer
      times work; :meth:`from_weight_distribution` stores copies;
    - a scalar ``y_cov`` in :meth:`condition_position` means ``y_cov * I`` (the old library
      added it to every entry), and (n_points, D) in :func:`via_points` means diagonal
      variances (the old library broadcast each row over the matrix);
    - Cholesky factorisations replace ``inv``/``pinv`` (same results to round-off); a
      singular innovation covariance (conditioning twice at one phase) falls back to least
      squares instead of failing, and EM keeps the noise variance above the smallest
      positive float so degenerate demonstrations give finite results;
    - ``random_state`` may also be a ``numpy.random.Generator`` or an int seed.

    Examples
    --------
    >>> import numpy as np
    >>> from mp_gym.policies import ProMP
    >>> T = np.linspace(0.0, 1.0, 51)
    >>> Ys = np.stack([np.sin(np.pi * T)[:, None] * a for a in (0.9, 1.0, 1.1)])
    >>> promp = ProMP(n_dims=1, n_weights_per_dim=8).imitate(T, Ys)
    >>> promp.mean_trajectory(T).shape
    (51, 1)
    """

    def __init__(self, n_dims: int, n_weights_per_dim: int = 10) -> None:
        self.n_dims = check_int(n_dims, "n_dims", minimum=1)
        self.n_weights_per_dim = check_int(n_weights_per_dim, "n_weights_per_dim", minimum=1)
        self.n_weights = self.n_dims * self.n_weights_per_dim

    @property
    def centers(self) -> np.ndarray:
        """Centres of the basis functions in phase, shape (M,)."""
        return np.linspace(0.0, 1.0, self.n_weights_per_dim)

    # --- learned state -------------------------------------------------------------------
    def _require(self) -> None:
        if not hasattr(self, "weight_mean_"):
            raise NotImitatedError(
                "This ProMP has no weight distribution yet: call `imitate(Ts, Ys)` or "
                "`from_weight_distribution(mean, cov)` first"
            )

    @property
    def weight_mean(self) -> np.ndarray:
        """Mean of the weight distribution, shape (D * M,) (alias of ``weight_mean_``)."""
        self._require()
        return self.weight_mean_

    @weight_mean.setter
    def weight_mean(self, mean: npt.ArrayLike) -> None:
        cov = self.weight_cov_ if hasattr(self, "weight_cov_") else np.eye(self.n_weights)
        self.from_weight_distribution(mean, cov)

    @property
    def weight_cov(self) -> np.ndarray:
        """Covariance of the weight distribution, shape (D * M, D * M)."""
        self._require()
        return self.weight_cov_

    @weight_cov.setter
    def weight_cov(self, cov: npt.ArrayLike) -> None:
        mean = self.weight_mean_ if hasattr(self, "weight_mean_") else np.zeros(self.n_weights)
        self.from_weight_distribution(mean, cov)

    def from_weight_distribution(self, mean: npt.ArrayLike, cov: npt.ArrayLike) -> Self:
        """Set the weight distribution :math:`\\mathcal{N}(\\mu_w, \\Sigma_w)`.

        Parameters
        ----------
        mean : array-like, shape (D * M,)
        cov : array-like, shape (D * M, D * M)
            Symmetric positive semi-definite (it is symmetrised; copies are stored).

        Returns
        -------
        self : ProMP
        """
        n = self.n_weights
        self.weight_mean_ = check_vector(mean, "mean", n, hint="(n_dims * n_weights_per_dim)")
        cov = check_array(cov, "cov", (n, n))
        self.weight_cov_ = 0.5 * (cov + cov.T)
        return self

    # --- basis ---------------------------------------------------------------------------
    def _basis(self, T: npt.ArrayLike) -> tuple[np.ndarray, np.ndarray, float]:
        T = check_array(T, "T", (None,))
        s = phase_of(T)
        phi, dphi = rbf_basis(s, self.n_weights_per_dim)
        return phi, dphi, float(T.max())

    def _weights_matrix(self, w: np.ndarray) -> np.ndarray:
        """(..., D * M) -> (..., M, D) so that ``Phi @ W`` gives positions."""
        shape = (*w.shape[:-1], self.n_dims, self.n_weights_per_dim)
        return np.swapaxes(w.reshape(shape), -1, -2)

    # --- single trajectories -------------------------------------------------------------
    def weights(self, T: npt.ArrayLike, Y: npt.ArrayLike, lmbda: float = 1e-12) -> np.ndarray:
        """Weights of one trajectory by ridge regression.

        .. math:: w_d = (\\Phi^\\top \\Phi + \\lambda I)^{+} \\Phi^\\top y_d

        Parameters
        ----------
        T : array-like, shape (n_steps,)
        Y : array-like, shape (n_steps, D)
        lmbda : float, optional (default: 1e-12)
            Ridge coefficient (>= 0).

        Returns
        -------
        weights : ndarray, shape (D * M,)
        """
        phi, _, _ = self._basis(T)
        Y = check_array(Y, "Y", (phi.shape[0], self.n_dims), hint="(n_steps, n_dims)")
        lmbda = check_real(lmbda, "lmbda")
        gram = phi.T @ phi + lmbda * np.eye(self.n_weights_per_dim)
        W = np.linalg.pinv(gram, hermitian=True) @ (phi.T @ Y)
        return W.T.ravel()

    def trajectory_from_weights(self, T: npt.ArrayLike, weights: npt.ArrayLike) -> np.ndarray:
        """Positions of the weights ``weights``, shape (n_steps, D)."""
        phi, _, _ = self._basis(T)
        w = check_vector(weights, "weights", self.n_weights)
        return phi @ self._weights_matrix(w)

    # --- distribution of positions and velocities ----------------------------------------
    def mean_trajectory(self, T: npt.ArrayLike) -> np.ndarray:
        """Mean positions, shape (n_steps, D)."""
        self._require()
        phi, _, _ = self._basis(T)
        return phi @ self._weights_matrix(self.weight_mean_)

    def mean_velocities(self, T: npt.ArrayLike) -> np.ndarray:
        """Mean velocities (with respect to time), shape (n_steps, D)."""
        self._require()
        _, dphi, t_max = self._basis(T)
        return dphi @ self._weights_matrix(self.weight_mean_) / t_max

    def _cov(self, basis: np.ndarray) -> np.ndarray:
        D, M, n = self.n_dims, self.n_weights_per_dim, basis.shape[0]
        blocks = self.weight_cov_.reshape(D, M, D, M).transpose(0, 2, 1, 3)
        cov = basis @ blocks @ basis.T  # (D, D, n, n)
        return cov.transpose(0, 2, 1, 3).reshape(D * n, D * n)

    def _var(self, basis: np.ndarray) -> np.ndarray:
        return blockwise_variance(basis, self.weight_cov_, self.n_dims)

    def cov_trajectory(self, T: npt.ArrayLike) -> np.ndarray:
        """Covariance of positions, shape (D * n_steps, D * n_steps), dimension-major."""
        self._require()
        return self._cov(self._basis(T)[0])

    def var_trajectory(self, T: npt.ArrayLike) -> np.ndarray:
        """Variance of positions, shape (n_steps, D) (clipped at 0)."""
        self._require()
        return self._var(self._basis(T)[0])

    def cov_velocities(self, T: npt.ArrayLike) -> np.ndarray:
        """Covariance of velocities, shape (D * n_steps, D * n_steps), dimension-major."""
        self._require()
        _, dphi, t_max = self._basis(T)
        return self._cov(dphi / t_max)

    def var_velocities(self, T: npt.ArrayLike) -> np.ndarray:
        """Variance of velocities, shape (n_steps, D) (clipped at 0)."""
        self._require()
        _, dphi, t_max = self._basis(T)
        return self._var(dphi / t_max)

    def sample_trajectories(
        self, T: npt.ArrayLike, n_samples: int, random_state: Any
    ) -> np.ndarray:
        """Sample trajectories from the weight distribution.

        Parameters
        ----------
        T : array-like, shape (n_steps,)
        n_samples : int
        random_state : numpy.random.Generator, numpy.random.RandomState or int
            Explicit source of randomness (an int seeds ``np.random.default_rng``). A
            ``RandomState`` draws exactly the samples movement_primitives 0.9.1 draws.

        Returns
        -------
        samples : ndarray, shape (n_samples, n_steps, D)
        """
        self._require()
        n_samples = check_int(n_samples, "n_samples", minimum=0)
        phi, _, _ = self._basis(T)
        rng = as_random_state(random_state)
        w = rng.multivariate_normal(self.weight_mean_, self.weight_cov_, n_samples)
        return phi @ self._weights_matrix(w)

    # --- learning ------------------------------------------------------------------------
    def imitate(
        self,
        Ts: npt.ArrayLike,
        Ys: npt.ArrayLike,
        n_iter: int = 1000,
        min_delta: float = 1e-5,
        verbose: int = 0,
    ) -> Self:
        """Learn the weight distribution from demonstrations by EM.

        Hierarchical Bayesian model of Lazaric and Ghavamzadeh (2010, Sec. 3.2) with
        :math:`P = I` and an uninformative prior, as in movement_primitives 0.9.1: the E-step
        gives each demonstration's weight posterior

        .. math::

            C_k = (\\Psi H^\\top H \\Psi^\\top / \\sigma^2 + \\Sigma_w^{-1})^{-1}, \\quad
            m_k = C_k (\\Psi H^\\top H y_k / \\sigma^2 + \\Sigma_w^{-1} \\mu_w),

        the M-step sets :math:`\\mu_w, \\Sigma_w` to the moments of the posteriors. Demos that
        share a time grid share :math:`C_k` (one factorisation per grid per iteration).

        Parameters
        ----------
        Ts : array-like, shape (n_demos, n_steps) or (n_steps,)
            Times of each demonstration, or one grid shared by all.
        Ys : array-like, shape (n_demos, n_steps, D), or a list of (n_steps_k, D) arrays
        n_iter : int, optional (default: 1000)
            Maximum number of EM iterations.
        min_delta : float, optional (default: 1e-5)
            Stop when the mean moves less than this (Euclidean norm).
        verbose : int, optional (default: 0)
            Print the change of the mean per iteration.

        Returns
        -------
        self : ProMP
        """
        n_iter = check_int(n_iter, "n_iter", minimum=1)
        min_delta = check_real(min_delta, "min_delta")
        times, demos = split_demos(Ts, Ys, self.n_dims)
        for k, T in enumerate(times):
            if np.any(np.diff(np.asarray(T, dtype=np.float64)) <= 0.0):
                raise ValueError(f"`Ts[{k}]` must be strictly increasing (as for DMP.imitate)")
        phases = [phase_of(T, f"Ts[{k}]") for k, T in enumerate(times)]
        grids: dict[bytes, tuple[np.ndarray, list[np.ndarray]]] = {}
        for s, Y in zip(phases, demos, strict=True):
            grids.setdefault(s.tobytes(), (s, []))[1].append(Y)
        groups = [
            (rbf_basis(s, self.n_weights_per_dim)[0], np.stack(Ys_g))
            for s, Ys_g in grids.values()
        ]
        result = em_weight_distribution(groups, n_iter, min_delta, verbose)
        self.weight_mean_, self.weight_cov_, self.variance_, self.n_iter_ = result
        return self

    # --- conditioning --------------------------------------------------------------------
    def condition_position(
        self,
        y_mean: npt.ArrayLike,
        y_cov: npt.ArrayLike | None = None,
        t: float = 0,
        t_max: float = 1.0,
    ) -> ProMP:
        """Condition on observing position ``y_mean`` at time ``t`` (Paraschos 2013, eqs. 5-6).

        .. math::

            K = \\Sigma_w \\Psi_t (\\Sigma_y + \\Psi_t^\\top \\Sigma_w \\Psi_t)^{-1}, \\quad
            \\mu_w' = \\mu_w + K (y - \\Psi_t^\\top \\mu_w), \\quad
            \\Sigma_w' = \\Sigma_w - K \\Psi_t^\\top \\Sigma_w

        Parameters
        ----------
        y_mean : array-like, shape (D,)
        y_cov : array-like, shape (D, D) or (D,), scalar or None, optional (default: None = 0)
            Observation covariance; a scalar means ``y_cov * I`` (movement_primitives adds a
            scalar to every entry), a vector holds one variance per dimension (its diagonal).
            Zero reproduces ``y_mean`` exactly with zero variance.
        t : float, optional (default: 0)
        t_max : float, optional (default: 1)
            The phase is ``t / t_max``.

        Returns
        -------
        conditional_promp : ProMP
            A new ProMP; ``self`` is unchanged.
        """
        self._require()
        D, M = self.n_dims, self.n_weights_per_dim
        y = check_vector(y_mean, "y_mean", D)
        cov_y = observation_cov(y_cov, D)
        s = check_real(t, "t") / check_positive(t_max, "t_max")
        new = ProMP(D, M)
        new.weight_mean_, new.weight_cov_ = condition_blockwise(
            self.weight_mean_, self.weight_cov_, rbf_point(s, M), D, y, cov_y)
        return new

    # --- persistence ---------------------------------------------------------------------
    def _constructor_args(self) -> dict[str, Any]:
        return {"n_dims": self.n_dims, "n_weights_per_dim": self.n_weights_per_dim}

    def _state(self) -> dict[str, Any]:
        if not hasattr(self, "weight_mean_"):
            return {}
        return {"weight_mean_": self.weight_mean_, "weight_cov_": self.weight_cov_}

    def _restore_state(self, state: dict[str, Any]) -> None:
        if state:
            self.from_weight_distribution(state["weight_mean_"], state["weight_cov_"])

    def _rollout(self) -> np.ndarray:
        return self.mean_trajectory(np.linspace(0.0, 1.0, 11))

    @classmethod
    def _example(cls, rng: np.random.Generator) -> ProMP:
        T = np.linspace(0.0, 1.0, 21)
        Ys = np.sin(np.pi * T)[None, :, None] * rng.uniform(0.5, 1.5, (5, 1, 2))
        return cls(n_dims=2, n_weights_per_dim=4).imitate(T, Ys, n_iter=20)


