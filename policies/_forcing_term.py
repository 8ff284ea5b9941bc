"""Forcing term of DMPs: normalised radial basis functions over the phase."""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from mp_gym._checks import check_int, check_positive, check_real
from mp_gym.policies._canonical_system import phase

__all__ = ["ForcingTerm", "rbf_centers_and_widths"]


def rbf_centers_and_widths(
    n_weights_per_dim: int, alpha_z: float, overlap: float = 0.8, last_at_end: bool = True
) -> tuple[np.ndarray, np.ndarray]:
    r"""Centres and widths of the basis functions in phase space.

    The centres are the phases of ``n_weights_per_dim`` equally spaced times in
    :math:`[0, \tau]`, :math:`c_i = \exp(-\alpha_z i / (M - 1))`, independent of
    :math:`\tau`. Widths are chosen so that the basis function centred at :math:`c_i` has
    the value ``overlap`` at :math:`c_{i+1}`: :math:`h_i = -\ln(o) / (c_{i+1} - c_i)^2`; the
    last width repeats the previous one. With ``last_at_end=False`` the times are
    :math:`i \tau / M` (the via-points of :class:`StateFollowingDMP`).

    Returns
    -------
    centers : array, shape (n_weights_per_dim,)
    widths : array, shape (n_weights_per_dim,)
    """
    divisor = n_weights_per_dim - 1 if last_at_end else n_weights_per_dim
    steps = np.arange(n_weights_per_dim, dtype=np.float64) / divisor
    centers = np.exp(-alpha_z * steps)
    widths = np.empty(n_weights_per_dim)
    widths[:-1] = -math.log(overlap) / np.diff(centers) ** 2
    widths[-1] = widths[-2]
    return centers, widths


class ForcingTerm:
    r"""Shape of a DMP: :math:`f(z) = z \sum_i w_i \psi_i(z) / \sum_i \psi_i(z)`.

    :math:`\psi_i(z) = \exp(-h_i (z - c_i)^2)` (Ijspeert et al. 2013, eq. 2.3), without the
    :math:`(g - y_0)` factor of the original formulation.

    Parameters
    ----------
    n_dims : int
        Number of state dimensions.
    n_weights_per_dim : int
        Number of basis functions per dimension, >= 2.
    goal_t, start_t : float
        End and start time of the movement.
    overlap : float
        Value of a basis function at the neighbouring centre, in (0, 1).
    alpha_z : float
        Parameter of the canonical system.

    Attributes
    ----------
    weights_ : array, shape (n_dims, n_weights_per_dim)
        Weights (shared with the primitive that owns this forcing term).
    centers, widths : array, shape (n_weights_per_dim,)
    """

    def __init__(
        self,
        n_dims: int,
        n_weights_per_dim: int,
        goal_t: float,
        start_t: float,
        overlap: float,
        alpha_z: float,
    ) -> None:
        self.n_dims = check_int(n_dims, "n_dims", minimum=1)
        self.n_weights_per_dim = check_int(n_weights_per_dim, "n_weights_per_dim")
        if self.n_weights_per_dim < 2:
            raise ValueError("The number of weights per dimension must be > 1! "
                             f"`n_weights_per_dim` got {self.n_weights_per_dim}")
        self.goal_t = check_real(goal_t, "goal_t")
        self.start_t = check_real(start_t, "start_t")
        if self.start_t >= self.goal_t:
            raise ValueError(
                f"Goal must be chronologically after start! `goal_t` must be after `start_t`; "
                f"got goal_t={goal_t}, start_t={start_t}"
            )
        self.overlap = check_positive(overlap, "overlap")
        if self.overlap >= 1.0:
            raise ValueError(f"`overlap` must be in (0, 1); got {overlap}")
        self.alpha_z = check_positive(alpha_z, "alpha_z")
        self.centers, self.widths = rbf_centers_and_widths(
            self.n_weights_per_dim, self.alpha_z, self.overlap
        )
        self.weights_ = np.zeros((self.n_dims, self.n_weights_per_dim))

    @property
    def execution_time(self) -> float:
        """Duration of the movement, ``goal_t - start_t``."""
        return self.goal_t - self.start_t

    @property
    def shape(self) -> tuple[int, int]:
        """Shape ``(n_dims, n_weights_per_dim)`` of the weights."""
        return (self.n_dims, self.n_weights_per_dim)

    def phase(self, t: npt.ArrayLike) -> np.ndarray | float:
        """Phase at time(s) ``t`` (see :func:`phase`)."""
        return phase(t, self.alpha_z, self.goal_t, self.start_t)

    def activations(self, z: npt.ArrayLike) -> np.ndarray:
        """Normalised basis functions, shape (n_weights_per_dim, n_steps)."""
        z = np.atleast_1d(np.asarray(z, dtype=np.float64))
        distance = z[np.newaxis] - self.centers[:, np.newaxis]
        psi = np.exp(-self.widths[:, np.newaxis] * distance**2)
        return psi / psi.sum(axis=0)

    #: the peer's private name of :meth:`activations`, used by its users
    _activations = activations

    def design_matrix(self, T: npt.ArrayLike) -> np.ndarray:
        """Features :math:`z \\tilde\\psi_i(z)` at the times of a demonstration.

        The phase is computed over the demonstration's own time span ``[T[0], T[-1]]``.

        Returns
        -------
        X : array, shape (n_weights_per_dim, n_steps)
        """
        T = np.asarray(T, dtype=np.float64)
        z = phase(T, self.alpha_z, T[-1], T[0])
        return z[np.newaxis] * self.activations(z)

    def forcing_term(self, z: npt.ArrayLike) -> np.ndarray:
        """Forcing term at phase(s) ``z``, shape (n_dims, n_steps)."""
        z = np.atleast_1d(np.asarray(z, dtype=np.float64))
        return z[np.newaxis] * (self.weights_ @ self.activations(z))

    def __call__(self, t: npt.ArrayLike) -> np.ndarray:
        """Forcing term at time(s) ``t``, shape (n_dims, n_steps)."""
        return self.forcing_term(self.phase(t))
