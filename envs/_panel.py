"""Panel object with two grasp handles, its support, its inertia and the panel-frame motion.

Pieces of :mod:`mp_gym.envs.dual_panda_panel_rotate` that need no robot:

- :func:`add_panel` builds a rectangular plate (free body) with two handle blocks that the
  Franka hands pinch by friction (:mod:`mp_gym.envs._grasp`), the grasp sites
  ``panel_grasp_left`` / ``panel_grasp_right`` at ``±grasp_offset(width)`` along its x axis and
  a fixed support column under its centre on which it rests until it is lifted. The plate is
  two rigidly joined halves (the right half a child body without a joint) with a force and a
  torque sensor at the joint between them (:data:`MID_SENSORS`, site ``<name>_mid``): a strain
  gauge at the panel's mid-section. They measure, at every physics step, the wrench the left
  half exerts on the right half: the load the panel carries between the hands. By the
  symmetric "virtual stick" decomposition (Uchiyama & Dauchez 1988) its force is the internal
  force ½(f_L − f_R) up to the half panel's differential inertia (the weight cancels when both
  hands carry half of it); its moment adds the plate's own bending moment (at most about
  0.9 N·m for the 0.5 m panel at the heaviest mass);
- :func:`panel_inertial` gives the mass, centre of mass and inertia of a panel of a given
  width (the plate's mass follows its area), or of one half, which the task writes into the
  compiled model;
- :func:`panel_rotation_trajectory` rotates the panel frame about its normal with a
  minimum-jerk angle and returns both grasp poses, which are fixed in the panel frame.
"""

from __future__ import annotations

from collections.abc import Sequence

import mujoco
import numpy as np

from mp_gym._checks import check_positive
from mp_gym.policies._rotations import minimum_jerk

__all__ = [
    "GRASP_SITES",
    "HANDLE_MASS",
    "HANDLE_SIZE",
    "MID_SENSORS",
    "PANEL_AREAL_DENSITY",
    "add_panel",
    "grasp_offset",
    "panel_grasp_frames",
    "panel_inertial",
    "panel_rotation_trajectory",
]

GRASP_SITES = ("panel_grasp_left", "panel_grasp_right")
MID_SENSORS = ("force", "torque")
"""Sensor name suffixes at the mid-section site ``<name>_mid``: ``<name>_mid_force`` and
``<name>_mid_torque`` (3 each, in the panel frame: x along the grasp line, z the normal)."""
HANDLE_INSET = 0.03  # grasp site distance (m) inside each short edge of the panel
HANDLE_SIZE = (0.015, 0.025, 0.02)
"""Half sizes (m) of a handle block in its grasp frame: along the hand's x axis, along the
closing axis (a 5 cm block: the 8 cm hand closes on it with a ctrl of 0 at 800 N/m × 5 cm = 40 N),
and height (4 cm above the plate)."""
HANDLE_HEIGHT = 2 * HANDLE_SIZE[2]
HANDLE_MASS = 0.1
PANEL_THICKNESS = 0.012
PANEL_DEPTH = 0.2
PANEL_AREAL_DENSITY = 16.2
"""Plate mass per area (kg/m²): 12 mm of PVC (1350 kg/m³); a 0.5 m panel weighs 1.82 kg with
its handles, a 0.3 m one 1.17 kg."""
FINGERTIP_CLEARANCE = 0.005
"""Height (m) of the fingertips above the plate in the grasp pose."""
TCP_TO_FINGERTIP = 0.009  # the Panda model's TCP sits 9 mm above the fingertips
SUPPORT_HALF = 0.03  # half side (m) of the square support column under the panel centre


def grasp_offset(width: float) -> float:
    """Distance (m) of each grasp site from the panel centre along the panel's x axis."""
    return 0.5 * width - HANDLE_INSET


def grasp_height() -> float:
    """Height (m) of the grasp sites (the TCP) above the panel's mid-plane."""
    return PANEL_THICKNESS / 2 + FINGERTIP_CLEARANCE + TCP_TO_FINGERTIP


