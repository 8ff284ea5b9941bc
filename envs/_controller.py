"""Cartesian controller: kinematic joint reference by damped least squares + joint servos.

Per arm and physics step (TASKS.md, "Default controller"):

.. math::

    v = \\begin{bmatrix} \\dot p_d + K e_p \\\\ \\omega_d + K e_o \\end{bmatrix},\\quad
    \\dot q = z + J^\\top (J J^\\top + \\lambda^2 I)^{-1} (v - J z),\\quad
    z = k_n (q_{rest} - q_{ref}),

with :math:`K = 0.5/\\Delta t`, :math:`\\lambda = 0.01`, :math:`k_n = 2\\,s^{-1}`; the pose error
:math:`(e_p, e_o)` is taken between the desired pose and the forward kinematics of the reference
:math:`q_{ref}` (not the measured state), :math:`e_o = \\log(R_d R^\\top)` as a rotation vector.
Discrete time: the error uses the desired pose at the start of the physics step and the
feed-forward twist the one over the step, so in steady state FK(q_ref) lands exactly on the
desired pose at its end (taking the error at the end instead leads the reference by one sample,
v·Δt ≈ 0.8 mm at 0.4 m/s).
:math:`\\dot q` is scaled uniformly to respect the joint velocity limits, then limited per joint at
the physics rate to the robot's acceleration and jerk limits (``RobotConfig.acceleration_limits``
/ ``jerk_limits``; the Franka datasheet values for the Panda when
``mp_gym.envs._robots.LIMIT_REFERENCE_RATES`` is set, off by default): the reference acceleration
:math:`(\\dot q - \\dot q_{prev})/\\Delta t` may change by at most :math:`j_{max} \\Delta t` per
step and stay within :math:`\\pm a_{max}`; the result is integrated, clamped to the joint ranges
minus ``limit_margin``, and the servos receive
``ctrl = q_ref + (kv/kp) q̇`` (velocity feed-forward cancels the servo lag).

The inner loop is compiled (``_chain.pxd``, wrapped by ``_controller_kernels.pyx``): forward
kinematics and the Jacobian of each arm's serial chain are computed from the compiled model's
body/joint/site frames (no ``mj_kinematics`` call) and ``mj_step`` is called through its C
function pointer, so one ``step_to`` call runs a whole env step without Python in between. The
env-step layout (action Box, observation, penalties, whole episodes of pose targets) is the
second kernel, ``_env_kernel.pyx``, which drives the same chain struct.

``limit_margin`` (rad) has one meaning: the joint *reference* stays this far inside the joint
ranges. The env's joint-limit *penalty* band is a different quantity,
:data:`mp_gym.envs._base.PENALTY_BAND`.

Public API (stable; used by every task)
---------------------------------------
``CartesianController(model, data, arms, *, gain=None, damping=0.01, nullspace_gain=2.0,
limit_margin=0.02)``

- ``reset()``: q_ref ← measured joint positions of ``data``; targets ← FK(q_ref).
- ``step_to(pos, quat, nsub) -> bool``: move every arm's target linearly (slerp for the
  orientation) from the previous target to ``pos`` (narm, 3) / ``quat`` (narm, 4, wxyz) over
  ``nsub`` physics steps, stepping the physics; ``False`` if the simulation diverged.
  Gripper ctrl entries are not touched: set ``data.ctrl[arm.gripper_actuator_id]`` before.
- ``track(pos, quat, vel, physics=True) -> TrackResult``: one desired pose/twist sample per
  physics step (n, narm, ...); with ``physics=False`` only the kinematic reference is computed
  (feasibility analysis and the open-loop fast path: the returned ``ctrl`` is then replayed by
  ``play``).
- ``play(ctrl) -> (qpos, n_done)``: run the physics with a precomputed (n, nu) ctrl sequence.
- ``tcp_state() -> ndarray (narm, 13)``: measured TCP pos, quat (wxyz), linear and angular
  velocity of every arm (from data.qpos/qvel, no mj_forward needed).
- ``forward_kinematics(arm_index, q) -> (pos, quat, jac)``, ``reference(arm_index) -> (q, qd)``,
  ``target(arm_index) -> (pos, quat)``.
"""

