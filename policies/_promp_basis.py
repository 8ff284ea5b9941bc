"""Basis functions and input handling shared by the ProMP family.

The normalised Gaussian basis on the phase :math:`s = t / \\max(T)`, demonstration validation
and small numerical helpers used by :mod:`._promp`, :mod:`._contextual_promp` and
:mod:`._prodmp`.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import numpy.typing as npt
import scipy.linalg.lapack

from mp_gym._checks import check_array

__all__ = ["as_random_state", "blockwise_variance", "condition_blockwise", "minus_gram",
           "observation_cov", "phase_of", "rbf_basis", "rbf_point", "split_demos"]

#: Overlap of neighbouring basis functions (value of a neighbour at a centre, see the width).
_OVERLAP = 0.7


def phase_of(T: npt.ArrayLike, name: str = "T") -> np.ndarray:
    """Return ``T / max(T)`` as a new float array (the caller's array is never touched)."""
    T = check_array(T, name, (None,))
    if T.shape[0] == 0:
        raise ValueError(f"`{name}` must contain at least one time; got shape {T.shape}")
    t_max = T.max()
    if t_max <= 0.0:
        raise ValueError(f"`{name}` must have a positive maximum (it is normalised); got {t_max}")
    return T / t_max


def rbf_basis(s: np.ndarray, n_weights_per_dim: int) -> tuple[np.ndarray, np.ndarray]:
    """Normalised Gaussian basis and its derivative with respect to the phase.

    .. math::

        \\psi_i(s) = \\exp\\left(-\\frac{(s - c_i)^2}{2 h}\\right), \\quad
        \\tilde\\phi_i = \\frac{\\psi_i}{\\sum_j \\psi_j}, \\quad
        h = -\\frac{1}{8 M^2 \\ln 0.7}

    Returns ``Phi`` and ``dPhi`` of shape (n_steps, M).
    """
    centers = np.linspace(0.0, 1.0, n_weights_per_dim)
    h = -1.0 / (8.0 * n_weights_per_dim**2 * np.log(_OVERLAP))
    diff = centers[np.newaxis, :] - s[:, np.newaxis]
    psi = np.exp(-(diff**2) / (2.0 * h))
    total = psi.sum(axis=1, keepdims=True)
    dpsi = psi * diff / h
    dtotal = dpsi.sum(axis=1, keepdims=True)
    phi = psi / total
    dphi = (dpsi * total - psi * dtotal) / total**2
    return phi, dphi


def rbf_point(s: float, n_weights_per_dim: int) -> np.ndarray:
    """Normalised basis at one phase, shape (M,) (the fast path of :func:`_rbf_basis`)."""
    centers = np.linspace(0.0, 1.0, n_weights_per_dim)
    psi = np.exp((centers - s) ** 2 * (4.0 * n_weights_per_dim**2 * np.log(_OVERLAP)))
    return psi / psi.sum()


def minus_gram(cov: np.ndarray, V: np.ndarray) -> np.ndarray:
    """``cov - V.T @ V`` for a thin ``V`` (k x N), in row blocks.

    Each block is small enough that OpenBLAS runs it on one thread: on a loaded 2-core
    machine its threaded gemm for this shape took 3.5 ms instead of 0.1 ms.
    """
    n = cov.shape[0]
    out = np.empty_like(cov)
    block = max(8, 200_000 // max(1, n * V.shape[0]))
    for i in range(0, n, block):
        np.matmul(V[:, i:i + block].T, V, out=out[i:i + block])
    np.subtract(cov, out, out=out)
    return out


def as_random_state(random_state: Any) -> Any:
    if isinstance(random_state, np.random.Generator | np.random.RandomState):
        return random_state
    if isinstance(random_state, int | np.integer) and not isinstance(random_state, bool):
        return np.random.default_rng(int(random_state))
    raise ValueError("`random_state` must be a numpy Generator, RandomState or int; got "
                     f"{type(random_state).__name__}")


def split_demos(
    Ts: npt.ArrayLike, Ys: npt.ArrayLike, n_dims: int
) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """Validate demonstrations; return per-demo times (n_steps,) and positions (n_steps, D).

    ``Ts`` is one grid shared by all demonstrations or one grid per demonstration.
    """
    if isinstance(Ys, np.ndarray) and Ys.ndim == 3:
        demos = list(check_array(Ys, "Ys", (None, None, n_dims)))
    else:
        demos = [check_array(Y, f"Ys[{k}]", (None, n_dims)) for k, Y in enumerate(Ys)]
    if not demos:
        raise ValueError("`Ys` must contain at least one demonstration; got 0")
    if len(Ts) == 0:  # type: ignore[arg-type]
        raise ValueError("`Ts` must not be empty")
    if np.ndim(Ts[0]) == 0:  # type: ignore[index]  # one time grid shared by every demo
        times = [check_array(Ts, "Ts", (None,))] * len(demos)
    else:
        times = [check_array(T, f"Ts[{k}]", (None,))
                 for k, T in enumerate(Ts)]  # type: ignore[arg-type]
        if len(times) != len(demos):
            raise ValueError(f"`Ts` and `Ys` must have the same number of demonstrations; "
                             f"got {len(times)} and {len(demos)}")
    for k, (T, Y) in enumerate(zip(times, demos, strict=True)):
        if T.shape[0] != Y.shape[0]:
            raise ValueError(f"`Ts[{k}]` has {T.shape[0]} times but `Ys[{k}]` has "
                             f"{Y.shape[0]} steps")
    return times, demos


def observation_cov(y_cov: Any, n_dims: int) -> np.ndarray:
    """Observation covariance (n_dims, n_dims) from None (zero), a scalar (times I), a vector
    of per-dimension variances (the diagonal) or a matrix."""
    if y_cov is None:
        return np.zeros((n_dims, n_dims))
    cov_y = check_array(y_cov, "y_cov", copy=False)
    if cov_y.ndim == 0:
        return float(cov_y) * np.eye(n_dims)
    if cov_y.shape == (n_dims,):
        if np.any(cov_y < 0.0):
            raise ValueError(f"`y_cov` variances must be >= 0; got {cov_y.tolist()}")
        return np.diag(cov_y)
    if cov_y.shape != (n_dims, n_dims):
        raise ValueError(f"`y_cov` must be a scalar or have shape ({n_dims},) or "
                         f"({n_dims}, {n_dims}); got {cov_y.shape}")
    return cov_y


def condition_blockwise(
    mean: np.ndarray, cov: np.ndarray, phi: np.ndarray, n_dims: int, y: np.ndarray,
    cov_y: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """Gaussian update of dimension-major weights observed through ``y_d = phi . w_d + noise``.

    .. math::

        K = \\Sigma \\Psi (\\Sigma_y + \\Psi^\\top \\Sigma \\Psi)^{-1},\\quad
        \\mu' = \\mu + K (y - \\Psi^\\top \\mu),\\quad \\Sigma' = \\Sigma - K \\Psi^\\top \\Sigma

    with the block-diagonal :math:`\\Psi = I_D \\otimes \\phi` never built. ``y`` must already
    have any known offset removed. Thin products use einsum or single-threaded blocks:
    OpenBLAS's threaded trsm/gemm for these shapes cost up to 30x on a loaded 2-core machine.
    A singular innovation covariance (e.g. conditioning twice at one phase with zero noise)
    falls back to least squares.
    """
    D, P = n_dims, phi.shape[0]
    cov_psi = (cov.reshape(D * P * D, P) @ phi).reshape(D * P, D)  # Sigma Psi, (N, D)
    gram = np.einsum("dme,m->de", cov_psi.reshape(D, P, D), phi) + cov_y
    innovation = y - np.einsum("dm,m->d", mean.reshape(D, P), phi)
    L, info = scipy.linalg.lapack.dpotrf(gram, lower=1, clean=1)
    if info == 0 and np.all(np.isfinite(L)):
        # K Psi^T Sigma = V^T V with V = L^{-1} (Sigma Psi)^T
        L_inv, _ = scipy.linalg.lapack.dtrtri(L, lower=1)
        V = np.einsum("de,ne->dn", L_inv, cov_psi)
        return mean + np.einsum("dn,d->n", V, L_inv @ innovation), minus_gram(cov, V)
    gain_t = np.linalg.lstsq(gram, cov_psi.T, rcond=None)[0]
    new_cov = cov - cov_psi @ gain_t
    return mean + gain_t.T @ innovation, 0.5 * (new_cov + new_cov.T)


def blockwise_variance(basis: np.ndarray, cov: np.ndarray, n_dims: int) -> np.ndarray:
    """Variance of ``y_d(t) = basis[t] . w_d`` per step and dimension, shape (n_steps, D).

    Only the diagonal blocks of the dimension-major ``cov`` matter; clipped at 0 against
    round-off.
    """
    P = basis.shape[1]
    blocks = cov.reshape(n_dims, P, n_dims, P)[np.arange(n_dims), :, np.arange(n_dims), :]
    return np.maximum(np.einsum("ti,dij,tj->td", basis, blocks, basis), 0.0)
