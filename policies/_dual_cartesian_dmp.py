"""Dual-arm Cartesian DMP: two Cartesian DMPs in one 14-D state, optionally coupled."""

from __future__ import annotations

from typing import Any, Self

import numpy as np
import numpy.typing as npt

from mp_gym.policies._persistence import register_persistent
from mp_gym.policies._pose_dmp import PoseDMPBase, _advance_clock

__all__ = ["DualCartesianDMP"]


@register_persistent
class DualCartesianDMP(PoseDMPBase):
    r"""Dual Cartesian dynamical movement primitive (two arms, optionally coupled).

    The state is ``[pose_left, pose_right]`` (14: per arm ``x, y, z, qw, qx, qy, qz``), the
    velocity, acceleration and forcing term are 12-dimensional (per arm linear then angular
    velocity, base frame). Each arm follows the equations of :class:`CartesianDMP`, plus the
    coupling term :math:`(C, \dot C)` of the whole state (Gams et al. 2013) and a p-gain
    tracking term:

    .. math::

        \tau^2 \ddot y = \alpha_y \left(\beta_y e(g, y) - \tau \dot y
        - \underline{\beta_y e(g, y_0) z}\right) + f(z) + \dot C
        + k_p\, e(y, y_{measured}) / \Delta t, \qquad \dot y \mathrel{+}= C / \tau

    with :math:`e(a, b) = a - b` for positions and :math:`\operatorname{Log}(a \otimes \bar b)`
    for orientations. Smooth scaling uses the gain of each velocity dimension (the old
    library indexed ``beta_y`` with position indices, wrong with per-dimension gains).

    Integration (every name runs compiled code): ``"cython"`` (default), ``"python"``,
    ``"euler"``, ``"euler-cython"`` — semi-implicit Euler in sub-steps of ``int_dt``, the
    coupling evaluated once per sub-step on the full state, as in the old library;
    ``"rk4"``, ``"rk4-cython"`` — the positions take one classical RK4 step per ``dt`` and
    the orientations Euler sub-steps of ``int_dt``, with the coupling evaluated once at the
    start of the step and held over it.

    Parameters
    ----------
    execution_time : float, optional
        :math:`\tau` (s), > 0.
    dt : float, optional
        Time between :meth:`step` calls, > 0.
    n_weights_per_dim : int, optional
        Basis functions per velocity dimension, >= 2.
    int_dt : float, optional
        Euler sub-step, > 0.
    p_gain : float, optional
        Gain :math:`k_p \ge 0` of the tracking term.
    smooth_scaling : bool, optional
        Interpolate between the old and the new goal scaling.
    alpha_y, beta_y : float or array-like, shape (12,), optional
        Gains per velocity dimension, > 0.

    Notes
    -----
    Differences from ``movement_primitives.dmp.DualCartesianDMP`` (0.9.1): built-in coupling
    terms run inside the compiled step (50–500× faster per step), per-dimension smooth scaling
    is correct, quaternions are validated, ``open_loop`` samples :func:`time_grid`, and
    ``imitate`` returns ``self``.

    References
    ----------
    Gams, A., Nemec, B., Ijspeert, A. J., Ude, A. (2013). Coupling movement primitives:
    interaction with the environment and bimanual tasks. IEEE Transactions on Robotics
    30(4), 816–830.

    Ude, A., Nemec, B., Petrič, T., Morimoto, J. (2014). Orientation in Cartesian space
    dynamic movement primitives. ICRA, 2997–3004.

    Examples
    --------
    >>> import numpy as np
    >>> from mp_gym.policies import (CouplingTermDualCartesianDistance, DualCartesianDMP,
    ...                              panel_rotation_demo)
    >>> T, Y = panel_rotation_demo(0.5, [0.5, 0, 0.4, 1, 0, 0, 0],
    ...                            [0.5, 0, 0.6, 0.8, 0, 0, 0.6], 1.0, 0.01)
    >>> dmp = DualCartesianDMP(execution_time=1.0, dt=0.01).imitate(T, Y)
    >>> coupling = CouplingTermDualCartesianDistance(0.5, lf=(1.0, 1.0))
    >>> T2, Y2 = dmp.open_loop(coupling_term=coupling)
    >>> Y2.shape
    (101, 14)
    >>> bool(np.all(np.abs(np.linalg.norm(Y2[:, :3] - Y2[:, 7:10], axis=1) - 0.5) < 0.01))
    True
    """

    _n_arms = 2
    _default_step_function = "cython"

    def __init__(
        self,
        execution_time: float = 1.0,
        dt: float = 0.01,
        n_weights_per_dim: int = 10,
        int_dt: float = 0.001,
        p_gain: float = 0.0,
        smooth_scaling: bool = False,
        alpha_y: Any = 25.0,
        beta_y: Any = 6.25,
    ) -> None:
        super().__init__(execution_time, dt, n_weights_per_dim, int_dt, p_gain, smooth_scaling,
                         alpha_y, beta_y)

    def step(
        self,
        last_y: npt.ArrayLike,
        last_yd: npt.ArrayLike,
        coupling_term: Any = None,
        step_function: str | None = None,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Advance the primitive by ``dt_`` starting from the given (measured) state.

        As in the old library, the state is *overwritten* with ``(last_y, last_yd)`` before
        integrating; the p-gain term acts on the difference between the primitive's previous
        state and ``last_y`` (zero when the returned state is fed back, so stepwise execution
        reproduces :meth:`open_loop`). The first call after construction or :meth:`reset`
        starts at time 0 with the start state as the previous state.

        Parameters
        ----------
        last_y : array-like, shape (14,)
            ``[pose_left, pose_right]`` with unit quaternions.
        last_yd : array-like, shape (12,)
            Velocities.
        coupling_term : object, optional
            A dual coupling term (compiled) or any object with
            ``coupling(y (14,), yd (12,)) -> (cd (12,), cdd (12,))`` (called back).
        step_function : str, optional
            ``"cython"`` (default), ``"python"``, ``"euler"``, ``"euler-cython"``, ``"rk4"``,
            ``"rk4-cython"``; see the class description.

        Returns
        -------
        y : ndarray, shape (14,)
        yd : ndarray, shape (12,)
        """
        return self._step(last_y, last_yd, coupling_term, step_function)

    def open_loop(
        self,
        run_t: float | None = None,
        coupling_term: Any = None,
        step_function: str | None = None,
        *,
        return_velocities: bool = False,
    ) -> tuple[np.ndarray, np.ndarray] | tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Roll out from the start state without feedback.

        Parameters
        ----------
        run_t : float, optional
            Duration, default ``execution_time_``; may be longer or shorter.
        coupling_term, step_function
            See :meth:`step`.
        return_velocities : bool, optional
            Also return the velocities.

        Returns
        -------
        T : ndarray, shape (n_steps,)
        Y : ndarray, shape (n_steps, 14)
        Yd : ndarray, shape (n_steps, 12)
            Only with ``return_velocities``.
        """
        result = self._open_loop(run_t, coupling_term, step_function, return_velocities)
        _advance_clock(coupling_term, float(result[0][-1]))
        return result

    def imitate(
        self,
        T: npt.ArrayLike,
        Y: npt.ArrayLike,
        regularization_coefficient: float = 0.0,
        allow_final_velocity: bool = False,
    ) -> Self:
        """Learn the weights of both arms and set start and goal from one demonstration.

        Each arm is imitated as in :meth:`CartesianDMP.imitate`.

        Parameters
        ----------
        T : array-like, shape (n_steps,)
            Strictly increasing times (never modified).
        Y : array-like, shape (n_steps, 14)
            ``[pose_left, pose_right]`` per step (never modified).
        regularization_coefficient : float, optional
            Ridge coefficient :math:`\\lambda \\ge 0`.
        allow_final_velocity : bool, optional
            Keep the demonstrated final velocity.

        Returns
        -------
        self
        """
        return self._imitate(T, Y, regularization_coefficient, allow_final_velocity)

    def _constructor_args(self) -> dict[str, Any]:
        return {**super()._constructor_args(), "p_gain": self.p_gain}

    @classmethod
    def _example(cls, rng: np.random.Generator) -> DualCartesianDMP:
        from mp_gym.policies._pose import panel_rotation_demo, quaternion_exp

        goal = np.hstack(([0.5, 0.0, 0.5], quaternion_exp(rng.normal(size=3) * 0.5)))
        T, Y = panel_rotation_demo(0.4, [0.5, 0, 0.4, 1, 0, 0, 0], goal, 1.0, 0.02)
        return cls(execution_time=1.0, dt=0.02, n_weights_per_dim=8).imitate(T, Y)