from __future__ import annotations

import ctypes
import functools
from collections.abc import Sequence
from pathlib import Path
from typing import NamedTuple

import mujoco
import numpy as np
import numpy.typing as npt

from mp_gym._checks import check_array, check_int, check_positive
from mp_gym.envs._controller_kernels import ControllerKernel
from mp_gym.envs._scene import ArmInfo

__all__ = ["CartesianController", "TrackResult"]


class TrackResult(NamedTuple):
    """Per-step output of :meth:`CartesianController.track` (n = steps done)."""

    q: np.ndarray  # (n, narm, nj) joint reference
    qd: np.ndarray  # (n, narm, nj) joint reference velocity
    residual: np.ndarray  # (n, narm, 2) IK residual after the update: position (m), angle (rad)
    manipulability: np.ndarray  # (n, narm) sqrt(det(J J^T + lambda^2 I))
    ctrl: np.ndarray  # (n, nu) ctrl sent to the servos
    n_done: int  # steps done (< n if the physics diverged)


@functools.cache
def _mj_step_address() -> int:
    """Address of the C function ``mj_step`` in the libmujoco the bindings already loaded."""
    folder = Path(mujoco.__file__).parent
    candidates = sorted(folder.glob("libmujoco.so*")) + sorted(folder.glob("libmujoco*.dylib"))
    if not candidates:  # pragma: no cover - platform specific
        raise ImportError(f"libmujoco not found next to the mujoco bindings in {folder}")
    lib = ctypes.CDLL(str(candidates[0]))
    return ctypes.cast(lib.mj_step, ctypes.c_void_p).value


def _quat_to_mat(q: np.ndarray) -> np.ndarray:
    out = np.zeros(9)
    mujoco.mju_quat2Mat(out, np.asarray(q, dtype=float))
    return out


def _limits(values: Sequence[float] | None, n: int) -> np.ndarray:
    return np.full(n, np.inf) if values is None else np.asarray(values, dtype=float)


def _chain(model: mujoco.MjModel, data: mujoco.MjData, arm: ArmInfo) -> dict:
    """Serial-chain description of one arm for the kernel (see _controller_kernels.pyx)."""
    site_body = int(model.site_bodyid[arm.site_id])
    path = [site_body]
    while path[-1] != 0:
        path.append(int(model.body_parentid[path[-1]]))
    path.reverse()  # world ... site body
    first = next(
        (i for i, b in enumerate(path) if b == model.jnt_bodyid[arm.joint_ids[0]]), None
    )
    if first is None:
        raise ValueError(f"the first joint of arm {arm.prefix!r} is not above its TCP site")
    joint_index = {int(j): k for k, j in enumerate(arm.joint_ids)}
    links, seen = path[first:], []
    for body in path[1:first]:
        if model.body_jntnum[body]:
            raise ValueError(f"body {model.body(body).name!r} below the arm base has a joint")
    link_jnt = []
    for body in links:
        adr, num = model.body_jntadr[body], model.body_jntnum[body]
        if num > 1:
            raise ValueError(f"body {model.body(body).name!r} has {num} joints; expected <= 1")
        if num == 1:
            if adr not in joint_index:
                raise ValueError(
                    f"joint {model.joint(adr).name!r} on the chain to the TCP is not an arm joint"
                )
            link_jnt.append(joint_index[adr])
            seen.append(adr)
        else:
            link_jnt.append(-1)
    if sorted(seen) != sorted(joint_index):
        raise ValueError(f"arm {arm.prefix!r}: every arm joint must lie on the chain to the TCP")
    mujoco.mj_kinematics(model, data)
    parent = path[first - 1]
    ids = arm.joint_ids
    lo = arm.joint_range[:, 0]
    hi = arm.joint_range[:, 1]
    return {
        "link_pos": [model.body_pos[b].copy() for b in links],
        "link_rot": [_quat_to_mat(model.body_quat[b]) for b in links],
        "link_jnt": link_jnt,
        "jnt_anchor": model.jnt_pos[ids].copy(),
        "jnt_axis": model.jnt_axis[ids].copy(),
        "jnt_ref": model.qpos0[arm.qpos_adr].copy(),
        "base_pos": data.xpos[parent].copy(),
        "base_rot": data.xmat[parent].copy(),
        "site_pos": model.site_pos[arm.site_id].copy(),
        "site_rot": _quat_to_mat(model.site_quat[arm.site_id]),
        "rest": arm.rest_qpos,
        "lo": lo,
        "hi": hi,
        "vmax": arm.velocity_limits,
        "amax": _limits(arm.robot.acceleration_limits, arm.n_joints),
        "jmax": _limits(arm.robot.jerk_limits, arm.n_joints),
        "kvkp": arm.kv / arm.kp,
        "qpos_adr": arm.qpos_adr,
        "dof_adr": arm.dof_adr,
        "act_id": arm.actuator_ids,
        "gripper_act": arm.gripper_actuator_id,
        "range_lo": lo,
        "range_hi": hi,
    }


