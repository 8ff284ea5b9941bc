"""Propagate a weight distribution through a primitive's open loop to a state distribution.

A tool for data analysis: given :math:`w \\sim \\mathcal{N}(\\mu, \\Sigma)` over the weights of a
DMP (or any object with ``get_weights()``, ``set_weights(w)`` and ``open_loop() -> (T, Y)``),
estimate the mean and covariance of the positions at every step with the unscented transform
(Julier and Uhlmann 1997; Wan and van der Merwe 2000):

.. math::

    \\mathcal{X}_0 = \\mu,\\quad
    \\mathcal{X}_{\\pm i} = \\mu \\pm \\left(\\sqrt{(n + \\lambda)\\Sigma}\\right)_i,\\quad
    \\lambda = \\alpha^2 (n + \\kappa) - n,

    \\bar y_t = \\sum_j W^m_j\\, y_t(\\mathcal{X}_j),\\quad
    P_t = \\sum_j W^c_j\\, (y_t(\\mathcal{X}_j) - \\bar y_t)
          (y_t(\\mathcal{X}_j) - \\bar y_t)^\\top.

The rollouts with fixed start and goal are affine in the weights for the DMPs of this library,
so the result is then exact (2n + 1 rollouts instead of sampling).
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np
import numpy.typing as npt

from mp_gym._checks import check_array, check_positive, check_real

__all__ = ["StateDistribution", "propagate_weight_distribution"]


class StateDistribution(NamedTuple):
    """Per-step Gaussian of the positions of a rollout."""

    T: np.ndarray
    """Times, shape (n_steps,)."""
    mean: np.ndarray
    """Mean positions, shape (n_steps, n_dims)."""
    cov: np.ndarray
    """Covariance per step, shape (n_steps, n_dims, n_dims)."""

    @property
    def std(self) -> np.ndarray:
        """Standard deviation per step and dimension, shape (n_steps, n_dims)."""
        return np.sqrt(np.maximum(np.diagonal(self.cov, axis1=1, axis2=2), 0.0))


def _matrix_sqrt(cov: np.ndarray) -> np.ndarray:
    """Lower factor ``L`` with ``L L^T = cov`` (Cholesky, or eigen-decomposition if singular)."""
    try:
        return np.linalg.cholesky(cov)
    except np.linalg.LinAlgError:
        eigval, eigvec = np.linalg.eigh(cov)
        if eigval.min() < -1e-10 * max(1.0, eigval.max()):
            raise ValueError("`weight_cov` must be positive semi-definite; smallest eigenvalue "
                             f"{eigval.min():.3g}") from None
        return eigvec * np.sqrt(np.maximum(eigval, 0.0))


def propagate_weight_distribution(
    primitive: Any,
    weight_mean: npt.ArrayLike,
    weight_cov: npt.ArrayLike,
    alpha: float = 1.0,
    beta: float = 0.0,
    kappa: float = 0.0,
) -> StateDistribution:
    """Unscented transform of a weight distribution through ``primitive.open_loop()``.

    Parameters
    ----------
    primitive : object
        Provides ``get_weights()``, ``set_weights(w)`` and ``open_loop() -> (T, Y)`` with
        ``Y`` of shape (n_steps, n_dims) (e.g. :class:`~mp_gym.policies.DMP` after
        ``configure``). Its weights are restored afterwards.
    weight_mean : array-like, shape (n_weights,)
    weight_cov : array-like, shape (n_weights, n_weights)
        Symmetric positive semi-definite.
    alpha, beta, kappa : float, optional (default: 1, 0, 0)
        Spread and weighting of the sigma points; the defaults give the symmetric set
        :math:`\\mu \\pm \\sqrt{n \\Sigma}_i` with equal weights :math:`1/(2n)` (no negative
        weights).

    Returns
    -------
    distribution : StateDistribution
        ``T``, ``mean`` (n_steps, n_dims) and ``cov`` (n_steps, n_dims, n_dims).
    """
    original = np.array(primitive.get_weights(), dtype=float)
    n = original.shape[0]
    mean = check_array(weight_mean, "weight_mean", (n,))
    cov = check_array(weight_cov, "weight_cov", (n, n))
    alpha = check_positive(alpha, "alpha")
    beta = check_real(beta, "beta")
    kappa = check_real(kappa, "kappa")
    lam = alpha**2 * (n + kappa) - n
    if n + lam <= 0.0:
        raise ValueError(f"`alpha` and `kappa` must give n + lambda > 0; got {n + lam}")
    root = _matrix_sqrt(0.5 * (cov + cov.T) * (n + lam))
    points = np.vstack([mean, mean + root.T, mean - root.T])
    w_m = np.full(2 * n + 1, 0.5 / (n + lam))
    w_m[0] = lam / (n + lam)
    w_c = w_m.copy()
    w_c[0] += 1.0 - alpha**2 + beta
    rollouts = []
    try:
        for point in points:
            primitive.set_weights(point)
            T, Y = primitive.open_loop()
            rollouts.append(np.asarray(Y, dtype=float))
    finally:
        primitive.set_weights(original)
    Ys = np.stack(rollouts)  # (2n + 1, n_steps, n_dims)
    y_mean = np.einsum("j,jtd->td", w_m, Ys)
    diff = Ys - y_mean
    y_cov = np.einsum("j,jtd,jte->tde", w_c, diff, diff)
    return StateDistribution(np.asarray(T, dtype=float), y_mean, y_cov)
