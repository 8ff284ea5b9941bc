"""Friction grasps with the Franka hand: finger pads, grip command, slip and wrench metrics.

Every default task holds its objects by finger-pad contacts and the gripper actuator's force,
never by an equality constraint (TASKS.md, "What makes a task credible"). This module is the
reusable part:

- :func:`configure_pads` turns the two finger collision geoms of an arm into grasp pads
  (``condim`` 4: normal, two tangential and torsional friction, so a pinch resists a twist
  about the pad normal) with a documented friction and the Franka hand's continuous force limit
  on the gripper actuator (:data:`PAD_FRICTION`, :data:`GRIP_FORCE_LIMIT`);
- :func:`grip_action` converts a desired squeeze force at a known object width into the
  gripper action of the base env (−1 closed … +1 open, linear in the commanded width): the
  gripper is a position servo on the opening width, so its force is
  ``kp * (width - ctrl)`` and never exceeds ``kp * 0.08 m = 64 N`` < 70 N;
- :class:`GraspMonitor` measures one hand's grasp of one object from the MuJoCo contacts: the
  pad contact forces, the wrench the hand exerts on the object (world frame, torque about the
  TCP), whether both pads press on it, and slip as the change of the object pose relative to
  the TCP since the grasp closed (a lost grasp is a drop);
- :func:`internal_wrench` is the internal (squeeze / twist) wrench of a two-hand grasp in the
  symmetric "virtual stick" decomposition of Uchiyama & Dauchez (1988):
  :math:`f_{int} = \\tfrac12 (f_L - f_R)`, :math:`\\tau_{int} = \\tfrac12 (\\tau_L - \\tau_R)`,
  each hand's torque taken about its own TCP.

The metrics are read once per control step (``# sensor_peaks``: with the per-physics-step peak
sensors of the base env they become per-physics-step checks).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import mujoco
import numpy as np

from mp_gym._checks import check_positive

if TYPE_CHECKING:
    from mp_gym.envs._scene import SceneBuilder

__all__ = [
    "GRIP_FORCE_LIMIT",
    "PAD_CONDIM",
    "PAD_FRICTION",
    "GraspMonitor",
    "configure_friction_solver",
    "configure_pads",
    "grasping_panda_builder",
    "grip_action",
    "internal_wrench",
    "pad_geom_ids",
]

PAD_FRICTION = (1.0, 0.005, 0.0001)
"""Pad friction (sliding, torsional m, rolling m): μ = 1.0 for a rubber-coated fingertip on a
dry painted metal handle (rubber on metal is quoted 0.6–1.2); the torsional coefficient is a
length (m) in MuJoCo, 5 mm for a ~2 cm wide pad."""
PAD_CONDIM = 4
"""Contact dimensionality of the pads: normal, 2 tangential, torsional."""
GRIP_FORCE_LIMIT = 70.0
"""Continuous grasping force of the Franka Hand (N; 140 N peak), the gripper actuator's limit."""
GRIPPER_OPEN = 0.08
"""Full opening of the Franka Hand (m)."""
IMPRATIO = 10.0
"""Friction-to-normal impedance ratio of the contact solver in grasping scenes."""
CONTACT_FORCE_MIN = 1.0
"""Normal force (N) above which a pad counts as pressing on the object."""


def configure_pads(
    spec: mujoco.MjSpec,
    prefix: str,
    *,
    friction: Sequence[float] = PAD_FRICTION,
    condim: int = PAD_CONDIM,
    force_limit: float = GRIP_FORCE_LIMIT,
) -> None:
    """Make the finger collision geoms of arm ``prefix`` grasp pads (spec, before compiling).

    Parameters
    ----------
    spec : mujoco.MjSpec
        A scene spec with a Panda attached under ``prefix`` (bodies ``<prefix>left_finger`` and
        ``<prefix>right_finger``, actuator ``<prefix>gripper``).
    friction : (float, float, float)
        Sliding, torsional and rolling friction of the pads (:data:`PAD_FRICTION`).
    condim : {3, 4, 6}
        Contact dimensionality (4 adds torsional friction, 6 rolling too).
    force_limit : float
        Force range (N) of the gripper actuator (:data:`GRIP_FORCE_LIMIT`).
    """
    if condim not in (3, 4, 6):
        raise ValueError(f"`condim` must be 3, 4 or 6; got {condim}")
    friction = [check_positive(f, "friction") for f in friction]
    if len(friction) != 3:
        raise ValueError(f"`friction` must have 3 entries; got {len(friction)}")
    for side in ("left_finger", "right_finger"):
        body = spec.body(prefix + side)
        if body is None:
            raise ValueError(f"body {prefix + side!r} not found: configure_pads needs a Panda hand")
        for geom in body.geoms:
            if geom.contype or geom.conaffinity:
                geom.condim = condim
                geom.friction = friction
                geom.priority = 1  # the pad's friction wins over the object's
    act = spec.actuator(prefix + "gripper")
    if act is None:
        raise ValueError(f"actuator {prefix + 'gripper'!r} not found")
    limit = check_positive(force_limit, "force_limit")
    act.forcerange = [-limit, limit]


