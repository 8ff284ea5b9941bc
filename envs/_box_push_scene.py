"""Scene parts and geometry of :mod:`mp_gym.envs.panda_box_push`: the closed box, the rod, the
task's dimensions and tolerances, and the yaw error of the square box."""

from __future__ import annotations

import mujoco
import numpy as np

__all__ = ["BOX_HALF", "BOX_HEIGHT", "BOX_MASS", "BOX_START", "DEMO_SUCCESS_RATE",
           "MIN_DISTANCE", "POS_TOL", "ROD_LENGTH", "ROD_RADIUS", "START_SHIFT", "START_YAW",
           "TIP_HEIGHT", "YAW_TOL", "add_closed_box", "add_rod", "box_yaw", "wrap",
           "yaw_error"]

BOX_START = np.array([0.45, 0.0])
BOX_HALF, BOX_HEIGHT, BOX_MASS = 0.05, 0.05, 0.5
ROD_RADIUS, ROD_LENGTH = 0.01, 0.12
TIP_HEIGHT = 0.015  # rod tip above the table while pushing
POS_TOL, YAW_TOL, MIN_DISTANCE = 0.05, 0.25, 0.3
START_SHIFT, START_YAW = 0.05, np.pi / 6  # box start offset ranges (m, rad)
DEMO_SUCCESS_RATE = 0.98
"""Demonstrator success rate on the 100 held-out contexts of ``benchmarks/bench_success.py``
(evaluation seeds 10000…, randomised physics); 28/30 on the training seeds 0..29."""


def wrap(angle: float) -> float:
    """Angle wrapped to [−π, π)."""
    return float((angle + np.pi) % (2.0 * np.pi) - np.pi)


def yaw_error(yaw: float, target: float) -> float:
    """Yaw error (rad, in [0, π/4]) of the square box: modulo a quarter turn."""
    quarter = np.pi / 2
    return float(abs((yaw - target + quarter / 2) % quarter - quarter / 2))


def box_yaw(quat: np.ndarray) -> float:
    """Yaw (rad) of a unit quaternion wxyz."""
    w, x, y, z = quat
    return float(np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z)))


def add_closed_box(parent: mujoco.MjsBody, name: str = "box") -> mujoco.MjsBody:
    """Closed box (free body ``<name>``, geom ``<name>_geom``), 10 × 10 × 5 cm, 0.5 kg."""
    body = parent.add_body(name=name, pos=[*BOX_START, BOX_HEIGHT / 2])
    body.add_freejoint(name=f"{name}_free")
    body.add_geom(
        name=f"{name}_geom", type=mujoco.mjtGeom.mjGEOM_BOX,
        size=[BOX_HALF, BOX_HALF, BOX_HEIGHT / 2], mass=BOX_MASS, friction=[0.4, 0.005, 1e-4],
        priority=1, rgba=[0.85, 0.45, 0.2, 1.0],
    )
    return body


def add_rod(hand: mujoco.MjsBody, tcp_offset: float = 0.1034) -> None:
    """A rod along the hand's z axis ending ``ROD_LENGTH`` beyond the TCP (site ``rod_tip``)."""
    tip = tcp_offset + ROD_LENGTH
    hand.add_geom(
        name="rod", type=mujoco.mjtGeom.mjGEOM_CAPSULE,
        fromto=[0, 0, 0.06, 0, 0, tip - ROD_RADIUS],
        size=[ROD_RADIUS, 0, 0], mass=0.05, friction=[0.1, 0.005, 1e-4], priority=2,
        rgba=[0.7, 0.7, 0.75, 1.0],
    )
    hand.add_site(name="rod_tip", pos=[0, 0, tip], size=[0.005], group=4)
