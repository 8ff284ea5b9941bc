"""A ProDMP over TCP poses (position and orientation) for the episodic envs and replanning.

:class:`~mp_gym.policies.ProDMP` (Li et al. 2023) is a ProDMP over a vector. A pose has a
unit quaternion, so :class:`PoseProDMP` runs one 6-D ProDMP per pose on the *chart*

.. math::

    x = [p,\\ r], \\qquad q = \\operatorname{Exp}(r) \\otimes q_{ref}, \\qquad
    r = \\operatorname{Log}(q \\otimes \\bar q_{ref}),

the position and the world-frame rotation vector of the orientation relative to a fixed
reference orientation :math:`q_{ref}` (the imitated goal orientation). Angular velocities map
through the left Jacobian of SO(3), :math:`\\omega = J_l(r)\\,\\dot r` (Barfoot, *State
Estimation for Robotics*, 2017, eq. 7.86; Solà et al., "A micro Lie theory for state estimation
in robotics", 2018, eq. 145), so a segment can start from a measured TCP pose *and* twist.

Why this chart and not a quaternion ProDMP: the ProDMP's closed form is that of a *linear*
ODE, :math:`y(t) = g + \\sum_i w_i \\Phi_i(t) + c_1 e^{rt} + c_2 t e^{rt}`, whose boundary
terms :math:`c_1, c_2` are what makes a replanned segment start exactly at the measured
position and velocity. The quaternion DMP of Ude et al. (2014) is nonlinear (its error
:math:`\\operatorname{Log}(g \\otimes \\bar q)` and the integration :math:`q \\leftarrow
\\operatorname{Exp}(\\Delta t\\,\\omega) \\otimes q`), so it has no such closed form and could
only be re-started by integrating. On the chart the ProDMP stays linear and closed-form; the
chart is smooth and one-to-one for rotations below π from :math:`q_{ref}` (the demonstrations
of every task stay within 1.31 rad of their goal orientation: the panel's 75° turn is the
largest), which :meth:`PoseProDMP.imitate` checks.

Several poses (``Y`` with 7 k columns) get one chart each and one ProDMP over 6 k dimensions
(dimensions are independent in a ProDMP: no coupling between the poses).
"""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence
from typing import Any, Self

import numpy as np
import numpy.typing as npt

from mp_gym._checks import check_array, check_positive
from mp_gym._episodic._theta_layout import PARTS, ThetaLayout
from mp_gym.policies._rotations import (
    quaternion_conjugate,
    quaternion_exp,
    quaternion_log,
    quaternion_product,
)

__all__ = ["PoseProDMP", "PoseProDMPSpace", "left_jacobian", "left_jacobian_inverse"]

_MAX_CHART_ANGLE = 0.9 * math.pi
"""Largest demonstrated angle from the reference orientation that the chart accepts."""
_ALPHA_Y = 25.0
"""Gain α_y of the transformation system (β_y = α_y / 4: the ProDMP's critical damping)."""
_RIDGE = 1e-8
"""Ridge coefficient of the imitation on unit-norm design columns (relative)."""


def _homogeneous(s: np.ndarray, r: float) -> tuple[np.ndarray, ...]:
    """Homogeneous solutions (n, 1) after the start, u1(0) = 1, u1'(0) = 0, u2(0) = 0,
    u2'(0) = 1, and their derivatives: u1 = e^{rs}(1 - rs), u2 = s e^{rs} (double root r)."""
    s = np.asarray(s, dtype=float)[:, None]
    e = np.exp(r * s)
    return e * (1.0 - r * s), s * e, -r * r * s * e, e * (1.0 + r * s)


@functools.lru_cache(maxsize=32)
def _grid_basis(tau: float, dt: float, n_weights: int, n: int) -> tuple[np.ndarray, np.ndarray]:
    """ProDMP particular solution on the grid ``dt * arange(n)`` (read-only arrays)."""
    from mp_gym.policies import ProDMP

    prodmp = ProDMP(1, tau, dt, n_weights, alpha_y=_ALPHA_Y, beta_y=_ALPHA_Y / 4.0)
    P, Pd = prodmp._particular(dt * np.arange(n))
    P.flags.writeable = Pd.flags.writeable = False
    return P, Pd


