"""Hinged door with a spring-loaded lever handle and a contact latch; door-frame kinematics.

Pieces of :mod:`mp_gym.envs.panda_door_open` that need no robot:

- :func:`add_door` builds one door in a scene spec: a static frame body (the door's closed
  pose, movable in the compiled model through ``body_pos``), the door leaf on a hinge joint
  (range [0, 1.6] rad: it opens towards the robot only), and a lever handle on a second hinge
  joint normal to the leaf with a return spring (stiffness :data:`HANDLE_STIFFNESS`, preloaded
  against its lower limit). The **latch** is contact only: a tongue fixed to the handle
  reaches past the leaf's free edge behind a catch block of the frame, so the closed door
  cannot swing open; lifting the lever by about :data:`UNLATCH_ANGLE` lowers the tongue
  below the catch. No equality constraint and no script.
- :func:`door_geometry` gives the positions (in the frame body) of the leaf, handle and catch
  for a leaf width, which the task writes into the compiled model at reset.
- :func:`grasp_pose` is the TCP pose that pinches the lever for a hinge angle and a lever angle
  (both fingers closing vertically on the 3 cm lever): the demonstrator follows it.

Conventions: the leaf's robot-side face lies in the plane x = frame x; side ``s = +1`` hinges
the leaf at the frame's +y edge (the free edge and the handle at −y), ``s = −1`` mirrors it.
A positive hinge angle opens the leaf towards the robot (−x); a positive handle angle lifts
the lever tip (the lever points towards the hinge).
"""

from __future__ import annotations

import mujoco
import numpy as np

__all__ = [
    "DOOR_HEIGHT",
    "HANDLE_HEIGHT",
    "HANDLE_STIFFNESS",
    "LEVER_GRASP",
    "UNLATCH_ANGLE",
    "add_door",
    "door_geometry",
    "grasp_pose",
]

DOOR_HEIGHT = 0.25
THICKNESS = 0.02
HANDLE_HEIGHT = 0.25
"""Height of the handle spindle above the table (m); the leaf spans 0.02–0.27 m (a low
cabinet door: the hand reaches the lever from above, its palm passing over the leaf)."""
LEAF_TOP = 0.02
"""Height of the leaf's top edge above the spindle (m)."""
HANDLE_INSET = 0.05
"""Spindle distance from the free edge (m)."""
SPINDLE = 0.04
"""Spindle length in front of the leaf (m): the lever's centre line is this far out, so the
far finger fits between the lever and the leaf."""
LEVER = (0.0075, 0.05, 0.015)
"""Half sizes of the lever (m): depth (x), length along the leaf (0.10 m), height (3 cm)."""
LEVER_GRASP = 0.07
"""Grasp point along the lever from the spindle (m)."""
HANDLE_STIFFNESS = 0.3
"""Return spring of the handle (N·m/rad), preloaded by 0.1 rad against the lower limit."""
HANDLE_RANGE = (0.0, 0.8)
TONGUE_HALF = (0.005, 0.012, 0.005)
"""Half sizes of the latch tongue (m); it ends 2 cm past the free edge."""
CATCH_HALF = (0.008, 0.009, 0.012)
"""Half sizes of the catch block (m), 1 mm on the robot side of the tongue, from 2 mm to
2 cm past the free edge."""
UNLATCH_ANGLE = 0.34
"""Lever angle (rad) above which the tongue clears the catch (geometry: the tongue's upper
edge, 5.2 cm from the spindle where the catch begins, must drop by 1.7 cm)."""
LEAF_MASS = 1.0
GRASP_HEIGHT = 0.005
"""TCP height above the lever's centre line in the grasp (m): the 5.4 cm pads cover the 3 cm
lever, the palm stays 3 cm above the leaf's top edge."""
GRIPPER_PREOPEN = 0.035
"""Gripper opening (m) of the approach: the fingers straddle the 1.5 cm deep lever with 1 cm
clearance on each side and the far finger stays 1 cm off the leaf."""


def door_geometry(width: float, side: float) -> dict[str, np.ndarray]:
    """Positions (frame-body coordinates, m) of the door parts for a leaf ``width``.

    Keys: ``hinge`` (hinge axis point), ``leaf`` (leaf centre relative to the hinge),
    ``handle`` (spindle point relative to the hinge, on the lever's centre line), ``catch``
    (catch block centre in the frame body), ``tongue`` (tongue centre in the handle body).
    """
    s = float(side)
    hinge = np.array([THICKNESS / 2, s * width / 2, 0.0])
    return {
        "hinge": hinge,
        "leaf": np.array([0.0, -s * width / 2, LEAF_TOP - DOOR_HEIGHT / 2]),
        "handle": np.array([-THICKNESS / 2 - SPINDLE, -s * (width - HANDLE_INSET), 0.0]),
        "tongue": np.array([SPINDLE + THICKNESS / 2, -s * (HANDLE_INSET + 0.02 - TONGUE_HALF[1]),
                            0.0]),
        "catch": np.array([-0.004, -s * (width / 2 + 0.002 + CATCH_HALF[1]), 0.0]),
    }


