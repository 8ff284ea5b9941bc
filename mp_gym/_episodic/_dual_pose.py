"""Dual-arm ProMP and ProDMP: one primitive on the absolute frame, the relative pose held.

The ProMP and the ProDMP have no online coupling term (the DualCartesianDMP's
:class:`~mp_gym.policies.CouplingTermDualCartesianPose` is a spring on the relative pose
inside the integration). Run per arm, they would keep the relative pose of the two hands only
as well as the imitation generalises: changing the panel width moves both starts and goals,
and the blend between them leaves the circle of the turning panel (about 1.5 cm per hand at
mid-turn for a 0.1 m width change and a 90° turn, a 3 cm squeeze of a rigid panel).

:class:`DualPosePrimitive` uses the cooperative task space of two arms (Chiacchio, Chiaverini
and Siciliano, "Direct and inverse kinematics for coordinated motion tasks of a two-manipulator
system", J. Dyn. Sys. Meas. Control 118(4), 1996): an *absolute* frame (position the midpoint
of the two TCPs, orientation the left TCP's) and the *relative* pose of the right TCP in the
left TCP's frame,

.. math::

    p_a = \\tfrac12 (p_l + p_r),\\quad q_a = q_l,\\qquad
    p_{rel} = R_l^\\top (p_r - p_l),\\quad q_{rel} = \\bar q_l \\otimes q_r,

and back: :math:`p_{l,r} = p_a \\mp \\tfrac12 R_a p_{rel}`, :math:`q_l = q_a`,
:math:`q_r = q_a \\otimes q_{rel}`. The primitive (a :class:`PoseProMP` or a
:class:`PoseProDMP`) imitates and generalises the absolute frame; the relative pose is the one
of the context's start (the grasp of that panel width) plus θ's relative offset, blended in
with the minimum-jerk phase of the movement. What is lost against the coupled DMP: relative
*motion* of the hands (none in a rigid two-hand grasp) and the spring's correction of a
disturbed relative pose (the relative pose is exact by construction instead).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, Self

import numpy as np
import numpy.typing as npt

from mp_gym._checks import check_array
from mp_gym._episodic._prodmp_pose import PoseProDMP
from mp_gym._episodic._promp_pose import PoseProMP
from mp_gym.policies._rotations import (
    minimum_jerk,
    quaternion_conjugate,
    quaternion_exp,
    quaternion_product,
)

__all__ = ["DualPosePrimitive", "DualPoseProDMP", "DualPoseProMP", "DualPoseSpace",
           "absolute_relative", "absolute_twist", "hand_poses"]

PARTS = ("weights", "goal", "duration")


def _rotate(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Rotate vectors (..., 3) by unit quaternions (..., 4)."""
    qv = np.concatenate([np.zeros((*v.shape[:-1], 1)), v], axis=-1)
    return quaternion_product(quaternion_product(q, qv), quaternion_conjugate(q))[..., 1:]


