"""Gaussian mixture model fitted by EM, and Gaussian mixture regression (GMR).

.. math::

    p(x) = \\sum_k \\pi_k \\mathcal{N}(x \\mid \\mu_k, \\Sigma_k)

EM (Dempster et al. 1977; Bishop 2006, Sec. 9.2) from a k-means++ initialisation (Arthur and
Vassilvitskii 2007). Conditioning a mixture on some of its features (GMR; Calinon 2016, Sec.
2.2) gives another mixture,

.. math::

    \\mu_{k,o|i} = \\mu_{k,o} + \\Sigma_{k,oi} \\Sigma_{k,ii}^{-1} (x_i - \\mu_{k,i}),\\quad
    \\Sigma_{k,o|i} = \\Sigma_{k,oo} - \\Sigma_{k,oi} \\Sigma_{k,ii}^{-1} \\Sigma_{k,io},\\quad
    \\pi_{k|i} \\propto \\pi_k \\mathcal{N}(x_i \\mid \\mu_{k,i}, \\Sigma_{k,ii}).

Regularisation: ``reg_covar * I`` is added to every covariance estimate, so singular data
(fewer samples than features, duplicated samples) gives positive-definite components instead of
NaNs.
"""

from __future__ import annotations

from typing import Any, Self

import numpy as np
import numpy.typing as npt
import scipy.linalg
from scipy.special import logsumexp

from mp_gym._checks import check_array, check_int, check_positive
from mp_gym.errors import NotImitatedError

from ._persistence import Persistent, register_persistent

__all__ = ["GaussianMixture"]


def _log_gaussians(X: np.ndarray, means: np.ndarray, covs: np.ndarray) -> np.ndarray:
    """log N(x_n | mu_k, Sigma_k), shape (n_samples, K); Cholesky per component."""
    n, d = X.shape
    out = np.empty((n, len(means)))
    for k, (mu, cov) in enumerate(zip(means, covs, strict=True)):
        L = np.linalg.cholesky(cov)
        z = scipy.linalg.solve_triangular(L, (X - mu).T, lower=True, check_finite=False)
        log_det = 2.0 * np.sum(np.log(np.diag(L)))
        out[:, k] = -0.5 * (np.sum(z**2, axis=0) + log_det + d * np.log(2.0 * np.pi))
    return out


def _kmeans_plus_plus(X: np.ndarray, k: int, rng: np.random.Generator) -> np.ndarray:
    """Indices of ``k`` seeds chosen with probability proportional to squared distance."""
    chosen = [int(rng.integers(len(X)))]
    d2 = np.sum((X - X[chosen[0]]) ** 2, axis=1)
    for _ in range(1, k):
        total = d2.sum()
        if total <= 0.0:  # all remaining points coincide with a seed
            idx = int(rng.integers(len(X)))
        else:
            idx = int(rng.choice(len(X), p=d2 / total))
        chosen.append(idx)
        d2 = np.minimum(d2, np.sum((X - X[idx]) ** 2, axis=1))
    return np.array(chosen)


