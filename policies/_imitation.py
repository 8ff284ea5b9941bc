"""Shared pieces of learning from demonstration: derivatives and ridge regression."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from mp_gym._checks import check_array, check_real

__all__ = ["check_demonstration", "demo_derivatives", "ridge_regression"]


def check_demonstration(
    T: npt.ArrayLike, Y: npt.ArrayLike, n_dims: int, *, hint: str = ""
) -> tuple[np.ndarray, np.ndarray]:
    """Validate a demonstration (copies; strictly increasing times; >= 3 samples).

    Returns
    -------
    T : array, shape (n_steps,)
    Y : array, shape (n_steps, n_dims)
    """
    T = check_array(T, "T", (None,))
    Y = check_array(Y, "Y", (None, n_dims), hint=hint)
    if T.shape[0] != Y.shape[0]:
        raise ValueError(
            f"`T` and `Y` must have the same number of steps; got {T.shape[0]} and {Y.shape[0]}"
        )
    if T.shape[0] < 3:
        raise ValueError(f"a demonstration needs at least 3 steps; got {T.shape[0]}")
    if np.any(np.diff(T) <= 0.0):
        raise ValueError("`T` must be strictly increasing")
    return T, Y


def demo_derivatives(
    T: np.ndarray,
    Y: np.ndarray,
    allow_final_velocity: bool = False,
    allow_final_acceleration: bool = False,
    edge_order: int = 1,
) -> tuple[np.ndarray, np.ndarray]:
    """Velocities and accelerations of a demonstration by central differences.

    Second-order central differences inside, one-sided differences of order
    ``edge_order`` at the ends (``numpy.gradient``).
    The final velocity and acceleration are set to zero unless allowed (a DMP with a final
    velocity keeps both: they are meta-parameters of its moving goal).

    Returns
    -------
    Yd, Ydd : array, shape (n_steps, n_dims)
    """
    Yd = np.gradient(Y, T, axis=0, edge_order=edge_order)
    if not allow_final_velocity:
        Yd[-1] = 0.0
    Ydd = np.gradient(Yd, T, axis=0, edge_order=edge_order)
    if not allow_final_acceleration:
        Ydd[-1] = 0.0
    return Yd, Ydd


def ridge_regression(
    X: np.ndarray, F: np.ndarray, regularization_coefficient: float
) -> np.ndarray:
    r"""Weights :math:`W` minimising :math:`\|F - X^T W^T\|^2 + \lambda \|W\|^2`.

    Parameters
    ----------
    X : array, shape (n_features, n_samples)
        Design matrix.
    F : array, shape (n_samples, n_outputs)
        Targets.
    regularization_coefficient : float
        :math:`\lambda \ge 0`. With 0 this is the minimum-norm least-squares solution.

    Returns
    -------
    W : array, shape (n_outputs, n_features)
    """
    lam = check_real(regularization_coefficient, "regularization_coefficient")
    if lam < 0.0:
        raise ValueError(
            f"Regularization coefficient must be >= 0! `regularization_coefficient` got {lam}")
    if lam == 0.0:
        W, *_ = np.linalg.lstsq(X.T, F, rcond=None)
        return W.T
    A = X @ X.T + lam * np.eye(X.shape[0])
    return np.linalg.solve(A, X @ F).T