def _skew(r: np.ndarray) -> np.ndarray:
    out = np.zeros((*r.shape[:-1], 3, 3))
    out[..., 0, 1], out[..., 0, 2], out[..., 1, 2] = -r[..., 2], r[..., 1], -r[..., 0]
    out[..., 1, 0], out[..., 2, 0], out[..., 2, 1] = r[..., 2], -r[..., 1], r[..., 0]
    return out


def left_jacobian(r: npt.ArrayLike) -> np.ndarray:
    """Left Jacobian of SO(3) (..., 3, 3) at rotation vectors ``r`` (..., 3): ω = J_l(r) ṙ.

    .. math:: J_l(r) = I + \\frac{1 - \\cos\\phi}{\\phi^2}[r]_\\times
              + \\frac{\\phi - \\sin\\phi}{\\phi^3}[r]_\\times^2, \\quad \\phi = \\|r\\|

    (Barfoot 2017, eq. 7.86; the series 1/2 and 1/6 below 1e-6 rad).
    """
    r = np.asarray(r, dtype=float)
    phi = np.linalg.norm(r, axis=-1)[..., None, None]
    small = phi < 1e-6
    safe = np.where(small, 1.0, phi)
    a = np.where(small, 0.5 - phi**2 / 24.0, (1.0 - np.cos(safe)) / safe**2)
    b = np.where(small, 1.0 / 6.0 - phi**2 / 120.0, (safe - np.sin(safe)) / safe**3)
    k = _skew(r)
    return np.eye(3) + a * k + b * (k @ k)


def left_jacobian_inverse(r: npt.ArrayLike) -> np.ndarray:
    """Inverse of :func:`left_jacobian` (..., 3, 3): ṙ = J_l(r)⁻¹ ω (|r| < π).

    .. math:: J_l^{-1}(r) = I - \\tfrac12 [r]_\\times + \\Big(\\frac{1}{\\phi^2}
              - \\frac{1 + \\cos\\phi}{2\\phi\\sin\\phi}\\Big)[r]_\\times^2

    (Barfoot 2017, eq. 7.87; the series 1/12 below 1e-6 rad).
    """
    r = np.asarray(r, dtype=float)
    phi = np.linalg.norm(r, axis=-1)[..., None, None]
    small = phi < 1e-6
    safe = np.where(small, 1.0, phi)
    c = np.where(small, 1.0 / 12.0 + phi**2 / 720.0,
                 1.0 / safe**2 - (1.0 + np.cos(safe)) / (2.0 * safe * np.sin(safe)))
    k = _skew(r)
    return np.eye(3) - 0.5 * k + c * (k @ k)


