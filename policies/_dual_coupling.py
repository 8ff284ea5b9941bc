"""Coupling terms of the dual-arm Cartesian DMP (Gams et al. 2013), evaluated in C."""

from __future__ import annotations

import abc
from typing import Any

import numpy as np
import numpy.typing as npt

from mp_gym._checks import check_array, check_positive, check_real
from mp_gym.errors import NotImitatedError
from mp_gym.policies import _cartesian_kernels
from mp_gym.policies._imitation import check_demonstration
from mp_gym.policies._persistence import Persistent, register_persistent
from mp_gym.policies._pose import (
    _make_continuous,
    check_quaternions,
    relative_pose,
    transforms_to_poses,
)

__all__ = [
    "CouplingTermDualCartesianDistance",
    "CouplingTermDualCartesianPose",
    "CouplingTermDualCartesianTrajectory",
]


def _check_lf(lf: Any) -> np.ndarray:
    lf = check_array(lf, "lf", (2,), hint="(weight of the left arm, weight of the right arm)")
    if np.any(lf < 0.0):
        raise ValueError(f"`lf` must be >= 0 (leader 0, follower 1); got {lf.tolist()}")
    return lf


class _DualCoupling(Persistent):
    """Shared parameter handling: public attributes are validated and compiled on change."""

    required_n_dims = 14
    _kind = 0
    _fields: tuple[str, ...] = ()
    _init_args: tuple[str, ...] = ()  # constructor arguments, stored as attributes

    # -- persistence protocol (see mp_gym.policies._persistence) --------------------------
    def _constructor_args(self) -> dict[str, Any]:
        args = {}
        for name in self._init_args:
            value = getattr(self, name)
            args[name] = value.tolist() if isinstance(value, np.ndarray) else value
        return args

    def _state(self) -> dict[str, Any]:
        return {}

    def _restore_state(self, state: dict[str, Any]) -> None:
        return None

    def _rollout(self) -> np.ndarray:
        """Coupling at fixed dual states (used by the persistence round-trip test)."""
        half = np.sqrt(0.5)
        y = np.array([0.4, 0.2, 0.3, 1.0, 0.0, 0.0, 0.0, 0.45, -0.2, 0.25, half, 0.0, 0.0, half])
        yd = np.linspace(-0.3, 0.3, 12)
        return np.hstack(self.coupling(y, yd))

    def __setattr__(self, name: str, value: Any) -> None:
        super().__setattr__(name, value)
        if name in self._fields and all(hasattr(self, f) for f in self._fields):
            super().__setattr__("_params", self._compile())

    @abc.abstractmethod
    def _compile(self) -> np.ndarray | None:
        """The kernel parameters of the current attributes."""

    def _set_spring(self, lf: Any, couple_position: bool, couple_orientation: bool, k: float,
                    c1: float, c2: float) -> None:
        """Validate and set the leader/follower weights and gains of the pose spring."""
        self.lf = _check_lf(lf)
        self.couple_position = bool(couple_position)
        self.couple_orientation = bool(couple_orientation)
        self.k = check_real(k, "k")
        self.c1 = check_real(c1, "c1")
        self.c2 = check_positive(c2, "c2", allow_zero=True)

    def _gains(self) -> list[float]:
        # lf0, lf1, couple_position, couple_orientation, k, c1, c2 (the kernel's layout)
        lf = _check_lf(self.lf)
        return [lf[0], lf[1], float(bool(self.couple_position)),
                float(bool(self.couple_orientation)), check_real(self.k, "k"),
                check_real(self.c1, "c1"), check_positive(self.c2, "c2", allow_zero=True)]

    @property
    def _kernel_spec(self) -> tuple[int, np.ndarray]:
        return (self._kind, self._params)

    def coupling(self, y: npt.ArrayLike, yd: npt.ArrayLike | None = None,
                 ) -> tuple[np.ndarray, np.ndarray]:
        """Coupling velocity and acceleration for the dual state.

        Parameters
        ----------
        y : array-like, shape (14,)
            ``[pose_left, pose_right]``.
        yd : array-like, shape (12,), optional
            Velocities (zero if not given).

        Returns
        -------
        cd, cdd : ndarray, shape (12,)
        """
        y = check_array(y, "y", (14,), hint="[pose_left, pose_right]")
        y[3:7] = check_quaternions(y[3:7], "y[3:7]")
        y[10:14] = check_quaternions(y[10:14], "y[10:14]")
        yd = np.zeros(12) if yd is None else check_array(yd, "yd", (12,))
        kind, params = self._kernel_spec
        return _cartesian_kernels.evaluate_dual_coupling(kind, params, y, yd,
                                                         float(getattr(self, "t", 0.0)))


