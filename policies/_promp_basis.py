"""Basis functions and input handling shared by the ProMP family.

The normalised Gaussian basis on the phase :math:`s = t / \\max(T)`, demonstration validation
and small numerical helpers used by :mod:`._promp`, :mod:`._contextual_promp` and
:mod:`._prodmp`.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import numpy.typing as npt

from mp_gym._checks import check_array

__all__ = ["as_random_state", "minus_gram", "phase_of", "rbf_basis", "rbf_point",
           "split_demos"]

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
    """Validate demonstrations; return per-demo phases and (n_steps, D) position arrays."""
    if isinstance(Ys, np.ndarray) and Ys.ndim == 3:
        demos = [check_array(Ys, "Ys", (None, None, n_dims))[k] for k in range(len(Ys))]
    else:
        demos = [check_array(Y, f"Ys[{k}]", (None, n_dims)) for k, Y in enumerate(Ys)]
    if not demos:
        raise ValueError("`Ys` must contain at least one demonstration; got 0")
    Ts_arr = np.asarray(Ts, dtype=object) if not isinstance(Ts, np.ndarray) else Ts
    if Ts_arr.ndim == 1 and np.issubdtype(np.asarray(Ts_arr).dtype, np.number):
        shared = phase_of(Ts)
        phases = [shared] * len(demos)
    else:
        phases = [phase_of(T, f"Ts[{k}]") for k, T in enumerate(Ts)]
        if len(phases) != len(demos):
            raise ValueError(f"`Ts` and `Ys` must have the same number of demonstrations; "
                             f"got {len(phases)} and {len(demos)}")
    for k, (s, Y) in enumerate(zip(phases, demos, strict=True)):
        if s.shape[0] != Y.shape[0]:
            raise ValueError(f"`Ts[{k}]` has {s.shape[0]} times but `Ys[{k}]` has "
                             f"{Y.shape[0]} steps")
    return phases, demos


