"""Dynamical movement primitive (Ijspeert et al. 2013) in joint or task space."""

from __future__ import annotations

from typing import Any, Self

import numpy as np
import numpy.typing as npt

from mp_gym.policies._canonical_system import phase
from mp_gym.policies._dmp_family import DMPFamily
from mp_gym.policies._imitation import check_demonstration
from mp_gym.policies._persistence import register_persistent

__all__ = ["DMP", "dmp_transformation_system"]


def dmp_transformation_system(
    Y: npt.ArrayLike, V: npt.ArrayLike, alpha_y: Any, beta_y: Any, goal_y: npt.ArrayLike,
    goal_yd: npt.ArrayLike, goal_ydd: npt.ArrayLike, start_y: npt.ArrayLike, z: Any,
    execution_time: float,
) -> np.ndarray:
    r"""Acceleration of the DMP transformation system without the forcing term.

    .. math::

        \ddot y = \alpha_y \left(\beta_y (g - y) + \tau (\dot g - \dot y)
        - \beta_y (g - y_0) z\right) / \tau^2 + \ddot g

    (Ijspeert et al. 2013, eq. 2.1, with Pastor et al. 2009's scaling term and a moving goal),
    the signature of ``movement_primitives.dmp.dmp_transformation_system``.

    Parameters
    ----------
    Y, V : array-like, shape (..., n_dims)
        Positions and velocities (any leading shape, e.g. a grid).
    alpha_y, beta_y : float or array-like, shape (n_dims,)
    goal_y, goal_yd, goal_ydd, start_y : array-like, shape (n_dims,)
    z : float
        Phase.
    execution_time : float
        :math:`\tau` > 0.

    Returns
    -------
    Ydd : array, shape like ``Y``
    """
    Y = np.asarray(Y, dtype=np.float64)
    V = np.asarray(V, dtype=np.float64)
    tau = float(execution_time)
    goal_y = np.asarray(goal_y, dtype=np.float64)
    return (np.asarray(alpha_y) * (np.asarray(beta_y) * (goal_y - Y) + tau * (goal_yd - V)
                                   - np.asarray(beta_y) * (goal_y - start_y) * z)
            / tau**2 + goal_ydd)


@register_persistent
class DMP(DMPFamily):
    r"""Dynamical movement primitive (Ijspeert et al. 2013).

    Transformation system (eq. 2.1), with the smooth-scaling term of Pastor et al. (2009)
    underlined (only with ``smooth_scaling=True``):

    .. math::

        \tau^2 \ddot{y} = \alpha_y \left(\beta_y (g - y) - \tau \dot{y}
        - \underline{\beta_y (g - y_0) z}\right) + f(z) + C_t

    Parameters
    ----------
    n_dims : int
        State dimensions.
    execution_time : float, optional
        :math:`\tau` (s), > 0.
    dt : float, optional
        Time between :meth:`step` calls, > 0.
    n_weights_per_dim : int, optional
        Basis functions per dimension, >= 2.
    int_dt : float, optional
        Euler sub-step, > 0 (RK4 takes one step per ``dt``).
    p_gain : float, optional
        Gain of the tracking term, >= 0.
    smooth_scaling : bool, optional
        Interpolate between the old and the new goal scaling (no jump when the goal moves).
    alpha_y, beta_y : float or array-like, shape (n_dims,), optional
        Gains of the transformation system, > 0.

    Examples
    --------
    >>> import numpy as np
    >>> T = np.linspace(0.0, 1.0, 101)
    >>> Y = np.column_stack([np.sin(np.pi * T) ** 2, T ** 2 * (3 - 2 * T)])
    >>> dmp = DMP(n_dims=2, execution_time=1.0, dt=0.01, n_weights_per_dim=20)
    >>> T2, Y2 = dmp.imitate(T, Y).open_loop()
    >>> Y2.shape
    (101, 2)
    >>> bool(np.abs(Y2 - Y).max() < 0.01)
    True
    """

    def __init__(
        self,
        n_dims: int,
        execution_time: float = 1.0,
        dt: float = 0.01,
        n_weights_per_dim: int = 10,
        int_dt: float = 0.001,
        p_gain: float = 0.0,
        smooth_scaling: bool = False,
        alpha_y: Any = 25.0,
        beta_y: Any = 6.25,
    ) -> None:
        super().__init__(n_dims, execution_time, dt, n_weights_per_dim, int_dt, p_gain,
                         smooth_scaling, alpha_y, beta_y)

    def imitate(
        self,
        T: npt.ArrayLike,
        Y: npt.ArrayLike,
        regularization_coefficient: float = 0.0,
        allow_final_velocity: bool = False,
    ) -> Self:
        r"""Learn the weights and set start and goal from one demonstration.

        Target forces (Ijspeert et al. 2013, eq. 2.9; smooth-scaling term underlined):

        .. math::

            f_t = \tau^2 \ddot{y}_t - \alpha_y \left(\beta_y (g - y_t) - \tau \dot{y}_t
            - \underline{\beta_y (g - y_0) z_t}\right)

        with :math:`\tau = T_{-1} - T_0`, derivatives by central differences, then ridge
        regression on the basis functions.

        Parameters
        ----------
        T : array-like, shape (n_steps,)
            Strictly increasing times (integers work; never modified).
        Y : array-like, shape (n_steps, n_dims)
            Positions (never modified).
        regularization_coefficient : float, optional
            Ridge coefficient :math:`\lambda \ge 0`.
        allow_final_velocity : bool, optional
            Keep the demonstrated final velocity instead of zeroing it.

        Returns
        -------
        self
        """
        T, Y = check_demonstration(T, Y, self.n_dims)
        self._fit(T, Y, allow_final_velocity, regularization_coefficient)
        return self

    def _forces(self, T: np.ndarray, Y: np.ndarray, Yd: np.ndarray, Ydd: np.ndarray,
                tau: float) -> np.ndarray:
        g, y0 = Y[-1], Y[0]
        inner = self.beta_y * (g - Y) - tau * Yd
        if self.smooth_scaling:
            z = phase(T, self.forcing_term.alpha_z, T[-1], T[0])
            inner = inner - self.beta_y * (g - y0) * z[:, np.newaxis]
        return tau**2 * Ydd - self.alpha_y * inner

    def _constructor_args(self) -> dict[str, Any]:
        return {**super()._constructor_args(), "smooth_scaling": self.smooth_scaling}

    @classmethod
    def _example(cls, rng: np.random.Generator) -> DMP:
        T = np.linspace(0.0, 1.0, 51)
        Y = np.cumsum(rng.normal(size=(51, 3)), axis=0) * 0.01
        return cls(3, execution_time=1.0, dt=0.02, n_weights_per_dim=8).imitate(T, Y)