@register_persistent
class CouplingTermDualCartesianDistance(_DualCoupling):
    r"""Virtual spring on the distance between the two hands' positions (Gams et al. 2013).

    With :math:`d = p_l - p_r` and the desired distance :math:`d^*`,

    .. math::

        F = k \left(d^* \frac{d}{\|d\|} - d\right),\quad
        C_l = c_1 \mathrm{lf}_0 F,\ C_r = -c_1 \mathrm{lf}_1 F,\quad
        \dot C_l = c_2 \mathrm{lf}_0 F,\ \dot C_r = -c_2 \mathrm{lf}_1 F

    added to the positional velocity and acceleration; orientations are not coupled. When the
    positions coincide the direction is undefined and the term is zero (the old library
    returned NaN).

    Parameters
    ----------
    desired_distance : float
        Desired distance :math:`d^*` (its absolute value is used).
    lf : array-like, shape (2,)
        Leader/follower weights: ``(1, 1)`` both adapt, ``(0, 1)`` only the right arm
        follows the left one, ``(1, 0)`` the reverse.
    k, c1, c2 : float, optional
        Spring constant and the velocity and acceleration scales.
    """

    _kind = 10
    _fields = ("desired_distance", "lf", "k", "c1", "c2")
    _init_args = _fields

    @classmethod
    def _example(cls, rng: np.random.Generator) -> CouplingTermDualCartesianDistance:
        return cls(float(rng.uniform(0.2, 0.6)), [0.0, 1.0], k=float(rng.uniform(0.5, 2.0)))

    def __init__(self, desired_distance: float, lf: npt.ArrayLike, k: float = 1.0,
                 c1: float = 1.0, c2: float = 30.0) -> None:
        self.desired_distance = check_real(desired_distance, "desired_distance")
        self.lf = _check_lf(lf)
        self.k = check_real(k, "k")
        self.c1 = check_real(c1, "c1")
        self.c2 = check_real(c2, "c2")

    def _compile(self) -> np.ndarray:
        lf = _check_lf(self.lf)
        return np.array([abs(check_real(self.desired_distance, "desired_distance")), lf[0],
                         lf[1], check_real(self.k, "k"), check_real(self.c1, "c1"),
                         check_real(self.c2, "c2")])


