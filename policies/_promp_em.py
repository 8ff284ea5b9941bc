"""Vectorised EM for the ProMP weight distribution (Lazaric and Ghavamzadeh 2010, Sec. 3.2).

Demonstrations that share a time grid share the design matrix, so their weight posteriors share
one covariance: each EM iteration costs one Cholesky factorisation of the prior and one per
distinct grid, and the posterior means of all demonstrations come from one matrix product.
The update rules (including the noise-variance normaliser) follow movement_primitives 0.9.1 so
that both libraries converge to the same distribution.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg

__all__ = ["em_weight_distribution", "spd_inverse"]

#: Autoregressive coefficient of the difference operator H (as in movement_primitives).
_GAMMA = 0.7


def spd_inverse(A: np.ndarray) -> np.ndarray:
    """Inverse of a symmetric positive semi-definite matrix.

    Cholesky when the matrix is positive definite; otherwise the eigen-decomposition
    pseudo-inverse (the documented regularisation for singular covariances: directions with
    eigenvalues below ``1e-15 * max`` are dropped, as ``numpy.linalg.pinv`` does).
    """
    try:
        c = scipy.linalg.cho_factor(A, lower=True, check_finite=False)
        inv = scipy.linalg.cho_solve(c, np.eye(A.shape[0]), check_finite=False)
    except np.linalg.LinAlgError:
        inv = np.linalg.pinv(A, hermitian=True)
    return 0.5 * (inv + inv.T)


def _difference_operator(n_steps: int) -> np.ndarray:
    H = np.eye(n_steps)
    H[np.arange(n_steps - 1), np.arange(1, n_steps)] = -_GAMMA
    return H


def em_weight_distribution(
    groups: list[tuple[np.ndarray, np.ndarray]],
    n_iter: int,
    min_delta: float,
    verbose: int = 0,
) -> tuple[np.ndarray, np.ndarray, float, int]:
    """Fit :math:`\\mathcal{N}(\\mu_w, \\Sigma_w)` to demonstrations grouped by time grid.

    Parameters
    ----------
    groups : list of (Phi, Ys)
        ``Phi`` of shape (n_steps, M) is the basis on the grid, ``Ys`` of shape
        (n_demos_g, n_steps, D) the demonstrations on it.
    n_iter, min_delta, verbose
        See :meth:`ProMP.imitate`.

    Returns
    -------
    mean : ndarray, shape (D * M,)
    cov : ndarray, shape (D * M, D * M)
    variance : float
    n_iter : int
        Iterations run.
    """
    M = groups[0][0].shape[1]
    D = groups[0][1].shape[2]
    N = D * M
    # Constant terms per grid: A = Psi H^T H Psi^T (block diagonal), b_k = Psi H^T H y_k
    prepared = []
    rr_total = 0.0
    n_samples = 0
    n_demos = 0
    for phi, Ys in groups:
        H = _difference_operator(phi.shape[0])
        G = phi.T @ H.T  # (M, n_steps)
        R = np.einsum("ij,kjd->kid", H, Ys)  # H y per demo and dimension
        rr_total += float(np.sum(R**2))
        b = np.einsum("mj,kjd->kdm", G, R).reshape(len(Ys), N)
        A = scipy.linalg.block_diag(*([G @ G.T] * D))
        prepared.append((A, b))
        n_samples += Ys.shape[0] * Ys.shape[1]
        n_demos += Ys.shape[0]

    mean = np.zeros(N)
    cov = np.eye(N)
    variance = 1.0
    it = 0
    for it in range(1, n_iter + 1):
        mean_old = mean
        prior_prec = spd_inverse(cov)
        prior_term = prior_prec @ mean
        means = []
        post_covs = []
        for A, b in prepared:
            post_cov = spd_inverse(A / variance + prior_prec)
            means.append((b / variance + prior_term) @ post_cov)
            post_covs.append(post_cov)
        all_means = np.concatenate(means)
        mean = all_means.mean(axis=0)
        centered = all_means - mean
        scatter = centered.T @ centered
        for (_, b), C in zip(prepared, post_covs, strict=True):
            scatter += len(b) * C
        cov = scatter / n_demos
        cov = 0.5 * (cov + cov.T)
        # Expected squared residual: sum_k tr(A C) + |R_k|^2 - 2 b_k.m_k + m_k^T A m_k
        residual = rr_total
        for (A, b), m, C in zip(prepared, means, post_covs, strict=True):
            residual += len(b) * float(np.sum(A * C))
            residual -= 2.0 * float(np.sum(b * m))
            residual += float(np.einsum("ki,ij,kj->", m, A, m))
        variance = residual / (np.linalg.norm(all_means) * n_demos * D * n_samples + 2.0)
        # Degenerate demonstrations (identical or noise-free) can drive the noise variance to
        # zero: keep it positive so the next E-step stays finite.
        variance = max(variance, np.finfo(float).tiny)
        delta = float(np.linalg.norm(mean - mean_old))
        if verbose:
            print(f"Iteration {it:04d}: delta = {delta:g}")
        if delta < min_delta:
            break
    if not (np.all(np.isfinite(mean)) and np.all(np.isfinite(cov))):
        raise ValueError("EM produced non-finite values: the demonstrations are degenerate "
                         "(check for constant or duplicated inputs)")
    return mean, cov, float(variance), it