def add_panel(
    parent: mujoco.MjsBody,
    width: float,
    *,
    pos: Sequence[float] = (0.0, 0.0, 0.0),
    quat: Sequence[float] = (1.0, 0.0, 0.0, 0.0),
    grasp_yaw: float = 0.0,
    name: str = "panel",
    support: bool = True,
    spec: mujoco.MjSpec | None = None,
) -> mujoco.MjsBody:
    """Add a panel body (free joint ``<name>_free``) with two handles and two grasp sites.

    Parameters
    ----------
    parent : mujoco.MjsBody
        The world body of the scene spec.
    width : float
        Length of the panel along its x axis (m); the grasp sites sit
        :func:`grasp_offset` from the centre. Its depth is 0.2 m, its thickness 12 mm; the
        inertial properties are those of :func:`panel_inertial`.
    pos, quat : sequence of float
        Pose of the panel frame (centre of the plate; z is the normal, wxyz quaternion).
    grasp_yaw : float
        Hand yaw of the grasp frames (see :func:`panel_grasp_frames`); each handle block is
        turned with it, so the hand's closing axis is normal to two of its faces.
    name : str
        Body name; the sites are ``<name>_grasp_left/right``, ``<name>_centre`` and
        ``<name>_mid``; the handle geoms ``<name>_handle_left/right``, the plate halves
        ``<name>_plate`` (left, x > 0) and ``<name>_plate_right`` (in the child body
        ``<name>_right``, no joint), the sensors ``<name>_mid_force/torque``, the support column
        ``<name>_support`` (a world geom under the centre, top at the plate's bottom face).
    support : bool
        Add the support column (for a panel frame whose normal is world z).
    spec : mujoco.MjSpec, optional
        The scene spec: the mid-section force and torque sensors are added to it (none
        without).
    """
    width = check_positive(width, "width")
    if width <= 4 * HANDLE_INSET:
        raise ValueError(f"`width` must be > {4 * HANDLE_INSET} m; got {width}")
    body = parent.add_body(name=name, pos=list(pos), quat=list(quat))
    body.add_freejoint(name=f"{name}_free")
    right = body.add_body(name=f"{name}_right")  # rigidly joined: no joint
    box = mujoco.mjtGeom.mjGEOM_BOX
    frames = panel_grasp_frames(width, grasp_yaw)
    for half, side, sign in ((body, "left", 1.0), (right, "right", -1.0)):
        mass, com, inertia = panel_inertial(width, grasp_yaw, side=side)
        half.mass, half.ipos, half.fullinertia = mass, com, [
            inertia[0, 0], inertia[1, 1], inertia[2, 2],
            inertia[0, 1], inertia[0, 2], inertia[1, 2]]
        half.explicitinertial = True
        half.add_geom(
            name=f"{name}_plate" + ("" if side == "left" else "_right"), type=box,
            size=[width / 4, PANEL_DEPTH / 2, PANEL_THICKNESS / 2], pos=[sign * width / 4, 0, 0],
            rgba=[0.3, 0.55, 0.8, 1.0], friction=[0.4, 0.005, 1e-4],
        )
        k = 0 if side == "left" else 1
        half.add_geom(
            name=f"{name}_handle_{side}", type=box, size=list(HANDLE_SIZE),
            pos=[*frames[k, :2, 3], PANEL_THICKNESS / 2 + HANDLE_SIZE[2]],
            quat=[np.cos(grasp_yaw / 2), 0.0, 0.0, np.sin(grasp_yaw / 2)],
            rgba=[0.2, 0.2, 0.25, 1.0],
        )
        site_quat = np.zeros(4)
        mujoco.mju_mat2Quat(site_quat, frames[k, :3, :3].ravel())
        half.add_site(
            name=f"{name}_grasp_{side}", pos=list(frames[k, :3, 3]), quat=list(site_quat),
            size=[0.008], rgba=[1, 0.6, 0, 1], group=4,
        )
    right.add_site(name=f"{name}_mid", size=[0.006], rgba=[1, 1, 1, 1], group=4)
    for kind, sensor in zip(MID_SENSORS, (mujoco.mjtSensor.mjSENS_FORCE,
                                          mujoco.mjtSensor.mjSENS_TORQUE), strict=True):
        if spec is not None:
            spec.add_sensor(name=f"{name}_mid_{kind}", type=sensor,
                            objtype=mujoco.mjtObj.mjOBJ_SITE, objname=f"{name}_mid")
    body.add_site(name=f"{name}_centre", size=[0.006], rgba=[1, 1, 1, 1], group=4)
    if support:
        top = float(pos[2]) - PANEL_THICKNESS / 2
        parent.add_geom(
            name=f"{name}_support", type=box, size=[SUPPORT_HALF, SUPPORT_HALF, top / 2],
            pos=[float(pos[0]), float(pos[1]), top / 2], rgba=[0.55, 0.55, 0.55, 1.0],
            friction=[0.4, 0.005, 1e-4],
        )
    return body


def _box_inertia(mass: float, half: Sequence[float]) -> np.ndarray:
    a, b, c = (2.0 * np.asarray(half)) ** 2
    return mass / 12.0 * np.diag([b + c, a + c, a + b])


