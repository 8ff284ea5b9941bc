"""Coupling terms of DMPs: obstacle avoidance and virtual springs between dimensions.

The built-in coupling terms carry a ``_kernel_spec = (kind, params)`` that the compiled DMP
step evaluates without calling back into Python; their ``coupling(y, yd)`` method runs the
same compiled code, so both paths agree exactly.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import numpy.typing as npt

from mp_gym._checks import check_array, check_positive, check_real, check_vector
from mp_gym.policies import _kernels
from mp_gym.policies._persistence import Persistent, register_persistent

__all__ = [
    "CouplingTermObstacleAvoidance2D",
    "CouplingTermObstacleAvoidance3D",
    "CouplingTermPos1DToPos1D",
    "CouplingTermPos3DToPos3D",
    "obstacle_avoidance_acceleration_2d",
    "obstacle_avoidance_acceleration_3d",
]


class _BuiltinCoupling(Persistent):
    """Base of the compiled coupling terms (``required_n_dims``, ``_kernel_spec``)."""

    required_n_dims: int
    _kernel_spec: tuple[int, np.ndarray]

    def coupling(self, y: npt.ArrayLike, yd: npt.ArrayLike | None = None
                 ) -> tuple[np.ndarray, np.ndarray]:
        """Velocity and acceleration coupling for the current state.

        Parameters
        ----------
        y, yd : array-like, shape (required_n_dims,)
            Current position and velocity.

        Returns
        -------
        cd, cdd : array, shape (required_n_dims,)
            Velocity coupling (divided by :math:`\\tau` where it is applied) and
            acceleration coupling.
        """
        n = self.required_n_dims
        y = check_vector(y, "y", n)
        yd = np.zeros(n) if yd is None else check_vector(yd, "yd", n)
        kind, params = self._kernel_spec
        return _kernels.evaluate_builtin_coupling(kind, params, y, yd)

    def _constructor_args(self) -> dict[str, Any]:
        return dict(self._args)

    def _state(self) -> dict[str, Any]:
        return {}

    def _restore_state(self, state: dict[str, Any]) -> None:
        return None

    def _rollout(self) -> np.ndarray:
        """Coupling at a few fixed states (used by the persistence round-trip test)."""
        grid = np.linspace(-1.0, 1.0, 3 * self.required_n_dims).reshape(3, -1)
        return np.array([np.hstack(self.coupling(y, y[::-1].copy())) for y in grid])

    @classmethod
    def _example(cls, rng: np.random.Generator) -> _BuiltinCoupling:
        args = cls._example_args(rng)
        return cls(**args)


def _check_lf(lf: Any) -> np.ndarray:
    lf = check_vector(lf, "lf", 2, hint="(leader/follower weights of the two parts)")
    return lf


@register_persistent
class CouplingTermObstacleAvoidance2D(_BuiltinCoupling):
    r"""Steer a 2-D DMP around a point obstacle (Ijspeert et al. 2013, eq. 4.12).

    .. math::

        C_t = \gamma R \dot{y} \theta \exp(-\beta \theta), \quad
        \theta = \arccos\frac{(o - y)^T \dot y}{\|o - y\| \|\dot y\|}

    where :math:`R` rotates by 90° about :math:`(o - y) \times \dot y` (away from the
    obstacle). For :class:`DMP` and :class:`DMPWithFinalVelocity` with ``n_dims=2``.

    Parameters
    ----------
    obstacle_position : array-like, shape (2,)
    gamma : float, optional
        Strength, >= 0.
    beta : float, optional
        Angular decay, >= 0.
    fast : bool, optional
        Accepted for compatibility; every path is compiled.
    """

    required_n_dims = 2
    _kind = _kernels.COUPLING_OBSTACLE_2D

    def __init__(self, obstacle_position: npt.ArrayLike, gamma: float = 1000.0,
                 beta: float = 20.0 / math.pi, fast: bool = False) -> None:
        self._set_obstacle(obstacle_position, gamma, beta)

    def _set_obstacle(self, obstacle_position: npt.ArrayLike, gamma: float, beta: float) -> None:
        """Validate the obstacle (``required_n_dims`` coordinates) and compile the term."""
        self.obstacle_position = check_vector(obstacle_position, "obstacle_position",
                                              self.required_n_dims)
        self.gamma = check_positive(gamma, "gamma", allow_zero=True)
        self.beta = check_positive(beta, "beta", allow_zero=True)
        self._args = {"obstacle_position": self.obstacle_position.tolist(),
                      "gamma": self.gamma, "beta": self.beta}
        self._kernel_spec = (self._kind,
                             np.array([*self.obstacle_position, self.gamma, self.beta]))

    @classmethod
    def _example_args(cls, rng: np.random.Generator) -> dict[str, Any]:
        return {"obstacle_position": rng.normal(size=cls.required_n_dims).tolist(),
                "gamma": float(rng.uniform(10.0, 1000.0))}


@register_persistent
class CouplingTermObstacleAvoidance3D(CouplingTermObstacleAvoidance2D):
    """Steer a 3-D DMP around a point obstacle; see :class:`CouplingTermObstacleAvoidance2D`.

    Parameters
    ----------
    obstacle_position : array-like, shape (3,)
    gamma : float, optional
    beta : float, optional
    """

    required_n_dims = 3
    _kind = _kernels.COUPLING_OBSTACLE_3D

    def __init__(self, obstacle_position: npt.ArrayLike, gamma: float = 1000.0,
                 beta: float = 20.0 / math.pi) -> None:
        self._set_obstacle(obstacle_position, gamma, beta)


@register_persistent
class CouplingTermPos1DToPos1D(_BuiltinCoupling):
    r"""Virtual spring between the two dimensions of a 2-D DMP (Gams et al. 2013).

    With :math:`F_{12} = k (-d - (y_0 - y_1))`, :math:`F_{21} = -F_{12}`:

    .. math::

        \dot C = c_1 [l_0 F_{12}, l_1 F_{21}], \quad \ddot C = c_2 c_1 [l_0 F_{12}, l_1 F_{21}]

    Parameters
    ----------
    desired_distance : float
        Desired :math:`y_1 - y_0`.
    lf : array-like, shape (2,)
        Leader/follower weights: which dimension adapts (e.g. (0, 1): the second follows).
    k, c1, c2 : float, optional
        Spring constant and the velocity and acceleration scalings, >= 0.
    """

    required_n_dims = 2

    def __init__(self, desired_distance: float, lf: npt.ArrayLike, k: float = 1.0,
                 c1: float = 100.0, c2: float = 30.0) -> None:
        self.desired_distance = check_real(desired_distance, "desired_distance")
        self.lf = _check_lf(lf)
        self.k = check_positive(k, "k", allow_zero=True)
        self.c1 = check_positive(c1, "c1", allow_zero=True)
        self.c2 = check_positive(c2, "c2", allow_zero=True)
        self._args = {"desired_distance": self.desired_distance, "lf": self.lf.tolist(),
                      "k": self.k, "c1": self.c1, "c2": self.c2}
        self._kernel_spec = (_kernels.COUPLING_POS1D, np.array(
            [self.desired_distance, *self.lf, self.k, self.c1, self.c2]))

    @classmethod
    def _example_args(cls, rng: np.random.Generator) -> dict[str, Any]:
        return {"desired_distance": float(rng.normal()), "lf": [0.0, 1.0],
                "k": float(rng.uniform(0.5, 2.0))}


@register_persistent
class CouplingTermPos3DToPos3D(_BuiltinCoupling):
    r"""Virtual spring between two 3-D positions stacked in a 6-D DMP (Gams et al. 2013).

    With :math:`F_{12} = k (-d - (y_{0:3} - y_{3:6}))`, :math:`F_{21} = -F_{12}`:
    :math:`\dot C = c_1 [l_0 F_{12}, l_1 F_{21}]`, :math:`\ddot C = c_2 [l_0 F_{12}, l_1 F_{21}]`.

    Parameters
    ----------
    desired_distance : array-like, shape (3,)
        Desired :math:`y_{3:6} - y_{0:3}`.
    lf : array-like, shape (2,)
        Leader/follower weights.
    k, c1, c2 : float, optional
        Spring constant and scalings, >= 0.
    """

    required_n_dims = 6

    def __init__(self, desired_distance: npt.ArrayLike, lf: npt.ArrayLike, k: float = 1.0,
                 c1: float = 1.0, c2: float = 30.0) -> None:
        self.desired_distance = check_vector(desired_distance, "desired_distance", 3)
        self.lf = _check_lf(lf)
        self.k = check_positive(k, "k", allow_zero=True)
        self.c1 = check_positive(c1, "c1", allow_zero=True)
        self.c2 = check_positive(c2, "c2", allow_zero=True)
        self._args = {"desired_distance": self.desired_distance.tolist(), "lf": self.lf.tolist(),
                      "k": self.k, "c1": self.c1, "c2": self.c2}
        self._kernel_spec = (_kernels.COUPLING_POS3D, np.array(
            [*self.desired_distance, *self.lf, self.k, self.c1, self.c2]))

    @classmethod
    def _example_args(cls, rng: np.random.Generator) -> dict[str, Any]:
        return {"desired_distance": rng.normal(size=3).tolist(), "lf": [1.0, 0.5]}


def _obstacle_batch(y: npt.ArrayLike, yd: npt.ArrayLike, obstacle_position: npt.ArrayLike,
                    gamma: float, beta: float, n: int) -> np.ndarray:
    y = check_array(y, "y", None)
    yd = check_array(yd, "yd", None)
    if y.ndim == 0 or y.shape[-1] != n or y.shape != yd.shape:
        raise ValueError(
            f"`y` and `yd` must have the same shape (..., {n}); got {y.shape} and {yd.shape}")
    term = (CouplingTermObstacleAvoidance2D(obstacle_position, gamma, beta) if n == 2
            else CouplingTermObstacleAvoidance3D(obstacle_position, gamma, beta))
    kind, params = term._kernel_spec
    flat_y = np.ascontiguousarray(y.reshape(-1, n))
    flat_yd = np.ascontiguousarray(yd.reshape(-1, n))
    out = _kernels.evaluate_builtin_coupling_batch(kind, params, flat_y, flat_yd)[1]
    return out.reshape(y.shape)


def obstacle_avoidance_acceleration_2d(
    y: npt.ArrayLike, yd: npt.ArrayLike, obstacle_position: npt.ArrayLike,
    gamma: float = 1000.0, beta: float = 20.0 / math.pi,
) -> np.ndarray:
    """Obstacle-avoidance acceleration in 2-D for one or many states.

    Parameters
    ----------
    y, yd : array-like, shape (..., 2)
        Positions and velocities (any leading axes).
    obstacle_position : array-like, shape (2,)
    gamma, beta : float, optional
        See :class:`CouplingTermObstacleAvoidance2D`.

    Returns
    -------
    cdd : array, shape (..., 2)
    """
    return _obstacle_batch(y, yd, obstacle_position, gamma, beta, 2)


def obstacle_avoidance_acceleration_3d(
    y: npt.ArrayLike, yd: npt.ArrayLike, obstacle_position: npt.ArrayLike,
    gamma: float = 1000.0, beta: float = 20.0 / math.pi,
) -> np.ndarray:
    """Obstacle-avoidance acceleration in 3-D for one or many states (shape (..., 3)).

    See :func:`obstacle_avoidance_acceleration_2d`.
    """
    return _obstacle_batch(y, yd, obstacle_position, gamma, beta, 3)