class PoseProDMP:
    """The mean of a ProDMP over k TCP poses (7 k: position, quaternion wxyz per pose).

    Parameters
    ----------
    execution_time : float
        Duration τ (s) of the movement.
    dt : float
        Sample time (s) of :meth:`open_loop`.
    n_weights_per_dim : int
        Basis functions M per chart dimension (each dimension also has its goal).

    Attributes (after :meth:`imitate`)
    ----------------------------------
    weights : ndarray, shape (6 k (M + 1),)
        Per chart dimension ``[w_1..w_M, g]`` (the ProDMP's layout).
    q_ref : ndarray, shape (k, 4)
        Reference orientation of each chart (the imitated goal orientation).
    start_x, start_xd : ndarray, shape (6 k,)
        Chart state the open loop starts from (the demonstration's first sample).
    """

    def __init__(self, execution_time: float = 1.0, dt: float = 0.01,
                 n_weights_per_dim: int = 10) -> None:
        self.execution_time_ = check_positive(execution_time, "execution_time")
        self.dt = check_positive(dt, "dt")
        self.n_weights_per_dim = n_weights_per_dim

    # ------------------------------------------------------------------ chart
    def to_chart(self, Y: npt.ArrayLike) -> np.ndarray:
        """Poses (..., 7 k) -> chart coordinates (..., 6 k) ``[p, r]`` per pose."""
        Y = np.asarray(Y, dtype=float)
        P = Y.reshape(*Y.shape[:-1], self.n_poses, 7)
        r = quaternion_log(quaternion_product(P[..., 3:], quaternion_conjugate(self.q_ref)))
        return np.concatenate([P[..., :3], r], axis=-1).reshape(*Y.shape[:-1], 6 * self.n_poses)

    def from_chart(self, X: npt.ArrayLike) -> np.ndarray:
        """Chart coordinates (..., 6 k) -> poses (..., 7 k)."""
        X = np.asarray(X, dtype=float)
        C = X.reshape(*X.shape[:-1], self.n_poses, 6)
        q = quaternion_product(quaternion_exp(C[..., 3:]), self.q_ref)
        return np.concatenate([C[..., :3], q], axis=-1).reshape(*X.shape[:-1], 7 * self.n_poses)

    def chart_velocity(self, X: npt.ArrayLike, twist: npt.ArrayLike) -> np.ndarray:
        """Chart velocities (..., 6 k) of world-frame twists (..., 6 k: v, ω per pose) at X."""
        C = np.asarray(X, dtype=float).reshape(-1, self.n_poses, 6)
        V = np.asarray(twist, dtype=float).reshape(-1, self.n_poses, 6)
        rd = np.einsum("...ij,...j->...i", left_jacobian_inverse(C[..., 3:]), V[..., 3:])
        return np.concatenate([V[..., :3], rd], axis=-1).reshape(np.shape(twist))

    def twist(self, X: npt.ArrayLike, Xd: npt.ArrayLike) -> np.ndarray:
        """World-frame twists (..., 6 k) of chart velocities ``Xd`` at ``X`` (inverse map)."""
        C = np.asarray(X, dtype=float).reshape(-1, self.n_poses, 6)
        D = np.asarray(Xd, dtype=float).reshape(-1, self.n_poses, 6)
        w = np.einsum("...ij,...j->...i", left_jacobian(C[..., 3:]), D[..., 3:])
        return np.concatenate([D[..., :3], w], axis=-1).reshape(np.shape(Xd))

    # ------------------------------------------------------------------ learning
    def imitate(self, T: npt.ArrayLike, Y: npt.ArrayLike) -> Self:
        """Fit the ProDMP to one pose demonstration: times (n,) from 0, poses (n, 7 k).

        ``ValueError`` if an orientation strays 0.9 π or more from its goal orientation (the
        chart would not be one-to-one).
        """
        T = check_array(T, "T", (None,))
        Y = check_array(Y, "Y", (T.size, None))
        if Y.shape[1] % 7:
            raise ValueError(f"`Y` must have 7 k columns (a pose per arm); got {Y.shape[1]}")
        self.n_poses = Y.shape[1] // 7
        P = Y.reshape(T.size, self.n_poses, 7)
        self.q_ref = P[-1, :, 3:] / np.linalg.norm(P[-1, :, 3:], axis=-1, keepdims=True)
        X = self.to_chart(Y)
        angle = np.linalg.norm(X.reshape(T.size, self.n_poses, 6)[..., 3:], axis=-1).max()
        if angle >= _MAX_CHART_ANGLE:
            raise ValueError(f"the demonstration turns {angle:.3f} rad away from its goal "
                             f"orientation; the rotation-vector chart needs "
                             f"< {_MAX_CHART_ANGLE:.3f}")
        self.execution_time_ = float(T[-1])
        X_d = np.gradient(X, T, axis=0, edge_order=2)
        self.start_x, self.start_xd = X[0].copy(), X_d[0].copy()
        # the goal of every chart dimension is the demonstration's last sample (as a DMP's
        # imitation sets it), so that a contextual goal shifts the movement the way the DMPs'
        # does; fitting it as a free parameter gave an attractor 3 cm off the end (the goal
        # column is nearly collinear with the late basis functions) and a moved goal then
        # broke the movement (measured: 21 cm on the panel).
        # The weights: least squares on the closed form started from the demonstration's first
        # state, with unit-norm columns: the late basis functions act through z ≈ 0.01, so
        # the Gram matrix of the raw columns has a condition number of ~1e20 (measured,
        # pick-and-place, M = 40) and ProDMP.imitate's ridge on it fitted 14 mm off; scaled,
        # the relative ridge 1e-8 fits within 1 mm
        P, Pd = self._basis(T)
        u1, u2, _, _ = _homogeneous(T - T[0], self._rate())
        A = P - u1 * P[0] - u2 * Pd[0]
        goal = X[-1]
        rhs = X - u1 * X[0] - u2 * X_d[0] - A[:, -1:] * goal
        A = A[:, :-1]
        scale = 1.0 / np.maximum(np.linalg.norm(A, axis=0), 1e-300)
        As = A * scale
        gram = As.T @ As + _RIDGE * np.eye(As.shape[1])
        W = np.vstack([np.linalg.solve(gram, As.T @ rhs) * scale[:, None], goal])  # (M+1, 6k)
        self.weights = W.T.ravel()
        return self

    @property
    def n_weights(self) -> int:
        """Length of :attr:`weights` (6 k (M + 1))."""
        return self.weights.size

    def _goal_index(self) -> np.ndarray:
        m = self.n_weights_per_dim + 1
        return np.arange(6 * self.n_poses) * m + m - 1

    def configure(self, start_y: npt.ArrayLike | None = None,
                  goal_y: npt.ArrayLike | None = None,
                  start_yd: npt.ArrayLike | None = None) -> Self:
        """Set the start pose (7 k,), its twist (6 k,) and the goal (attractor) pose (7 k,)."""
        if start_y is not None:
            self.start_x = self.to_chart(check_array(start_y, "start_y", (7 * self.n_poses,)))
        if start_yd is not None:
            twist = check_array(start_yd, "start_yd", (6 * self.n_poses,))
            self.start_xd = self.chart_velocity(self.start_x, twist)
        if goal_y is not None:
            goal = check_array(goal_y, "goal_y", (7 * self.n_poses,))
            self.weights = self.weights.copy()
            self.weights[self._goal_index()] = self.to_chart(goal)
        return self

    @property
    def goal_y(self) -> np.ndarray:
        """The attractor pose (7 k,) the movement converges to."""
        return self.from_chart(self.weights[self._goal_index()])

    # ------------------------------------------------------------------ rollouts
    def _rate(self) -> float:
        return -_ALPHA_Y / (2.0 * self.execution_time_)  # the double root of the ODE

    def _basis(self, times: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Particular solution of every parameter at ``times``: positions and velocities
        (n, M + 1), the goal column last (shared cache: a pure function of τ and the grid)."""
        steps = np.rint(times / self.dt)
        if np.allclose(steps * self.dt, times, rtol=0.0, atol=1e-9) and steps.min() >= 0:
            # one grid per τ, its length rounded up to a power of two: the segments of one
            # episode share it (a grid per segment length recomputed the integrals per replan)
            n = 1 << int(steps.max()).bit_length()
            P, Pd = _grid_basis(self.execution_time_, self.dt, self.n_weights_per_dim, n)
            index = steps.astype(int)
            return P[index], Pd[index]
        from mp_gym.policies import ProDMP

        return ProDMP(1, self.execution_time_, self.dt, self.n_weights_per_dim,
                      alpha_y=_ALPHA_Y, beta_y=_ALPHA_Y / 4.0)._particular(times)

    def _rollout(self, times: np.ndarray, start_x: np.ndarray, start_xd: np.ndarray,
                 start_t: float) -> tuple[np.ndarray, np.ndarray]:
        """Chart positions and velocities (n, 6 k) at ``times`` of the ProDMP through
        ``(start_x, start_xd)`` at ``start_t`` (a time of ``times``' grid)."""
        P, Pd = self._basis(np.append(times, start_t))
        u1, u2, u1d, u2d = _homogeneous(times - start_t, self._rate())
        W = self.weights.reshape(6 * self.n_poses, self.n_weights_per_dim + 1).T
        pos_b = start_x - P[-1] @ W  # what the homogeneous part must supply at start_t
        vel_b = start_xd - Pd[-1] @ W
        X = P[:-1] @ W + u1 * pos_b + u2 * vel_b
        Xd = Pd[:-1] @ W + u1d * pos_b + u2d * vel_b
        return X, Xd

    def open_loop(self, run_t: float | None = None, coupling_term: Any = None
                  ) -> tuple[np.ndarray, np.ndarray]:
        """Times (n,) and poses (n, 7 k) from the configured start at 0 to ``run_t``
        (default τ); no coupling term (``coupling_term`` is accepted and ignored)."""
        run_t = self.execution_time_ if run_t is None else run_t
        times = self.dt * np.arange(round(run_t / self.dt) + 1)
        X, _ = self._rollout(times, self.start_x, self.start_xd, 0.0)
        return times, self.from_chart(X)

    def open_loop_twists(self, times: npt.ArrayLike) -> np.ndarray:
        """World-frame twists (n, 6 k) of the open loop (:meth:`open_loop`) at ``times``."""
        times = np.asarray(times, dtype=float)
        X, Xd = self._rollout(times, self.start_x, self.start_xd, 0.0)
        return self.twist(X, Xd)

    def segment(self, times: npt.ArrayLike, start_pose: npt.ArrayLike,
                start_twist: npt.ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """Replanned poses (n, 7 k) and twists (n, 6 k) at ``times`` (from ``times[0]``),
        starting at the given pose (7 k,) and world-frame twist (6 k,) at ``times[0]``:
        the ProDMP's boundary conditions (Li et al. 2023, eq. 12) at the replan time."""
        times = check_array(times, "times", (None,))
        x0 = self.to_chart(check_array(start_pose, "start_pose", (7 * self.n_poses,)))
        xd0 = self.chart_velocity(x0, check_array(start_twist, "start_twist",
                                                  (6 * self.n_poses,)))
        X, Xd = self._rollout(times, x0, xd0, float(times[0]))
        return self.from_chart(X), self.twist(X, Xd)

    def parameter_space(self, learn: Sequence[str] = PARTS, **kwargs: Any) -> PoseProDMPSpace:
        """θ of this primitive (θ = 0: its current weights, goal and duration)."""
        return PoseProDMPSpace(self, learn, **kwargs)


class PoseProDMPSpace(ThetaLayout):
    """θ = [weight offsets / scale (6 k M) | goal offset (6 k: 3 m + 3 rad per pose) |
    log duration scale (1)].

    The weight scale is the RMS of the imitated forcing weights of each chart dimension (at
    least 1e-3); the goal offset moves each attractor by a position and a world-frame rotation
    vector, :math:`q_g \\leftarrow \\operatorname{Exp}(\\Delta r) \\otimes q_g`. Attributes as
    :class:`~mp_gym.policies.ParameterSpace`: ``size``, ``lower``, ``upper``, ``names``,
    ``learn``, ``slices``, ``base_execution_time``.
    """

    def __init__(self, primitive: PoseProDMP, learn: Sequence[str] = PARTS, *,
                 weight_bound: float = 3.0, goal_bound: float = 0.1,
                 duration_bounds: tuple[float, float] = (0.5, 2.0)) -> None:
        self.base_weights = primitive.weights.copy()
        self.base_execution_time = primitive.execution_time_
        self.base_start_xd = primitive.start_xd.copy()
        self.n_poses = primitive.n_poses
        m = primitive.n_weights_per_dim
        W = self.base_weights.reshape(6 * self.n_poses, m + 1)[:, :m]
        self._forcing = (np.arange(W.shape[0])[:, None] * (m + 1) + np.arange(m)).ravel()
        rms = np.maximum(np.sqrt(np.mean(W**2, axis=1)), 1e-3)
        self.weight_scale = np.repeat(rms, m)
        sizes = {"weights": W.size, "goal": 6 * self.n_poses, "duration": 1}
        self._lay_out(learn, sizes, weight_bound, goal_bound, duration_bounds)

    def apply(self, primitive: PoseProDMP, theta: npt.ArrayLike) -> PoseProDMP:
        """Configure ``primitive`` with θ; returns it."""
        theta = check_array(theta, "theta", (self.size,))
        weights = self.base_weights.copy()
        primitive.execution_time_ = self.base_execution_time
        if "weights" in self.slices:
            weights[self._forcing] += self.weight_scale * theta[self.slices["weights"]]
        primitive.weights = weights
        if "goal" in self.slices:
            offset = theta[self.slices["goal"]].reshape(self.n_poses, 6)
            goal = primitive.goal_y.reshape(self.n_poses, 7)
            goal[:, :3] += offset[:, :3]
            goal[:, 3:] = quaternion_product(quaternion_exp(offset[:, 3:]), goal[:, 3:])
            primitive.configure(goal_y=goal.ravel())
        primitive.start_xd = self.base_start_xd.copy()
        if "duration" in self.slices:
            scale = math.exp(float(theta[self.slices["duration"]][0]))
            primitive.execution_time_ *= scale
            primitive.start_xd /= scale  # temporal scaling: the same path, slower
        return primitive