@register_persistent
class GaussianMixture(Persistent):
    """Gaussian mixture model with full covariances, fitted by EM.

    Parameters
    ----------
    n_components : int, optional (default: 1)
    max_iter : int, optional (default: 200)
    tol : float, optional (default: 1e-8)
        Stop when the mean log-likelihood per sample improves by less than this.
    reg_covar : float, optional (default: 1e-6)
        Added to the diagonal of every covariance (documented regularisation).
    random_state : int, optional (default: 0)
        Seed of the k-means++ initialisation.
    n_init : int, optional (default: 3)
        Number of initialisations; the best final log-likelihood wins.

    Attributes
    ----------
    priors_ : ndarray, shape (K,)
    means_ : ndarray, shape (K, n_features)
    covariances_ : ndarray, shape (K, n_features, n_features)
    log_likelihood_history_ : list of float
        Mean log-likelihood per sample after every EM iteration (non-decreasing).
    n_iter_ : int
    """

    def __init__(self, n_components: int = 1, max_iter: int = 200, tol: float = 1e-8,
                 reg_covar: float = 1e-6, random_state: int = 0, n_init: int = 3) -> None:
        self.n_components = check_int(n_components, "n_components", minimum=1)
        self.max_iter = check_int(max_iter, "max_iter", minimum=1)
        self.tol = check_positive(tol, "tol", allow_zero=True)
        self.reg_covar = check_positive(reg_covar, "reg_covar")
        self.random_state = check_int(random_state, "random_state", minimum=0)
        self.n_init = check_int(n_init, "n_init", minimum=1)

    def _require(self) -> None:
        if not hasattr(self, "means_"):
            raise NotImitatedError("This GaussianMixture is not fitted yet: call `fit(X)` first")

    def _m_step(self, X: np.ndarray, resp: np.ndarray) -> None:
        nk = resp.sum(axis=0) + 10.0 * np.finfo(float).eps
        self.priors_ = nk / nk.sum()
        self.means_ = (resp.T @ X) / nk[:, None]
        d = X.shape[1]
        covs = np.empty((len(nk), d, d))
        for k in range(len(nk)):
            diff = X - self.means_[k]
            covs[k] = (resp[:, k, None] * diff).T @ diff / nk[k]
            covs[k] = 0.5 * (covs[k] + covs[k].T) + self.reg_covar * np.eye(d)
        self.covariances_ = covs

    def fit(self, X: npt.ArrayLike) -> Self:
        """Fit the mixture to samples ``X`` of shape (n_samples, n_features) by EM.

        Runs ``n_init`` EM runs from k-means++ seeds refined by a few Lloyd iterations and
        keeps the one with the highest final log-likelihood.
        """
        X = check_array(X, "X", (None, None), hint="(n_samples, n_features)")
        n, _ = X.shape
        if n < self.n_components:
            raise ValueError(f"`X` must have at least n_components={self.n_components} samples; "
                             f"got {n}")
        rng = np.random.default_rng(self.random_state)
        best: tuple[float, dict[str, Any]] | None = None
        for _ in range(self.n_init):
            centres = X[_kmeans_plus_plus(X, self.n_components, rng)]
            for _ in range(10):  # Lloyd refinement of the seeds
                labels = np.argmin(((X[:, None, :] - centres[None]) ** 2).sum(axis=2), axis=1)
                for k in range(self.n_components):
                    if np.any(labels == k):
                        centres[k] = X[labels == k].mean(axis=0)
            resp = np.zeros((n, self.n_components))
            resp[np.arange(n), labels] = 1.0
            self._run_em(X, resp)
            final = self.log_likelihood_history_[-1]
            if best is None or final > best[0]:
                best = (final, dict(vars(self)))
        assert best is not None  # n_init >= 1
        vars(self).update(best[1])
        return self

    def _run_em(self, X: np.ndarray, resp: np.ndarray) -> None:
        self._m_step(X, resp)
        history: list[float] = []
        self.n_iter_ = 0
        for it in range(1, self.max_iter + 1):
            log_p = _log_gaussians(X, self.means_, self.covariances_) + np.log(self.priors_)
            log_norm = logsumexp(log_p, axis=1)
            history.append(float(log_norm.mean()))
            self.n_iter_ = it
            if len(history) > 1 and history[-1] - history[-2] < self.tol:
                break
            self._m_step(X, np.exp(log_p - log_norm[:, None]))
        self.log_likelihood_history_ = history

    def score_samples(self, X: npt.ArrayLike) -> np.ndarray:
        """Log density of each sample, shape (n_samples,)."""
        self._require()
        X = check_array(X, "X", (None, self.means_.shape[1]))
        log_p = _log_gaussians(X, self.means_, self.covariances_) + np.log(self.priors_)
        return logsumexp(log_p, axis=1)

    def condition(self, indices: npt.ArrayLike, x: npt.ArrayLike) -> GaussianMixture:
        """Mixture over the other features given ``x`` at feature ``indices`` (GMR)."""
        self._require()
        d = self.means_.shape[1]
        idx = np.asarray(indices)
        if idx.ndim != 1 or idx.dtype.kind not in "iu" or len(set(idx.tolist())) != len(idx) \
                or np.any(idx < 0) or np.any(idx >= d) or len(idx) >= d:
            raise ValueError(f"`indices` must be distinct integers in [0, {d}) leaving at least "
                             f"one output feature; got {indices!r}")
        x = check_array(x, "x", (len(idx),))
        out = np.setdiff1d(np.arange(d), idx)
        K = self.n_components
        means = np.empty((K, len(out)))
        covs = np.empty((K, len(out), len(out)))
        log_w = np.log(self.priors_).copy()
        for k in range(K):
            mu, cov = self.means_[k], self.covariances_[k]
            c_ii = cov[np.ix_(idx, idx)]
            c_oi = cov[np.ix_(out, idx)]
            factor = scipy.linalg.cho_factor(c_ii, lower=True)
            gain = scipy.linalg.cho_solve(factor, c_oi.T).T
            means[k] = mu[out] + gain @ (x - mu[idx])
            cond = cov[np.ix_(out, out)] - gain @ c_oi.T
            covs[k] = 0.5 * (cond + cond.T)
            log_w[k] += _log_gaussians(x[None], mu[idx][None], c_ii[None])[0, 0]
        result = GaussianMixture(**self._constructor_args())
        result.priors_ = np.exp(log_w - logsumexp(log_w))
        result.means_, result.covariances_ = means, covs
        return result

    def to_mvn(self) -> tuple[np.ndarray, np.ndarray]:
        """Moment-matched single Gaussian: mean (n_features,), covariance (n_features, n_f)."""
        self._require()
        mean = self.priors_ @ self.means_
        diff = self.means_ - mean
        cov = np.einsum("k,kij->ij", self.priors_, self.covariances_) + (
            self.priors_[:, None] * diff).T @ diff
        return mean, 0.5 * (cov + cov.T)

    def sample(self, n_samples: int, random_state: np.random.Generator) -> np.ndarray:
        """Draw samples, shape (n_samples, n_features), from an explicit generator."""
        self._require()
        n_samples = check_int(n_samples, "n_samples", minimum=0)
        counts = random_state.multinomial(n_samples, self.priors_)
        parts = [random_state.multivariate_normal(m, c, size=int(n), method="cholesky")
                 for m, c, n in zip(self.means_, self.covariances_, counts, strict=True)]
        return np.concatenate(parts)

    # --- persistence ---------------------------------------------------------------------
    def _constructor_args(self) -> dict[str, Any]:
        return {"n_components": self.n_components, "max_iter": self.max_iter, "tol": self.tol,
                "reg_covar": self.reg_covar, "random_state": self.random_state,
                "n_init": self.n_init}

    def _state(self) -> dict[str, Any]:
        if not hasattr(self, "means_"):
            return {}
        return {"priors_": self.priors_, "means_": self.means_,
                "covariances_": self.covariances_}

    def _restore_state(self, state: dict[str, Any]) -> None:
        if not state:
            return
        K = self.n_components
        priors = check_array(state["priors_"], "priors_", (K,))
        means = check_array(state["means_"], "means_", (K, None))
        d = means.shape[1]
        covs = check_array(state["covariances_"], "covariances_", (K, d, d))
        if np.any(priors < 0.0) or not np.isclose(priors.sum(), 1.0):
            raise ValueError("`priors_` must be non-negative and sum to 1")
        for k in range(K):
            if np.any(np.linalg.eigvalsh(covs[k]) <= 0.0):
                raise ValueError(f"`covariances_[{k}]` must be positive definite")
        self.priors_, self.means_, self.covariances_ = priors, means, covs

    def _rollout(self) -> np.ndarray:
        X = np.linspace(-1.0, 1.0, 6)[:, None] * np.ones((1, self.means_.shape[1]))
        return self.score_samples(X)

    @classmethod
    def _example(cls, rng: np.random.Generator) -> GaussianMixture:
        X = np.concatenate([rng.normal(-2.0, 0.5, (20, 2)), rng.normal(2.0, 0.3, (20, 2))])
        return cls(n_components=2).fit(X)

