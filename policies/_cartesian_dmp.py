"""Cartesian DMP: position and unit-quaternion orientation (Ude et al. 2014)."""

from __future__ import annotations

from typing import Any, Self

import numpy as np
import numpy.typing as npt

from mp_gym._checks import check_real
from mp_gym.policies._base import check_gains, resolve_step_function
from mp_gym.policies._canonical_system import phase
from mp_gym.policies._forcing_term import ForcingTerm
from mp_gym.policies._imitation import check_demonstration, ridge_regression
from mp_gym.policies._persistence import register_persistent
from mp_gym.policies._pose import check_quaternions
from mp_gym.policies._pose_dmp import _QUATERNION_STEP_FUNCTIONS, PoseDMPBase, quaternion_forces

__all__ = ["CartesianDMP", "dmp_quaternion_imitation"]


def dmp_quaternion_imitation(
    T: npt.ArrayLike, Y: npt.ArrayLike, n_weights_per_dim: int,
    regularization_coefficient: float, alpha_y: Any, beta_y: Any, overlap: float,
    alpha_z: float, allow_final_velocity: bool, smooth_scaling: bool = False,
) -> tuple[np.ndarray, ...]:
    """Weights and meta-parameters of a quaternion DMP fitted to one orientation trajectory.

    The orientation half of :meth:`CartesianDMP.imitate` as a function, with the
    signature of ``movement_primitives.dmp._cartesian_dmp.dmp_quaternion_imitation``.

    Parameters
    ----------
    T : array-like, shape (n_steps,)
        Strictly increasing times.
    Y : array-like, shape (n_steps, 4)
        Unit quaternions (w, x, y, z).
    n_weights_per_dim : int
    regularization_coefficient : float
        Ridge coefficient >= 0.
    alpha_y, beta_y : float or array-like, shape (3,)
    overlap, alpha_z : float
        Of the forcing term (see :class:`ForcingTerm`).
    allow_final_velocity, smooth_scaling : bool

    Returns
    -------
    weights : array, shape (3, n_weights_per_dim)
    start_y : array, shape (4,)
    start_yd, start_ydd : array, shape (3,)
    goal_y : array, shape (4,)
    goal_yd, goal_ydd : array, shape (3,)
    """
    regularization_coefficient = check_real(regularization_coefficient,
                                            "regularization_coefficient")
    if regularization_coefficient < 0.0:  # the peer's words first
        raise ValueError("Regularization coefficient must be >= 0! "
                         f"`regularization_coefficient` got {regularization_coefficient}")
    T, Q = check_demonstration(T, Y, 4, hint="(qw, qx, qy, qz)")
    Q = check_quaternions(Q, "Y")
    alpha, beta = check_gains(alpha_y, 3, "alpha_y"), check_gains(beta_y, 3, "beta_y")
    forcing_term = ForcingTerm(3, n_weights_per_dim, T[-1], T[0], overlap, alpha_z)
    z = phase(T, forcing_term.alpha_z, T[-1], T[0])[:, np.newaxis]
    F, Qd, Qdd = quaternion_forces(T, Q, alpha, beta, z, allow_final_velocity, smooth_scaling)
    weights = ridge_regression(forcing_term.design_matrix(T), F, regularization_coefficient)
    return weights, Q[0].copy(), Qd[0], Qdd[0], Q[-1].copy(), Qd[-1], Qdd[-1]


