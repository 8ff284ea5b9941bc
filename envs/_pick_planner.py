"""Waypoint plan of the PandaPickPlace demonstrator: TCP poses and the timed gripper events.

No robot is needed here: the plan is a function of the context, the start pose of the TCP and
the time, so the step-based demonstrator, the recorded demonstrations and the episodic
adapter all use the same motion.

Timeline (s, :data:`PHASES`): approach above the cube (0 → 0.9, turning the hand to the cube's
yaw), descend (→ 1.3), close the gripper at :data:`CLOSE_TIME` and hold still (→ 1.55), lift
by :data:`CLEARANCE` (→ 2.0), carry to the goal (→ 2.9; air goals end here: the TCP holds the
cube at the goal), table goals descend onto the goal (→ 3.3), open at :data:`OPEN_TIME`
(→ 3.55) and retreat upwards (→ :data:`MOVE_TIME` = 3.9). Every segment is a minimum-jerk
interpolation (Flash & Hogan 1985) of the position; the orientation is constant after the
approach (slerp with the same phase during it).
"""

from __future__ import annotations

import numpy as np

from mp_gym.policies._rotations import minimum_jerk, quaternion_product, quaternion_slerp

__all__ = [
    "CLEARANCE",
    "CLOSE_TIME",
    "CUBE_HALF",
    "GRASP_DEPTH",
    "MOVE_TIME",
    "OPEN_TIME",
    "PHASES",
    "grasp_yaw",
    "gripper_schedule",
    "is_table_goal",
    "pick_place_poses",
]

CUBE_HALF = 0.025
"""Half side of the cube (m)."""
GRASP_DEPTH = -0.006
"""TCP height relative to the cube centre in the grasp (m): the fingertips, 9 mm below the
TCP site of the Panda model, stay 1 cm above the table and the 5.4 cm pads cover 4 cm of the
cube's faces."""
CLEARANCE = 0.08
"""Height of the approach / lift waypoints above the grasp and place poses (m)."""
TABLE_GOAL_MAX_Z = CUBE_HALF + 0.005
"""Goals with z at most this are on the table (the cube must be released there)."""
PHASES = {"approach": 0.9, "descend": 1.3, "close": 1.55, "lift": 2.0, "carry": 2.9,
          "place": 3.3, "open": 3.55, "retreat": 3.9}
"""End time (s) of every phase."""
CLOSE_TIME = PHASES["descend"]
OPEN_TIME = PHASES["place"]
MOVE_TIME = PHASES["retreat"]


def is_table_goal(goal_z: float) -> bool:
    """Whether a goal height (m, cube centre) is on the table (release) or in the air (hold)."""
    return float(goal_z) <= TABLE_GOAL_MAX_Z


def grasp_yaw(cube_yaw: float, home_axis_yaw: float) -> float:
    """Hand yaw (rad, about world z, relative to home) that aligns the fingers with two faces.

    A cube is symmetric under quarter turns, so the offset is reduced to [−π/4, π/4): the
    hand never turns more than 45° from home (the wrist stays near the middle of its range).
    """
    d = float(cube_yaw) - float(home_axis_yaw)
    return (d + np.pi / 4) % (np.pi / 2) - np.pi / 4


def _yaw_quat(angle: float) -> np.ndarray:
    return np.array([np.cos(angle / 2), 0.0, 0.0, np.sin(angle / 2)])


def pick_place_poses(context: np.ndarray, times: np.ndarray, start_pos: np.ndarray,
                     start_quat: np.ndarray, home_axis_yaw: float = 0.0) -> np.ndarray:
    """TCP poses (n, 7) (position, quaternion wxyz) of the demonstration at ``times`` (s).

    Parameters
    ----------
    context : ndarray, shape (6,)
        ``(cube_x, cube_y, cube_yaw, goal_x, goal_y, goal_z)``.
    times : ndarray, shape (n,)
        Sample times from the episode start (s); beyond :data:`MOVE_TIME` the pose holds.
    start_pos, start_quat : ndarray
        TCP pose at the episode start (the home pose, TCP pointing down).
    home_axis_yaw : float
        World yaw (rad) of the fingers' closing axis at the start pose.
    """
    cx, cy, cyaw, gx, gy, gz = (float(v) for v in context)
    times = np.asarray(times, dtype=float)
    grasp = np.array([cx, cy, CUBE_HALF + GRASP_DEPTH])
    place = np.array([gx, gy, gz + GRASP_DEPTH])
    table = is_table_goal(gz)
    up = np.array([0.0, 0.0, CLEARANCE])
    above_place = place + up if table else place
    lift = grasp + up
    if not table:  # air goals: rise at least to the goal height before carrying
        lift[2] = max(lift[2], place[2])
    waypoints = [  # (end time, position)
        (PHASES["approach"], grasp + up), (PHASES["descend"], grasp),
        (PHASES["close"], grasp), (PHASES["lift"], lift), (PHASES["carry"], above_place),
        (PHASES["place"], place), (PHASES["open"], place),
        (PHASES["retreat"], place + (up if table else 0.0)),
    ]
    pos = np.repeat(np.asarray(start_pos, dtype=float)[None], len(times), axis=0)
    t0, p0 = 0.0, np.asarray(start_pos, dtype=float)
    for t1, p1 in waypoints:
        s = minimum_jerk((times - t0) / (t1 - t0))[0]
        inside = times > t0
        pos[inside] = p0 + s[inside, None] * (p1 - p0)
        t0, p0 = t1, p1
    q_start = np.asarray(start_quat, dtype=float)
    q_grasp = quaternion_product(_yaw_quat(grasp_yaw(cyaw, home_axis_yaw)), q_start)
    s = minimum_jerk(times / PHASES["approach"])[0]
    quat = quaternion_slerp(q_start, q_grasp, s)
    return np.concatenate([pos, quat], axis=1)


def gripper_schedule(context: np.ndarray, times: np.ndarray, time_scale: float = 1.0,
                     closed: float = -1.0, opened: float = 1.0) -> np.ndarray:
    """Gripper actions (n,) at ``times``: open, closed from ``CLOSE_TIME``, open again from
    ``OPEN_TIME`` on table goals (air goals stay closed).

    ``time_scale`` stretches both events with the movement (the episodic env's duration
    parameter scales the primitive's execution time by the same factor).
    """
    times = np.asarray(times, dtype=float)
    out = np.full(times.shape, float(opened))
    out[times >= CLOSE_TIME * time_scale] = closed
    if is_table_goal(np.asarray(context, dtype=float)[5]):
        out[times >= OPEN_TIME * time_scale] = opened
    return out