def configure_friction_solver(spec: mujoco.MjSpec, impratio: float = IMPRATIO) -> None:
    """Elliptic friction cones and a high ``impratio`` (spec options, before compiling).

    MuJoCo's soft contacts let a loaded friction contact creep; with the default pyramidal cone
    and ``impratio = 1`` a 40 N pinch of a 1.5 kg panel slid 3 cm down the pads in 3 s. The
    elliptic cone with ``impratio`` = :data:`IMPRATIO` makes the friction dimensions stiffer
    than the normal one (MuJoCo documentation, "Contact" / ``impratio``), as recommended for
    grasping.
    """
    spec.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    spec.option.impratio = check_positive(impratio, "impratio")


def grasping_panda_builder() -> SceneBuilder:
    """A scene builder holding one Panda (no prefix) whose finger pads grasp by friction
    (:func:`configure_pads`, :func:`configure_friction_solver`)."""
    from mp_gym.envs._scene import SceneBuilder, panda

    builder = SceneBuilder()
    builder.add_arm(panda())
    configure_pads(builder.spec, "")
    configure_friction_solver(builder.spec)
    return builder


def pad_geom_ids(model: mujoco.MjModel, prefix: str) -> tuple[int, int]:
    """Ids of the left and right pad (collision geom of each finger) of arm ``prefix``."""
    out = []
    for side in ("left_finger", "right_finger"):
        body = model.body(prefix + side).id
        first = model.body_geomadr[body]
        geoms = [
            g for g in range(first, first + model.body_geomnum[body])
            if model.geom_contype[g] or model.geom_conaffinity[g]
        ]
        if len(geoms) != 1:
            raise ValueError(f"finger {prefix + side!r} must have one collision geom")
        out.append(geoms[0])
    return out[0], out[1]


def grip_action(force: float, width: float, kp: float = 800.0) -> float:
    """Gripper action (−1 … +1) that squeezes an object of ``width`` (m) with ``force`` (N).

    The commanded opening is ``width - force / kp`` (the servo's force is ``kp`` times the
    opening error), clipped to the hand's range [0, 0.08] m; a force beyond
    ``kp * width`` is unreachable and gives the fully closed command −1.
    """
    force = check_positive(force, "force", allow_zero=True)
    if force > GRIP_FORCE_LIMIT:
        raise ValueError(
            f"`force` must lie in [0, {GRIP_FORCE_LIMIT}] N (Franka Hand continuous); got {force}"
        )
    ctrl = float(np.clip(width - force / kp, 0.0, GRIPPER_OPEN))
    return 2.0 * ctrl / GRIPPER_OPEN - 1.0


def _relative(pos_a, mat_a, pos_b, mat_b) -> tuple[np.ndarray, np.ndarray]:
    """Pose of frame b in frame a: position (3,) and rotation matrix (3, 3)."""
    return mat_a.T @ (pos_b - pos_a), mat_a.T @ mat_b