@register_persistent
class CartesianDMP(PoseDMPBase):
    r"""Cartesian dynamical movement primitive: a position DMP and a quaternion DMP.

    The state is the pose ``(x, y, z, qw, qx, qy, qz)`` (7), the velocity, acceleration and
    forcing term are 6-dimensional (linear and angular, base frame). The position follows
    the DMP transformation system; the orientation :math:`q` follows (Ude et al. 2014,
    eq. 16; smooth-scaling term of Pastor et al. 2009 underlined)

    .. math::

        \tau^2 \dot\omega = \alpha_y \left(\beta_y \operatorname{Log}(g \otimes \bar q)
        - \tau \omega - \underline{\beta_y \operatorname{Log}(g \otimes \bar q_0) z}\right)
        + f(z), \qquad q \leftarrow \operatorname{Exp}(\Delta t\, \omega) \otimes q

    where :math:`\operatorname{Log}` is the rotation vector taking the short way, so a sign
    flip of any quaternion (demonstration, goal or state) changes nothing. The quaternion is
    renormalised after every sub-step and stays unit to 1e-12.

    Integration: the position uses ``step_function`` (``"rk4"`` — one classical step per
    ``dt``, the default — or ``"euler"``, semi-implicit with sub-steps of ``int_dt``); the
    orientation always uses semi-implicit Euler sub-steps of ``int_dt`` on the unit sphere
    (as in the old library, whose quaternion step functions are Euler only). ``"cython"`` and
    ``"python"`` select Euler for the position too. Every name runs compiled code.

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
    smooth_scaling : bool, optional
        Interpolate between the old and the new goal scaling (no jump when the goal moves).
    alpha_y, beta_y : float or array-like, shape (6,), optional
        Gains per velocity dimension (position then orientation), > 0.

    Notes
    -----
    Differences from ``movement_primitives.dmp.CartesianDMP`` (0.9.1): ``n_weights`` exists,
    ``imitate`` returns ``self``, quaternions are validated (zero or non-unit ones raise
    ``ValueError``), ``open_loop`` samples the time grid of :func:`time_grid`, and a coupling
    term acts on the position only (it receives ``y[:3], yd[:3]`` and returns 3-vectors; the
    old library also passed the quaternion to it, which fails for every coupling term it
    ships). Python coupling terms are called back from the compiled step. The position RK4 is
    the one of :class:`DMP` (forcing term at the stage times; the old library's is one step
    late), and the orientation matches the old library's Python quaternion step (its Cython
    one drifts from it by up to ~1e-2 on large rotations).

    References
    ----------
    Ude, A., Nemec, B., Petrič, T., Morimoto, J. (2014). Orientation in Cartesian space
    dynamic movement primitives. ICRA, 2997–3004.

    Pastor, P., Hoffmann, H., Asfour, T., Schaal, S. (2009). Learning and generalization of
    motor skills by learning from demonstration. ICRA, 763–768.

    Examples
    --------
    >>> import numpy as np
    >>> from mp_gym.policies import minimum_jerk_pose_trajectory
    >>> T, Y = minimum_jerk_pose_trajectory([0, 0, 0, 1, 0, 0, 0],
    ...                                     [0.3, 0.1, 0.2, 0, 0, 0, 1], 1.0, 0.01)
    >>> dmp = CartesianDMP(execution_time=1.0, dt=0.01, n_weights_per_dim=10).imitate(T, Y)
    >>> T2, Y2 = dmp.open_loop()
    >>> Y2.shape, dmp.n_weights
    ((101, 7), 60)
    >>> bool(np.abs(Y2[:, :3] - Y[:, :3]).max() < 0.01)
    True
    """

    _n_arms = 1
    _default_step_function = "rk4"

    def __init__(
        self,
        execution_time: float = 1.0,
        dt: float = 0.01,
        n_weights_per_dim: int = 10,
        int_dt: float = 0.001,
        smooth_scaling: bool = False,
        alpha_y: Any = 25.0,
        beta_y: Any = 6.25,
    ) -> None:
        super().__init__(execution_time, dt, n_weights_per_dim, int_dt, 0.0, smooth_scaling,
                         alpha_y, beta_y)

    def step(
        self,
        last_y: npt.ArrayLike,
        last_yd: npt.ArrayLike,
        coupling_term: Any = None,
        step_function: str | None = None,
        quaternion_step_function: str | None = None,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Advance the primitive by ``dt_`` starting from the given state.

        As in the old library, the Cartesian DMPs *overwrite* their state with the passed
        one: integration starts from ``(last_y, last_yd)``, so feeding back the returned
        state reproduces :meth:`open_loop` and feeding back a measured state closes the loop.
        (:class:`DMP` instead keeps its own state and uses ``last_y`` only for the p-gain.)
        The first call after construction or :meth:`reset` also starts at time 0.

        Parameters
        ----------
        last_y : array-like, shape (7,)
            Pose ``(x, y, z, qw, qx, qy, qz)``, unit quaternion.
        last_yd : array-like, shape (6,)
            Linear and angular velocity.
        coupling_term : object, optional
            ``coupling(y, yd) -> (cd, cdd)`` on the position (3-vectors).
        step_function : str, optional
            Position integrator: ``"rk4"`` (default), ``"euler"``, ``"rk4-cython"``,
            ``"euler-cython"``, ``"cython"``, ``"python"`` (the last two: Euler).
        quaternion_step_function : str, optional
            ``"cython"`` or ``"python"``; both run the compiled Euler integrator
            (accepted for compatibility).

        Returns
        -------
        y : ndarray, shape (7,)
        yd : ndarray, shape (6,)
        """
        _check_quaternion_step_function(quaternion_step_function)
        return self._step(last_y, last_yd, coupling_term, step_function)

    def open_loop(
        self,
        run_t: float | None = None,
        coupling_term: Any = None,
        step_function: str | None = None,
        quaternion_step_function: str | None = None,
        *,
        return_velocities: bool = False,
    ) -> tuple[np.ndarray, np.ndarray] | tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Roll out from the start state without feedback.

        Parameters
        ----------
        run_t : float, optional
            Duration, default ``execution_time_``; may be longer or shorter.
        coupling_term, step_function, quaternion_step_function
            See :meth:`step`.
        return_velocities : bool, optional
            Also return the velocities.

        Returns
        -------
        T : ndarray, shape (n_steps,)
            Times of :func:`~mp_gym.policies.time_grid` (the same as repeated ``step``).
        Y : ndarray, shape (n_steps, 7)
        Yd : ndarray, shape (n_steps, 6)
            Only with ``return_velocities``.
        """
        _check_quaternion_step_function(quaternion_step_function)
        return self._open_loop(run_t, coupling_term, step_function, return_velocities)

    def imitate(
        self,
        T: npt.ArrayLike,
        Y: npt.ArrayLike,
        regularization_coefficient: float = 0.0,
        allow_final_velocity: bool = False,
    ) -> Self:
        r"""Learn the weights and set start and goal from one pose trajectory.

        Position forces as for :meth:`DMP.imitate`; orientation forces

        .. math::

            f_t = \tau^2 \dot\omega_t - \alpha_y \left(\beta_y \operatorname{Log}(g \otimes
            \bar q_t) - \tau \omega_t - \underline{\beta_y \operatorname{Log}(g \otimes
            \bar q_0) z_t}\right)

        with :math:`\omega_t = \operatorname{Log}(q_{t+1} \otimes \bar q_{t-1}) /
        (t_{t+1} - t_{t-1})` (short way: sign flips between samples are harmless) and
        :math:`\dot\omega` by central differences; the final velocity is zeroed unless
        ``allow_final_velocity``, the final acceleration always.

        Parameters
        ----------
        T : array-like, shape (n_steps,)
            Strictly increasing times (never modified).
        Y : array-like, shape (n_steps, 7)
            Poses with w-first unit quaternions (never modified).
        regularization_coefficient : float, optional
            Ridge coefficient :math:`\lambda \ge 0`.
        allow_final_velocity : bool, optional
            Keep the demonstrated final velocity.

        Returns
        -------
        self
        """
        return self._imitate(T, Y, regularization_coefficient, allow_final_velocity)

    @property
    def forcing_term_pos(self) -> ForcingTerm:
        """Forcing term of the position (3 rows; its weights are a view), for compatibility."""
        return self._forcing_rows(slice(0, 3))

    @property
    def forcing_term_rot(self) -> ForcingTerm:
        """Forcing term of the orientation (3 rows; weights are a view), for compatibility."""
        return self._forcing_rows(slice(3, 6))

    def _forcing_rows(self, rows: slice) -> ForcingTerm:
        ft = self.forcing_term
        part = ForcingTerm(3, ft.n_weights_per_dim, ft.goal_t, ft.start_t, ft.overlap,
                           ft.alpha_z)
        part.weights_ = ft.weights_[rows]
        return part

    @classmethod
    def _example(cls, rng: np.random.Generator) -> CartesianDMP:
        from mp_gym.policies._pose import minimum_jerk_pose_trajectory, quaternion_exp

        goal = np.hstack((rng.normal(size=3) * 0.2, quaternion_exp(rng.normal(size=3))))
        T, Y = minimum_jerk_pose_trajectory([0, 0, 0, 1, 0, 0, 0], goal, 1.0, 0.02)
        return cls(execution_time=1.0, dt=0.02, n_weights_per_dim=8).imitate(T, Y)


def _check_quaternion_step_function(name: str | None) -> None:
    # accepted for compatibility: every name runs the compiled Euler orientation integrator
    if name is not None:
        resolve_step_function(name, _QUATERNION_STEP_FUNCTIONS, "quaternion_step_function")
