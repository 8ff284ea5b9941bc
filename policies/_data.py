"""Toy demonstration data for examples and tests."""

from __future__ import annotations

import numpy as np

from mp_gym._checks import check_int, check_positive

__all__ = ["generate_1d_trajectory_distribution"]


def _second_difference_matrix(n_steps: int, dt: float) -> np.ndarray:
    """Finite-difference matrix of the second derivative with zero padding at both ends."""
    A = np.zeros((n_steps + 2, n_steps))
    idx = np.arange(n_steps)
    A[idx, idx] = 1.0
    A[idx + 1, idx] = -2.0
    A[idx + 2, idx] = 1.0
    return A / dt**2


def generate_1d_trajectory_distribution(
    n_demos: int,
    n_steps: int,
    initial_offset_range: float = 3.0,
    final_offset_range: float = 0.1,
    noise_per_step_range: float = 20.0,
    random_state: np.random.RandomState | np.random.Generator | int | None = 0,
) -> tuple[np.ndarray, np.ndarray]:
    """Noisy variations of a cosine, for fitting probabilistic primitives.

    Each demo is :math:`\\cos(2\\pi t)` plus a linear offset from a random initial to a random
    final offset plus smooth noise (Gaussian with the inverse of the squared second-difference
    operator as covariance, i.e. penalised acceleration).

    Parameters
    ----------
    n_demos, n_steps : int
    initial_offset_range, final_offset_range : float, optional
        Width of the uniform offsets at the start and the end.
    noise_per_step_range : float, optional
        Scale of the smooth noise.
    random_state : RandomState, Generator or int, optional
        Source of randomness (an int seeds a ``numpy.random.default_rng``).

    Returns
    -------
    T : array, shape (n_steps,)
    Y : array, shape (n_demos, n_steps, 1)
    """
    n_demos = check_int(n_demos, "n_demos", minimum=1)
    n_steps = check_int(n_steps, "n_steps", minimum=3)
    for value, name in ((initial_offset_range, "initial_offset_range"),
                        (final_offset_range, "final_offset_range"),
                        (noise_per_step_range, "noise_per_step_range")):
        check_positive(value, name, allow_zero=True)
    rng = random_state
    if rng is None or isinstance(rng, int | np.integer):
        rng = np.random.default_rng(rng)
    uniform = rng.random if isinstance(rng, np.random.Generator) else rng.rand
    normal = rng.standard_normal if isinstance(rng, np.random.Generator) else rng.randn
    T = np.linspace(0.0, 1.0, n_steps)
    A = _second_difference_matrix(n_steps, 1.0 / (n_steps - 1))
    L = np.linalg.cholesky(np.linalg.inv(A.T @ A))
    Y = np.empty((n_demos, n_steps, 1))
    for i in range(n_demos):
        y = np.cos(2 * np.pi * T)
        start = initial_offset_range * (uniform() - 0.5)
        end = final_offset_range * (uniform() - 0.5)
        y = y + np.linspace(start, end, n_steps)
        if noise_per_step_range:
            y = y + noise_per_step_range * (L @ normal(n_steps))
        Y[i, :, 0] = y
    return T, Y