@register_persistent
class CouplingTermDualCartesianPose(_DualCoupling):
    r"""Virtual spring-damper on the pose of the right hand relative to the left one.

    With the right-in-left pose :math:`(p, q)` and the desired one :math:`(p^*, q^*)`, the
    errors in the left frame are :math:`e_p = p^* - p` and
    :math:`e_o = \operatorname{Log}(q^* \otimes \bar q)`; rotated into the base frame by the
    left orientation :math:`R_l`, :math:`F = -k R_l e` and (Gams et al. 2013)

    .. math::

        C_l = \mathrm{lf}_0 c_1 F,\ C_r = -\mathrm{lf}_1 c_1 F,\quad
        \dot C_l = \mathrm{lf}_0 (c_2 F - d\, v_l),\
        \dot C_r = \mathrm{lf}_1 (-c_2 F - d\, v_r),\quad d = 2\sqrt{k c_2}

    for the position and the orientation separately.

    Parameters
    ----------
    desired_distance : array-like, shape (4, 4)
        Desired transform from the right hand to the left hand (pose of the right hand in
        the left hand's frame), e.g. ``poses_to_transforms(relative_pose(left, right))``.
    lf : array-like, shape (2,)
        Leader/follower weights (see :class:`CouplingTermDualCartesianDistance`).
    couple_position, couple_orientation : bool, optional
        Which parts to couple.
    k, c1, c2 : float, optional
        Spring constant and the velocity and acceleration scales.
    verbose : int, optional
        Accepted for compatibility; nothing is printed (the term runs in compiled code).
    """

    _kind = 11
    _fields = ("desired_distance", "lf", "couple_position", "couple_orientation", "k", "c1",
               "c2")
    _init_args = (*_fields, "verbose")

    @classmethod
    def _example(cls, rng: np.random.Generator) -> CouplingTermDualCartesianPose:
        desired = np.eye(4)
        desired[1, 3] = -float(rng.uniform(0.3, 0.5))
        return cls(desired, [0.5, 0.5], k=float(rng.uniform(0.5, 2.0)))

    def __init__(self, desired_distance: npt.ArrayLike, lf: npt.ArrayLike,
                 couple_position: bool = True, couple_orientation: bool = True, k: float = 1.0,
                 c1: float = 1.0, c2: float = 30.0, verbose: int = 0) -> None:
        self.verbose = verbose
        self.desired_distance = self._check_transform(desired_distance)
        self._set_spring(lf, couple_position, couple_orientation, k, c1, c2)

    @staticmethod
    def _check_transform(value: Any) -> np.ndarray:
        A = check_array(value, "desired_distance", (4, 4),
                        hint="(transform from the right hand to the left hand)")
        if not np.allclose(A[3], [0.0, 0.0, 0.0, 1.0]):
            raise ValueError("`desired_distance` must be a homogeneous transform with last row "
                             f"(0, 0, 0, 1); got {A[3].tolist()}")
        try:
            transforms_to_poses(A)
        except ValueError as exc:
            raise ValueError(f"`desired_distance`: {exc}") from None
        return A

    def _compile(self) -> np.ndarray:
        pose = transforms_to_poses(self._check_transform(self.desired_distance))
        return np.concatenate((self._gains(), pose))


