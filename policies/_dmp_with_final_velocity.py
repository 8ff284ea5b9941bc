"""DMP with a final velocity and a moving quintic goal (Mülling et al. 2013)."""

from __future__ import annotations

from typing import Any, Self

import numpy as np
import numpy.typing as npt

from mp_gym.policies._dmp_family import DMPFamily, quintic_goal_coefficients
from mp_gym.policies._imitation import check_demonstration
from mp_gym.policies._persistence import register_persistent

__all__ = ["DMPWithFinalVelocity"]


@register_persistent
class DMPWithFinalVelocity(DMPFamily):
    r"""DMP that reaches a goal velocity, with a moving quintic goal (Mülling et al. 2013).

    .. math::

        \tau^2 \ddot{y} = \alpha_y \left(\beta_y (g_m - y) + \tau (\dot g_m - \dot y)\right)
        + f(z) + C_t + \tau^2 \ddot g_m

    where :math:`g_m(t)` is the quintic from :math:`(y_0, \dot y_0, \ddot y_0)` at 0 to
    :math:`(g, \dot g, \ddot g)` at :math:`\tau` (:func:`quintic_goal_coefficients`, solved
    once per change of a meta-parameter, not every step); after :math:`\tau`,
    :math:`g_m = g` and its derivatives are 0. The default integrator is Euler, as in the
    old library; ``step_function="rk4"`` is available.

    Parameters
    ----------
    n_dims, execution_time, dt, n_weights_per_dim, int_dt, p_gain, alpha_y, beta_y
        As for :class:`DMP` (smooth scaling is built into the moving goal).
    """

    _goal_mode = 1
    _default_step_function = "euler"

    def __init__(
        self,
        n_dims: int,
        execution_time: float = 1.0,
        dt: float = 0.01,
        n_weights_per_dim: int = 10,
        int_dt: float = 0.001,
        p_gain: float = 0.0,
        alpha_y: Any = 25.0,
        beta_y: Any = 6.25,
    ) -> None:
        super().__init__(n_dims, execution_time, dt, n_weights_per_dim, int_dt, p_gain,
                         False, alpha_y, beta_y)

    def imitate(
        self, T: npt.ArrayLike, Y: npt.ArrayLike, regularization_coefficient: float = 0.0
    ) -> Self:
        r"""Learn the weights and all six meta-parameters from one demonstration.

        Target forces with the moving goal :math:`g_m` of the demonstration:

        .. math::

            f_t = \tau^2 \ddot{y}_t - \alpha_y \left(\beta_y (g_m - y_t)
            + \tau (\dot g_m - \dot y_t)\right) - \tau^2 \ddot g_m

        Derivatives by central differences with second-order one-sided ones at the ends
        (the old library used forward differences, which lag by half a step); the final
        velocity and acceleration are kept.

        Parameters
        ----------
        T : array-like, shape (n_steps,)
        Y : array-like, shape (n_steps, n_dims)
        regularization_coefficient : float, optional

        Returns
        -------
        self
        """
        T, Y = check_demonstration(T, Y, self.n_dims)
        self._fit(T, Y, True, regularization_coefficient)
        return self

    def _configure_from_demo(self, Y: np.ndarray, Yd: np.ndarray, Ydd: np.ndarray) -> None:
        self.configure(start_y=Y[0], start_yd=Yd[0], start_ydd=Ydd[0],
                       goal_y=Y[-1], goal_yd=Yd[-1], goal_ydd=Ydd[-1])

    def _forces(self, T: np.ndarray, Y: np.ndarray, Yd: np.ndarray, Ydd: np.ndarray,
                tau: float) -> np.ndarray:
        coefficients = quintic_goal_coefficients(
            tau, (Y[0], Yd[0], Ydd[0]), (Y[-1], Yd[-1], Ydd[-1]))
        t = (T - T[0])[:, np.newaxis]
        k = np.arange(6)
        G = (t ** k) @ coefficients
        Gd = (k[1:] * t ** (k[1:] - 1)) @ coefficients[1:]
        Gdd = (k[2:] * (k[2:] - 1) * t ** (k[2:] - 2)) @ coefficients[2:]
        return (tau**2 * Ydd - self.alpha_y * (self.beta_y * (G - Y) + tau * (Gd - Yd))
                - tau**2 * Gdd)

    @classmethod
    def _example(cls, rng: np.random.Generator) -> DMPWithFinalVelocity:
        T = np.linspace(0.0, 1.0, 51)
        Y = np.column_stack([T**2, np.sin(T)]) + 0.01 * rng.normal(size=(51, 2))
        return cls(2, execution_time=1.0, dt=0.02, n_weights_per_dim=8).imitate(T, Y)