def absolute_relative(Y: npt.ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    """Hand pose pairs (..., 14) -> absolute frame (..., 7) and relative pose (..., 7)."""
    Y = np.asarray(Y, dtype=float)
    left, right = Y[..., :7], Y[..., 7:]
    absolute = np.concatenate([0.5 * (left[..., :3] + right[..., :3]), left[..., 3:]], axis=-1)
    q_inv = quaternion_conjugate(left[..., 3:])
    relative = np.concatenate([_rotate(q_inv, right[..., :3] - left[..., :3]),
                               quaternion_product(q_inv, right[..., 3:])], axis=-1)
    return absolute, relative


def hand_poses(absolute: npt.ArrayLike, relative: npt.ArrayLike) -> np.ndarray:
    """Absolute frames (..., 7) and relative poses (..., 7) -> hand pose pairs (..., 14)."""
    absolute = np.asarray(absolute, dtype=float)
    relative = np.broadcast_to(np.asarray(relative, dtype=float), absolute.shape)
    half = 0.5 * _rotate(absolute[..., 3:], relative[..., :3])
    left = np.concatenate([absolute[..., :3] - half, absolute[..., 3:]], axis=-1)
    right = np.concatenate([absolute[..., :3] + half,
                            quaternion_product(absolute[..., 3:], relative[..., 3:])], axis=-1)
    return np.concatenate([left, right], axis=-1)


def absolute_twist(tcp: np.ndarray) -> np.ndarray:
    """World-frame twist (6,) of the absolute frame from measured TCP states (2, 13):
    the mean linear velocity and the left TCP's angular velocity."""
    return np.concatenate([0.5 * (tcp[0, 7:10] + tcp[1, 7:10]), tcp[0, 10:13]])


class DualPosePrimitive:
    """A pose primitive on the absolute frame of two hands, with the relative pose held
    (module docstring). Subclasses set :attr:`base_class`.

    Parameters
    ----------
    execution_time, dt, n_weights_per_dim
        As for the base class.
    """

    base_class: type = PoseProDMP

    def __init__(self, execution_time: float = 1.0, dt: float = 0.01,
                 n_weights_per_dim: int = 10) -> None:
        self.base = self.base_class(execution_time, dt, n_weights_per_dim)
        self.relative = np.array([0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0])
        self.relative_offset = np.zeros(6)

    @property
    def execution_time_(self) -> float:
        """Duration τ (s) of the movement (settable: θ's duration scale)."""
        return self.base.execution_time_

    @execution_time_.setter
    def execution_time_(self, value: float) -> None:
        self.base.execution_time_ = value

    def imitate(self, T: npt.ArrayLike, Y: npt.ArrayLike) -> Self:
        """Imitate the absolute frame of a demonstration (n,), (n, 14); the relative pose is
        its first sample's."""
        Y = check_array(Y, "Y", (None, 14))
        absolute, relative = absolute_relative(Y)
        self.base.imitate(T, absolute)
        self.relative = relative[0].copy()
        return self

    def configure(self, start_y: npt.ArrayLike | None = None,
                  goal_y: npt.ArrayLike | None = None) -> Self:
        """Start pair (14,) (absolute start and the held relative pose) and goal pair (14,)
        (its absolute frame)."""
        if start_y is not None:
            absolute, relative = absolute_relative(check_array(start_y, "start_y", (14,)))
            self.base.configure(start_y=absolute)
            self.relative = relative
        if goal_y is not None:
            self.base.configure(goal_y=absolute_relative(check_array(goal_y, "goal_y",
                                                                     (14,)))[0])
        return self

    @property
    def goal_y(self) -> np.ndarray:
        """Goal pair (14,): the base primitive's goal with the held relative pose."""
        return hand_poses(self.base.goal_y, self._relative(np.array([np.inf]))[0])

    def _relative(self, times: np.ndarray) -> np.ndarray:
        s = minimum_jerk(np.asarray(times) / self.execution_time_)[0][:, None]
        position = self.relative[:3] + s * self.relative_offset[:3]
        turn = quaternion_exp(s * self.relative_offset[3:])
        return np.concatenate([position, quaternion_product(self.relative[3:], turn)], axis=-1)

    def open_loop(self, run_t: float | None = None, coupling_term: Any = None
                  ) -> tuple[np.ndarray, np.ndarray]:
        """Times (n,) and hand pose pairs (n, 14) (no coupling term: the relative pose is
        held by construction; ``coupling_term`` is accepted and ignored)."""
        times, absolute = self.base.open_loop(run_t)
        return times, hand_poses(absolute, self._relative(times))

    def open_loop_twists(self, times: npt.ArrayLike) -> np.ndarray:
        """Absolute-frame twists (n, 6) of the open loop at ``times`` (PoseProDMP base)."""
        return self.base.open_loop_twists(times)

    def segment(self, times: npt.ArrayLike, tcp: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Replanned hand pose pairs (n, 14) and absolute-frame twists (n, 6) from the measured
        TCP states ``tcp`` (2, 13) at ``times[0]`` (only with a :class:`PoseProDMP` base)."""
        times = np.asarray(times, dtype=float)
        absolute = absolute_relative(np.concatenate([tcp[0, :7], tcp[1, :7]]))[0]
        poses, twists = self.base.segment(times, absolute, absolute_twist(tcp))
        return hand_poses(poses, self._relative(times)), twists

    def parameter_space(self, learn: Sequence[str] = PARTS, **kwargs: Any) -> DualPoseSpace:
        """θ of this primitive (θ = 0: its current weights, goals, relative pose, duration)."""
        return DualPoseSpace(self, learn, **kwargs)


class DualPoseProDMP(DualPosePrimitive):
    """:class:`DualPosePrimitive` with a :class:`PoseProDMP` on the absolute frame."""

    base_class = PoseProDMP


class DualPoseProMP(DualPosePrimitive):
    """:class:`DualPosePrimitive` with a :class:`PoseProMP` (mean) on the absolute frame."""

    base_class = PoseProMP


class DualPoseSpace:
    """θ = [base weights | goal: absolute offset (6) + relative offset (6) | log duration].

    The absolute part is the base primitive's (weights and goal offset as in its own space);
    the relative offset (3 m in the left TCP frame, 3 rad) is blended in over the movement with
    the minimum-jerk phase. 12 goal entries, as for the other dual-arm primitives (6 per arm).
    """

    def __init__(self, primitive: DualPosePrimitive, learn: Sequence[str] = PARTS,
                 **kwargs: Any) -> None:
        self.base_space = primitive.base.parameter_space(learn, **kwargs)
        self.learn = self.base_space.learn
        self.base_execution_time = self.base_space.base_execution_time
        self.base_relative_offset = primitive.relative_offset.copy()
        self.slices, self.names, offset = {}, [], 0
        lower, upper = [], []
        for part in self.learn:
            index = self.base_space.slices[part]
            size = (index.stop - index.start) * (2 if part == "goal" else 1)
            self.slices[part] = slice(offset, offset + size)
            offset += size
            lo, hi = self.base_space.lower[index], self.base_space.upper[index]
            lower += list(np.tile(lo, 2) if part == "goal" else lo)
            upper += list(np.tile(hi, 2) if part == "goal" else hi)
            names = self.base_space.names[index]
            self.names += (([f"goal_absolute[{i}]" for i in range(6)]
                            + [f"goal_relative[{i}]" for i in range(6)])
                           if part == "goal" else names)
        self.size = offset
        self.lower, self.upper = np.array(lower), np.array(upper)

    def apply(self, primitive: DualPosePrimitive, theta: npt.ArrayLike) -> DualPosePrimitive:
        """Configure ``primitive`` with θ; returns it."""
        theta = check_array(theta, "theta", (self.size,))
        base_theta = np.zeros(self.base_space.size)
        primitive.relative_offset = self.base_relative_offset.copy()
        for part in self.learn:
            values = theta[self.slices[part]]
            if part == "goal":
                primitive.relative_offset = primitive.relative_offset + values[6:]
                values = values[:6]
            base_theta[self.base_space.slices[part]] = values
        self.base_space.apply(primitive.base, base_theta)
        return primitive