def panel_inertial(width: float, grasp_yaw: float = 0.0, mass_scale: float = 1.0,
                   side: str | None = None) -> tuple[float, np.ndarray, np.ndarray]:
    """Mass (kg), centre of mass (3,) and inertia about it (3, 3) in the panel frame.

    The plate weighs ``PANEL_AREAL_DENSITY * width * 0.2 m`` (times ``mass_scale``), each
    handle block :data:`HANDLE_MASS`; solid boxes, combined with the parallel-axis theorem.
    ``side="left"`` / ``"right"``: one half (the half plate at x > 0 / x < 0 and its handle),
    the two rigid bodies of :func:`add_panel`; ``None``: the whole panel.
    """
    signs = {None: (1.0, -1.0), "left": (1.0,), "right": (-1.0,)}
    if side not in signs:
        raise ValueError(f"`side` must be None, 'left' or 'right'; got {side!r}")
    plate = PANEL_AREAL_DENSITY * width * PANEL_DEPTH * mass_scale
    if side is None:
        parts = [(plate, np.zeros(3), _box_inertia(plate, (width / 2, PANEL_DEPTH / 2,
                                                           PANEL_THICKNESS / 2)))]
    else:
        parts = [(plate / 2, np.array([signs[side][0] * width / 4, 0.0, 0.0]),
                  _box_inertia(plate / 2, (width / 4, PANEL_DEPTH / 2, PANEL_THICKNESS / 2)))]
    c, s = np.cos(grasp_yaw), np.sin(grasp_yaw)
    rot = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    handle = rot @ _box_inertia(HANDLE_MASS, HANDLE_SIZE) @ rot.T
    for sign in signs[side]:
        parts.append((HANDLE_MASS, np.array([sign * grasp_offset(width), 0.0,
                                              PANEL_THICKNESS / 2 + HANDLE_SIZE[2]]), handle))
    mass = sum(m for m, _, _ in parts)
    com = sum(m * p for m, p, _ in parts) / mass
    inertia = np.zeros((3, 3))
    for m, p, i in parts:
        d = p - com
        inertia += i + m * (d @ d * np.eye(3) - np.outer(d, d))
    return float(mass), com, inertia


def panel_grasp_frames(width: float, grasp_yaw: float = 0.0) -> np.ndarray:
    """Both grasp poses in the panel frame, shape (2, 4, 4) (left, right).

    The TCP's z axis points down onto the handle (opposite the panel normal); ``grasp_yaw``
    turns the hand about that axis relative to the panel's x axis. The TCP sits
    :func:`grasp_height` above the mid-plane (fingertips 5 mm above the plate).
    """
    off = grasp_offset(width)
    c, s = np.cos(grasp_yaw), np.sin(grasp_yaw)
    # columns: TCP x, y, z axes in the panel frame (z down, x along panel y at grasp_yaw = 0)
    rot = np.array([[c, s, 0.0], [s, -c, 0.0], [0.0, 0.0, -1.0]])  # R_z(yaw) diag(1, -1, -1)
    frames = np.tile(np.eye(4), (2, 1, 1))
    for i, sign in enumerate((1.0, -1.0)):
        frames[i, :3, :3] = rot
        frames[i, :3, 3] = (sign * off, 0.0, grasp_height())
    return frames


def _rotz(angle: np.ndarray) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    out = np.zeros((*np.shape(angle), 3, 3))
    out[..., 0, 0], out[..., 0, 1], out[..., 1, 0], out[..., 1, 1] = c, -s, s, c
    out[..., 2, 2] = 1.0
    return out


def panel_rotation_trajectory(
    panel_pose: np.ndarray, grasps: np.ndarray, angle: float, duration: float, times: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Rotate the panel frame about its normal by ``angle`` with a minimum-jerk profile.

    .. math:: T_{W,G_i}(t) = T_{W,P_0}\\, R_z(\\theta(t))\\, T_{P,G_i},\\qquad
              \\theta(t) = \\theta_f\\, s(t / T)

    Parameters
    ----------
    panel_pose : ndarray, shape (4, 4)
        Initial panel frame in the world.
    grasps : ndarray, shape (2, 4, 4)
        Grasp frames in the panel frame (:func:`panel_grasp_frames`).
    angle : float
        Final rotation about the panel normal (rad, counter-clockwise positive).
    duration : float
        Duration of the rotation (s); the panel holds still afterwards.
    times : ndarray, shape (n,)
        Sample times (s).

    Returns
    -------
    grasp_poses : ndarray, shape (n, 2, 4, 4)
        World grasp frames (left, right) over time.
    theta : ndarray, shape (n,)
        Panel angle.
    omega : ndarray, shape (n,)
        Panel angular velocity about the normal (rad/s).
    """
    s, ds, _ = minimum_jerk(np.asarray(times) / duration)
    theta, omega = angle * s, angle * ds / duration
    panel = np.einsum("ij,njk->nik", panel_pose, _homogeneous(_rotz(theta)))
    return np.einsum("nij,gjk->ngik", panel, grasps), theta, omega


def _homogeneous(rot: np.ndarray) -> np.ndarray:
    out = np.zeros((*rot.shape[:-2], 4, 4))
    out[..., :3, :3] = rot
    out[..., 3, 3] = 1.0
    return out