class GraspMonitor:
    """One hand's friction grasp of one object, measured from the contacts.

    Parameters
    ----------
    model : mujoco.MjModel
    prefix : str
        Arm prefix (pads of :func:`pad_geom_ids`, TCP site ``<prefix>tcp``).
    object_body : str
        The grasped body; contacts of the pads with any geom of this body count.
    wrench : bool
        Compute the hand's wrench on the object in :meth:`measure` (default); ``False``
        measures the pads' normal forces only (cheaper; force and torque are then zero).
    """

    def __init__(self, model: mujoco.MjModel, prefix: str, object_body: str,
                 wrench: bool = True) -> None:
        self.wrench = bool(wrench)
        self.pads = np.array(pad_geom_ids(model, prefix))
        self.body = int(model.body(object_body).id)
        self.tcp = int(model.site(prefix + "tcp").id)
        self._pad_mask = np.zeros(model.ngeom, dtype=bool)
        self._pad_mask[self.pads] = True
        self._object_mask = model.geom_bodyid == self.body
        self._force6 = np.zeros(6)
        self.reset()

    def reset(self) -> None:
        """Forget the grasp (call at every episode start)."""
        self.reference: tuple[np.ndarray, np.ndarray] | None = None
        self.normal = np.zeros(2)
        self.lost = False
        self.max_slip = (0.0, 0.0)

    def measure(self, model: mujoco.MjModel, data: mujoco.MjData
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Wrench of the hand's pads on the object and the pads' normal forces.

        Returns
        -------
        force : ndarray, shape (3,)
            World-frame force (N) the pads exert on the object.
        torque : ndarray, shape (3,)
            World-frame torque (N·m) about the TCP, including the contacts' torsional friction.
        normal : ndarray, shape (2,)
            Total normal force (N) of the left and right pad on the object.
        """
        force, torque, normal = np.zeros(3), np.zeros(3), np.zeros(2)
        if data.ncon == 0:
            return force, torque, normal
        centre = data.site_xpos[self.tcp]
        contacts = data.contact
        geom1, geom2 = contacts.geom1, contacts.geom2  # (ncon,) views: filter without a loop
        pad1 = self._pad_mask[geom1]
        first = pad1 & self._object_mask[geom2]
        hits = np.flatnonzero(first | (self._pad_mask[geom2] & self._object_mask[geom1]))
        for i in hits.tolist():
            c = contacts[i]
            g1 = int(geom1[i])
            if first[i]:
                pad, sign = g1, 1.0  # the frame normal points from geom1 (pad) to the object
            else:
                pad, sign = int(geom2[i]), -1.0
            mujoco.mj_contactForce(model, data, i, self._force6)
            normal[0 if pad == self.pads[0] else 1] += self._force6[0]
            if not self.wrench:
                continue
            frame = c.frame.reshape(3, 3)  # rows: normal, tangent 1, tangent 2
            f = sign * (frame.T @ self._force6[:3])
            t = sign * (frame.T @ self._force6[3:])
            force += f
            torque += np.cross(c.pos - centre, f) + t
        return force, torque, normal

    def closed(self, normal: np.ndarray) -> bool:
        """Both pads press on the object with at least :data:`CONTACT_FORCE_MIN`."""
        return bool(normal[0] >= CONTACT_FORCE_MIN and normal[1] >= CONTACT_FORCE_MIN)

    def relative_pose(self, data: mujoco.MjData) -> tuple[np.ndarray, np.ndarray]:
        """The object's pose in the TCP frame: position (3,) and rotation (3, 3)."""
        return _relative(
            data.site_xpos[self.tcp], data.site_xmat[self.tcp].reshape(3, 3),
            data.xpos[self.body], data.xmat[self.body].reshape(3, 3),
        )

    def update(self, model: mujoco.MjModel, data: mujoco.MjData
               ) -> tuple[np.ndarray, np.ndarray, bool, tuple[float, float]]:
        """Measure, capture the reference pose when the grasp first closes, track the slip.

        Returns ``(force, torque, closed, (slip_position, slip_angle))``; the slip is the
        change (m, rad) of the object's pose relative to the TCP since the grasp closed (zero
        before). A grasp that opens after it closed is ``lost`` (a drop).
        """
        force, torque, normal = self.measure(model, data)
        self.normal = normal  # the pads' normal forces of this update (2,)
        closed = self.closed(normal)
        if self.reference is None:
            if closed:
                self.reference = self.relative_pose(data)
            return force, torque, closed, (0.0, 0.0)
        pos, rot = self.relative_pose(data)
        if not closed:
            self.lost = True
        ref_pos, ref_rot = self.reference
        cos = np.clip(0.5 * (np.trace(ref_rot.T @ rot) - 1.0), -1.0, 1.0)
        slip = (float(np.linalg.norm(pos - ref_pos)), float(np.arccos(cos)))
        self.max_slip = (max(self.max_slip[0], slip[0]), max(self.max_slip[1], slip[1]))
        return force, torque, closed, slip

    def state(self) -> tuple:
        """Picklable state (reference, lost, max slip)."""
        return self.reference, self.lost, self.max_slip

    def set_state(self, state: tuple) -> None:
        """Restore :meth:`state`."""
        self.reference, self.lost, self.max_slip = state


def internal_wrench(
    force_left: np.ndarray, torque_left: np.ndarray,
    force_right: np.ndarray, torque_right: np.ndarray,
) -> tuple[float, float]:
    """Norms of the internal force and torque of a two-hand grasp (Uchiyama & Dauchez 1988).

    .. math:: f_{int} = \\tfrac12 (f_L - f_R),\\qquad \\tau_{int} = \\tfrac12 (\\tau_L - \\tau_R)

    with each hand's wrench on the object in the world frame and its torque about its own TCP:
    a squeeze or stretch along the grasp line and a counter-rotation of the hands show here,
    the object's weight and inertia (carried equally by both hands) do not.
    """
    f = 0.5 * (np.asarray(force_left) - np.asarray(force_right))
    t = 0.5 * (np.asarray(torque_left) - np.asarray(torque_right))
    return float(np.linalg.norm(f)), float(np.linalg.norm(t))