@register_persistent
class CouplingTermDualCartesianTrajectory(_DualCoupling):
    """Couples the relative pose of the hands to a demonstrated relative-pose trajectory.

    After :meth:`imitate`, the desired right-in-left pose at time ``t`` is interpolated from
    the demonstration (position linearly, orientation by slerp; held at the first/last
    sample outside the demonstrated times), then the offset is applied and the spring-damper
    of :class:`CouplingTermDualCartesianPose` acts.

    The clock follows the primitive's time: inside :class:`DualCartesianDMP` the term is
    evaluated at the time of each integration sub-step, and after every ``step`` or
    ``open_loop`` the attribute ``t`` is set to the primitive's time (a direct call of
    :meth:`coupling` uses ``t`` and does not advance it). The old library advanced its clock
    by ``dt`` on every call, so it ran ahead when ``int_dt < dt``.

    Parameters
    ----------
    offset : array-like, shape (3,) or (7,)
        Offset added to the desired relative position. A 7-vector's last four entries are a
        rotation offset ``q_off`` (desired orientation ``q(t) ⊗ q_off``); all zeros means
        none. The old library added all seven entries to the pose, quaternion included.
    lf : array-like, shape (2,)
        Leader/follower weights.
    dt : float
        Accepted for compatibility (the clock follows the primitive instead), > 0.
    couple_position, couple_orientation, k, c1, c2, verbose
        See :class:`CouplingTermDualCartesianPose`.
    """

    _kind = 12
    _fields = ("offset", "lf", "couple_position", "couple_orientation", "k", "c1", "c2")
    _init_args = ("offset", "lf", "dt", "couple_position", "couple_orientation", "k", "c1",
                  "c2", "verbose")

    def _state(self) -> dict[str, Any]:
        if self._trajectory is None:
            return {}
        T, rel = self._trajectory
        return {"T": T.copy(), "relative_poses": rel.copy(), "t": self.t}

    def _restore_state(self, state: dict[str, Any]) -> None:
        if not state:
            return
        T = check_array(state["T"], "T", (None,))
        rel = check_array(state["relative_poses"], "relative_poses", (T.shape[0], 7))
        if T.shape[0] < 2 or np.any(np.diff(T) <= 0.0):
            raise ValueError("`T` must be strictly increasing with at least 2 samples")
        rel[:, 3:] = check_quaternions(rel[:, 3:], "relative_poses[:, 3:]")
        self._trajectory = (T, rel)
        self._params = self._compile()
        self.t = check_real(state["t"], "t")

    @classmethod
    def _example(cls, rng: np.random.Generator) -> CouplingTermDualCartesianTrajectory:
        from mp_gym.policies._pose import panel_rotation_demo

        start = [0.5, 0.0, 0.3, 1.0, 0.0, 0.0, 0.0]
        goal = [0.5, 0.1, 0.35, np.cos(0.4), 0.0, 0.0, np.sin(0.4)]
        T, Y = panel_rotation_demo(float(rng.uniform(0.3, 0.5)), start, goal, dt=0.05)
        return cls([0.0, 0.01, 0.0], [0.0, 1.0], dt=0.01, verbose=0).imitate(T, Y)

    def __init__(self, offset: npt.ArrayLike, lf: npt.ArrayLike, dt: float,
                 couple_position: bool = True, couple_orientation: bool = True, k: float = 1.0,
                 c1: float = 1.0, c2: float = 30.0, verbose: int = 1) -> None:
        self.verbose = verbose
        self.dt = check_positive(dt, "dt")
        self.t = 0.0
        self._trajectory: tuple[np.ndarray, np.ndarray] | None = None
        self.offset = self._check_offset(offset)
        self._set_spring(lf, couple_position, couple_orientation, k, c1, c2)

    @staticmethod
    def _check_offset(value: Any) -> np.ndarray:
        offset = check_array(value, "offset", None)
        if offset.shape not in ((3,), (7,)):
            raise ValueError("`offset` must have shape (3,) (position) or (7,) (position, "
                             f"qw, qx, qy, qz); got {offset.shape}")
        full = np.zeros(7)
        full[:3] = offset[:3]
        full[3] = 1.0
        if offset.shape == (7,) and np.any(offset[3:] != 0.0):
            full[3:] = check_quaternions(offset[3:], "offset[3:]")
        return full

    def imitate(self, T: npt.ArrayLike, Y: npt.ArrayLike) -> CouplingTermDualCartesianTrajectory:
        """Store the relative pose of the demonstration.

        Parameters
        ----------
        T : array-like, shape (n_steps,)
            Strictly increasing times.
        Y : array-like, shape (n_steps, 14)
            Dual poses ``[pose_left, pose_right]``.

        Returns
        -------
        self
        """
        T, Y = check_demonstration(T, Y, 14, hint="[pose_left, pose_right]")
        rel = relative_pose(Y[:, :7], Y[:, 7:])
        rel[:, 3:] = _make_continuous(rel[:, 3:])
        self._trajectory = (T, rel)
        self.t = 0.0
        self._params = self._compile()
        return self

    def _follow_time(self, t: float) -> None:
        self.t = t

    def _compile(self) -> np.ndarray | None:
        if self._trajectory is None:
            return None
        T, rel = self._trajectory
        return np.concatenate((self._gains(), self._check_offset(self.offset)[:3],
                               self._check_offset(self.offset)[3:], [len(T)], T, rel.ravel()))

    @property
    def _kernel_spec(self) -> tuple[int, np.ndarray]:
        if self._trajectory is None:
            raise NotImitatedError("CouplingTermDualCartesianTrajectory has no trajectory yet: "
                                   "call imitate(T, Y) first")
        return (self._kind, self._params)