def add_door(parent: mujoco.MjsBody, name: str, side: float, width: float = 0.4) -> None:
    """Add a door (frame body ``<name>``, hinge ``<name>_hinge``, handle ``<name>_handle``).

    The frame body sits at the handle height; the leaf spans ±``DOOR_HEIGHT``/2 about it.
    Geoms: ``<name>_leaf``, ``<name>_lever``, ``<name>_spindle``, ``<name>_tongue``,
    ``<name>_catch`` (and the frame posts).
    """
    s = float(side)
    geo = door_geometry(width, s)
    box = mujoco.mjtGeom.mjGEOM_BOX
    frame = parent.add_body(name=name, pos=[0.6, 0.0, HANDLE_HEIGHT])
    frame.add_geom(name=f"{name}_catch", type=box, size=list(CATCH_HALF), pos=list(geo["catch"]),
                   rgba=[0.4, 0.4, 0.45, 1.0])
    leaf_body = frame.add_body(name=f"{name}_leaf_body", pos=list(geo["hinge"]))
    leaf_body.add_joint(name=f"{name}_hinge", type=mujoco.mjtJoint.mjJNT_HINGE,
                        axis=[0.0, 0.0, -s], range=[0.0, 1.6],
                        limited=mujoco.mjtLimited.mjLIMITED_TRUE, damping=0.2, frictionloss=0.1,
                        armature=0.01)
    leaf_body.add_geom(name=f"{name}_leaf", type=box,
                       size=[THICKNESS / 2, width / 2, DOOR_HEIGHT / 2], pos=list(geo["leaf"]),
                       mass=LEAF_MASS, rgba=[0.75, 0.6, 0.4, 1.0])
    handle = leaf_body.add_body(name=f"{name}_handle", pos=list(geo["handle"]))
    handle.add_joint(name=f"{name}_handle_joint", type=mujoco.mjtJoint.mjJNT_HINGE,
                     axis=[s, 0.0, 0.0], range=list(HANDLE_RANGE),
                     limited=mujoco.mjtLimited.mjLIMITED_TRUE, stiffness=HANDLE_STIFFNESS,
                     springref=-0.1, damping=0.02, armature=0.001)
    handle.add_geom(name=f"{name}_lever", type=box, size=list(LEVER),
                    pos=[0.0, s * LEVER[1], 0.0], mass=0.1, rgba=[0.8, 0.8, 0.85, 1.0],
                    friction=[0.8, 0.005, 1e-4])
    handle.add_geom(name=f"{name}_spindle", type=mujoco.mjtGeom.mjGEOM_CYLINDER,
                    fromto=[0.0, 0.0, 0.0, SPINDLE, 0.0, 0.0], size=[0.008, 0, 0], mass=0.05,
                    rgba=[0.8, 0.8, 0.85, 1.0])
    handle.add_geom(name=f"{name}_tongue", type=box, size=list(TONGUE_HALF),
                    pos=list(geo["tongue"]), mass=0.02, rgba=[0.9, 0.8, 0.2, 1.0])


def _rot_x(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def _rot_z(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


GRASP_ROT = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])
"""TCP orientation of the lever grasp with the door closed: the home orientation (pointing
down, the fingers closing along world x), so the fingers pinch the lever's front and back
faces and the far finger pulls on its back face. (A horizontal approach, fingers closing
vertically, is out of the Panda's reach at this height: joint 6 ends at 3.75 rad.)"""


def grasp_pose(frame_pos: np.ndarray, width: float, side: float, hinge_angle: float,
               handle_angle: float, standoff: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """TCP position (3,) and rotation (3, 3) pinching the lever at ``LEVER_GRASP``.

    .. math:: T_{W,TCP} = T_{W,F}\\, T_{F,H}\\, R_z(-s\\,\\theta)\\, T_{H,S}\\,
              R_x(s\\,\\varphi)\\, T_{S,G}

    with the frame F, hinge H, spindle S and grasp G (the lever point ``LEVER_GRASP`` from the
    spindle, :data:`GRASP_HEIGHT` above it); ``standoff`` lifts the TCP (m) for the approach.
    """
    s = float(side)
    geo = door_geometry(width, s)
    r_door = _rot_z(-s * hinge_angle)
    r_handle = _rot_x(s * handle_angle)
    grasp = np.array([0.0, s * LEVER_GRASP, GRASP_HEIGHT + standoff])
    pos = np.asarray(frame_pos) + geo["hinge"] + r_door @ (geo["handle"] + r_handle @ grasp)
    return pos, r_door @ r_handle @ GRASP_ROT