class CartesianController:
    """Kinematic DLS reference + velocity feed-forward into position servos (1 or 2 arms).

    Parameters
    ----------
    model, data : mujoco.MjModel, mujoco.MjData
        The scene; ``data`` is the one that gets stepped (kept for the controller's lifetime).
    arms : sequence of ArmInfo
        Arms in the order used by every array argument (``Scene.arms``).
    gain : float, optional
        Pose error gain K (1/s); default ``0.5 / model.opt.timestep``.
    damping : float
        Damping λ of the least-squares solve.
    nullspace_gain : float
        Gain (1/s) of the pull towards each arm's rest posture.
    limit_margin : float
        The reference stays this far (rad) inside the joint ranges.
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        data: mujoco.MjData,
        arms: Sequence[ArmInfo],
        *,
        gain: float | None = None,
        damping: float = 0.01,
        nullspace_gain: float = 2.0,
        limit_margin: float = 0.02,
    ) -> None:
        self.model, self.data, self.arms = model, data, tuple(arms)
        if not 1 <= len(self.arms) <= 2:
            raise ValueError(f"`arms` must hold 1 or 2 arms; got {len(self.arms)}")
        dt = float(model.opt.timestep)
        self.gain = 0.5 / dt if gain is None else check_positive(gain, "gain")
        self.damping = check_positive(damping, "damping", allow_zero=True)
        self.nullspace_gain = check_positive(nullspace_gain, "nullspace_gain", allow_zero=True)
        self.limit_margin = check_positive(limit_margin, "limit_margin", allow_zero=True)
        scratch = mujoco.MjData(model)
        chains = []
        for arm in self.arms:
            chain = _chain(model, scratch, arm)
            chain["lo"] = chain["lo"] + self.limit_margin
            chain["hi"] = chain["hi"] - self.limit_margin
            chains.append(chain)
        self.nj = max(arm.n_joints for arm in self.arms)
        self._kernel = ControllerKernel(
            _mj_step_address(), model._address, data._address, chains,
            self.gain, self.damping, self.nullspace_gain, dt,
        )
        self._tcp = np.zeros((len(self.arms), 13))
        self._kernel.set_reference_from_data()

    @property
    def n_arms(self) -> int:
        """Number of controlled arms."""
        return len(self.arms)

    def reset(self) -> None:
        """Take the measured joint positions as reference and FK(q_ref) as targets."""
        self._kernel.set_reference_from_data()

    def peaks(self, arm_index: int) -> dict[str, np.ndarray]:
        """Per-joint peaks of one arm since the last ``reset``: ``acceleration`` and ``jerk``
        of the reference (rad/s², rad/s³) and ``measured_acceleration`` (the change of
        ``data.qvel`` over each physics step / dt; not ``data.qacc``, which the implicit
        integrator reports before its damping correction)."""
        acc, jerk, measured = self._kernel.peaks(check_int(arm_index, "arm_index", minimum=0))
        return {"acceleration": acc, "jerk": jerk, "measured_acceleration": measured}

    def reference(self, arm_index: int) -> tuple[np.ndarray, np.ndarray]:
        """Joint reference ``q_ref`` and its velocity of one arm."""
        return self._kernel.reference(arm_index)

    def target(self, arm_index: int) -> tuple[np.ndarray, np.ndarray]:
        """The current target pose (pos (3,), quat wxyz (4,)) of one arm."""
        return self._kernel.target(arm_index)

    def forward_kinematics(
        self, arm_index: int, q: npt.ArrayLike
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """TCP position (3,), quaternion wxyz (4,) and Jacobian (6, nj) at joint values ``q``.

        The Jacobian's rows are (linear; angular) velocity in the world frame.
        """
        arm = self.arms[check_int(arm_index, "arm_index", minimum=0)]
        q = check_array(q, "q", (arm.n_joints,))
        pos, quat, jac = np.zeros(3), np.zeros(4), np.zeros((6, arm.n_joints))
        self._kernel.fk(arm_index, q, pos, quat, jac)
        return pos, quat, jac

    def tcp_state(self) -> np.ndarray:
        """Measured TCP state per arm, shape (narm, 13): pos, quat (wxyz), lin vel, ang vel.

        The returned array is reused by the next call; copy it to keep it.
        """
        self._kernel.tcp_state(self._tcp)
        return self._tcp

    def step_to(self, pos: np.ndarray, quat: np.ndarray, nsub: int) -> bool:
        """Interpolate the targets to ``pos`` (narm, 3), ``quat`` (narm, 4) over ``nsub`` steps.

        Arrays must be C-contiguous float64 (validated by the caller, not here: hot path).
        Returns ``False`` when the physics produced non-finite state.
        """
        return self._kernel.step_to(pos, quat, nsub) == 0

    def track(
        self,
        pos: npt.ArrayLike,
        quat: npt.ArrayLike,
        vel: npt.ArrayLike | None = None,
        *,
        physics: bool = True,
    ) -> TrackResult:
        """Follow desired poses sampled at every physics step.

        Parameters
        ----------
        pos : array-like, shape (n, narm, 3)
        quat : array-like, shape (n, narm, 4)
            Unit quaternions (w, x, y, z).
        vel : array-like, shape (n, narm, 6), optional
            Desired twist (linear, angular in the world frame); zeros when omitted.
        physics : bool
            Step the physics after each update; otherwise kinematics only (``data`` untouched).
        """
        narm = self.n_arms
        pos = np.ascontiguousarray(check_array(pos, "pos", (None, narm, 3)))
        n = pos.shape[0]
        quat = np.ascontiguousarray(check_array(quat, "quat", (n, narm, 4)))
        quat /= np.linalg.norm(quat, axis=-1, keepdims=True)
        vel = np.zeros((n, narm, 6)) if vel is None else check_array(vel, "vel", (n, narm, 6))
        vel = np.ascontiguousarray(vel)
        q = np.zeros((n, narm, self.nj))
        qd = np.zeros_like(q)
        res = np.zeros((n, narm, 2))
        manip = np.zeros((n, narm))
        ctrl = np.zeros((n, self.model.nu))
        saved = self.data.ctrl.copy()
        done = self._kernel.track(pos, quat, vel, bool(physics), q, qd, res, manip, ctrl)
        if not physics:
            self.data.ctrl[:] = saved
        return TrackResult(q[:done], qd[:done], res[:done], manip[:done], ctrl[:done], done)

    def play(self, ctrl: npt.ArrayLike) -> tuple[np.ndarray, int]:
        """Run the physics with a precomputed ctrl sequence (n, nu), no Python per step.

        Returns the qpos after every step (n_done, nq) and the number of steps done.
        """
        ctrl = np.ascontiguousarray(check_array(ctrl, "ctrl", (None, self.model.nu)))
        qpos = np.zeros((ctrl.shape[0], self.model.nq))
        done = self._kernel.play(ctrl, qpos)
        return qpos[:done], done

    def set_reference(self, arm_index: int, q: npt.ArrayLike) -> None:
        """Overwrite one arm's joint reference (targets unchanged)."""
        arm = self.arms[check_int(arm_index, "arm_index", minimum=0)]
        self._kernel.set_reference(arm_index, check_array(q, "q", (arm.n_joints,)))

    def set_target(self, arm_index: int, pos: npt.ArrayLike, quat: npt.ArrayLike) -> None:
        """Overwrite one arm's current target pose (the start of the next interpolation)."""
        self._kernel.set_target(
            arm_index, check_array(pos, "pos", (3,)), check_array(quat, "quat", (4,))
        )
