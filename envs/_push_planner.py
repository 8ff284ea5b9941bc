"""Geometry of the box-dragging demonstrator of :mod:`mp_gym.envs.panda_box_push` (pure numpy).

The rod stands inside the open box, pressed into one inner corner. Pulled by that corner the box
behaves like a trailer: its centre follows the rod with the corner's diagonal aligned to the
direction of motion, and the rod can steer it (turn rate at most ``v tan(cone) / ell``) as long
as the pull stays inside the corner's cone. The box is therefore driven like a car whose heading
is the diagonal of the corner in use: a Dubins path (shortest path of bounded curvature, Dubins
1957) from the start pose to a pre-goal pose, then a straight pull into the target, so that the
box arrives with the target yaw. A pure-pursuit law (Coulter 1992) on the measured box pose turns
the path into rod positions.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

__all__ = [
    "DragPlan",
    "DubinsPath",
    "corner_heading",
    "dubins_path",
    "dubins_words",
    "plan_drag",
    "pursuit_rod_target",
    "wrap",
]


def wrap(angle: np.ndarray | float) -> np.ndarray | float:
    """Wrap angles to [-pi, pi)."""
    return (np.asarray(angle) + np.pi) % (2.0 * np.pi) - np.pi


def _unit(angle: float) -> np.ndarray:
    return np.array([np.cos(angle), np.sin(angle)])


class DubinsPath(NamedTuple):
    """A sampled planar path: points (n, 2), headings (n,), arc length (n,)."""

    points: np.ndarray
    headings: np.ndarray
    arclength: np.ndarray


def _sample_arc(p: np.ndarray, th: float, turn: int, angle: float, radius: float, step: float):
    # ``angle`` is a length (m) for a straight piece (turn 0), an angle (rad) otherwise
    n = max(2, int(np.ceil(abs(angle) * (1.0 if turn == 0 else radius) / step)) + 1)
    s = np.linspace(0.0, abs(angle), n)
    if turn == 0:
        pts = p[None] + s[:, None] * _unit(th)[None]
        return pts, np.full(n, th)
    centre = p + turn * radius * _unit(th + np.pi / 2)
    heading = th + turn * s
    pts = centre[None] - turn * radius * np.stack(
        [np.cos(heading + np.pi / 2), np.sin(heading + np.pi / 2)], axis=1
    )
    return pts, heading


def _sample_word(start, th0, t0, a0, heading, straight, t1, a1, radius, step) -> DubinsPath:
    pts0, h0 = _sample_arc(start, th0, t0, a0, radius, step)
    pts1, h1 = _sample_arc(pts0[-1], heading, 0, straight, radius, step)
    pts2, h2 = _sample_arc(pts1[-1], heading, t1, a1, radius, step)
    points = np.vstack([pts0, pts1[1:], pts2[1:]])
    headings = np.concatenate([h0, h1[1:], h2[1:]])
    seg = np.linalg.norm(np.diff(points, axis=0), axis=1)
    return DubinsPath(points, headings, np.concatenate([[0.0], np.cumsum(seg)]))


def dubins_words(
    start: np.ndarray, th0: float, goal: np.ndarray, th1: float, radius: float, step: float = 0.002
) -> list[DubinsPath]:
    """Every feasible curve-straight-curve path (LSL, LSR, RSL, RSR) between two planar poses.

    Parameters
    ----------
    start, goal : ndarray, shape (2,)
        Start and goal positions (m).
    th0, th1 : float
        Start and goal headings (rad).
    radius : float
        Turning radius (m).
    step : float, optional
        Sampling distance along the path (m).
    """
    words = []
    for t0 in (1, -1):
        for t1 in (1, -1):
            c0 = start + t0 * radius * _unit(th0 + np.pi / 2)
            c1 = goal + t1 * radius * _unit(th1 + np.pi / 2)
            d = c1 - c0
            dist = float(np.hypot(*d))
            phi = float(np.arctan2(d[1], d[0]))
            if t0 == t1:
                heading = phi
            else:  # inner tangent between circles turning in opposite directions
                if dist < 2.0 * radius:
                    continue
                heading = phi + t0 * np.arcsin(2.0 * radius / dist)
            a0 = float((t0 * (heading - th0)) % (2 * np.pi))
            a1 = float((t1 * (th1 - heading)) % (2 * np.pi))
            tan0 = c0 - t0 * radius * _unit(heading + np.pi / 2)
            tan1 = c1 - t1 * radius * _unit(heading + np.pi / 2)
            straight = float(np.hypot(*(tan1 - tan0)))
            words.append(_sample_word(start, th0, t0, a0, heading, straight, t1, a1, radius, step))
    return words


def dubins_path(
    start: np.ndarray, th0: float, goal: np.ndarray, th1: float, radius: float, step: float = 0.002
) -> DubinsPath:
    """Shortest curve-straight-curve path between two planar poses (Dubins 1957).

    Parameters are those of :func:`dubins_words`; LSL and RSR always exist.
    """
    return min(dubins_words(start, th0, goal, th1, radius, step), key=lambda p: p.arclength[-1])


class DragPlan(NamedTuple):
    """A drag: pull with corner ``corner`` along ``path``, switch to ``final_corner`` at the
    end of ``path`` (the rod crosses the box interior) and pull along ``final_path``."""

    corner: int
    path: DubinsPath
    final_corner: int
    final_path: DubinsPath


def corner_heading(yaw: float, corner: int) -> float:
    """Direction of inner corner ``corner`` (0..3, counter-clockwise from +x+y) at box ``yaw``."""
    return yaw + np.pi / 4 + corner * np.pi / 2


def _straight(start: np.ndarray, heading: float, length: float, step: float = 0.002):
    n = max(2, int(np.ceil(length / step)) + 1)
    s = np.linspace(0.0, length, n)
    return DubinsPath(start[None] + s[:, None] * _unit(heading)[None], np.full(n, heading), s)


def _outside(path: DubinsPath, hitch: float, r_min: float, r_max: float, y_max: float,
             x_min: float) -> float:
    rod = path.points + hitch * np.stack([np.cos(path.headings), np.sin(path.headings)], axis=1)
    r = np.hypot(rod[:, 0], rod[:, 1])
    return float(np.maximum.reduce(
        [r_min - r, r - r_max, np.abs(rod[:, 1]) - y_max, x_min - rod[:, 0], np.zeros(len(r))]
    ).max())


def plan_drag(
    box_xy: np.ndarray,
    box_yaw: float,
    target_xy: np.ndarray,
    target_yaw: float,
    *,
    radius: float = 0.12,
    final_pull: float = 0.15,
    reach: tuple[float, float] = (0.34, 0.76),
    y_max: float = 0.52,
    x_min: float = 0.12,
    hitch: float = 0.0,
) -> DragPlan:
    """Choose the corners and the box-centre path of the shortest drag inside the workspace.

    With corner ``j`` the box heading is ``corner_heading(yaw, j)``. The box is pulled by
    corner ``j`` along a Dubins path to the pre-goal ``target - final_pull * u(h_k)``, where
    it arrives with the target yaw; the rod then moves to corner ``k`` and pulls straight along
    ``h_k = corner_heading(target_yaw, k)`` into the target (a corner switch changes the
    heading, not the yaw). Every (j, k) and every Dubins word is a candidate; the shortest one
    whose rod positions (``hitch`` ahead of the centre) stay within ``reach`` (m) of the robot
    base (origin), ``|y| <= y_max`` and ``x >= x_min`` wins, else the one that leaves that
    region least.
    """
    r_min, r_max = reach
    limits = (hitch, r_min, r_max, y_max, x_min)
    best = None
    for k in range(4):
        h_k = corner_heading(target_yaw, k)
        pre = target_xy - final_pull * _unit(h_k)
        final = _straight(pre, h_k, final_pull)
        out_final = _outside(final, *limits)
        for j in range(4):
            th0 = corner_heading(box_yaw, j)
            th1 = corner_heading(target_yaw, j)
            for path in dubins_words(box_xy, th0, pre, th1, radius):
                outside = max(out_final, _outside(path, *limits))
                switch = 0.05 if j != k else 0.0  # the switch costs about 0.05 m of pulling
                key = (outside > 0.0, outside, path.arclength[-1] + switch)
                if best is None or key < best[0]:
                    best = (key, DragPlan(j, path, k, final))
    assert best is not None
    return best[1]


def pursuit_rod_target(
    path: DubinsPath,
    index: int,
    box_xy: np.ndarray,
    heading: float,
    hitch: float,
    rod_xy: np.ndarray,
    step: float,
    *,
    lookahead: float = 0.05,
    cone: float = 0.7,
    trailer_length: float | None = None,
) -> tuple[np.ndarray, int, float]:
    """Rod position for one control step of the pure-pursuit drag.

    Parameters
    ----------
    path : DubinsPath
        Box-centre path.
    index : int
        Progress index on the path (never decreases).
    box_xy : ndarray, shape (2,)
        Measured box centre.
    heading : float
        Measured heading of the corner in use (rad).
    hitch : float
        Distance from the box centre to the rod axis in the corner (m).
    rod_xy : ndarray, shape (2,)
        Rod position commanded at the previous step.
    step : float
        Distance the rod moves in this control step (m): pull speed times the step duration.
    lookahead, cone : float, optional
        Pure-pursuit look-ahead distance (m) and largest angle between the pull and the diagonal
        (rad; the corner's cone is pi/4 plus the friction angle).
    trailer_length : float, optional
        Effective trailer length (m): the box turns at ``v_lateral / trailer_length``; defaults
        to ``hitch`` (an ideal trailer). A sliding box turns slower than an ideal trailer.

    Returns
    -------
    rod_xy : ndarray, shape (2,)
        Commanded rod position.
    index : int
        Updated progress index.
    remaining : float
        Distance from the box to the end of the path along the heading (m).
    """
    window = path.points[index : index + 40]
    index += int(np.argmin(np.linalg.norm(window - box_xy, axis=1)))
    goal = path.points[-1]
    remaining = float(np.dot(goal - box_xy, _unit(heading)))
    s_look = path.arclength[index] + lookahead
    if s_look <= path.arclength[-1]:
        look = path.points[int(np.searchsorted(path.arclength, s_look))]
    else:
        look = goal + (s_look - path.arclength[-1]) * _unit(path.headings[-1])
    delta = look - box_xy
    alpha = float(wrap(np.arctan2(delta[1], delta[0]) - heading))
    curvature = 2.0 * np.sin(alpha) / lookahead
    length = hitch if trailer_length is None else trailer_length
    lateral = float(np.clip(length * curvature, -np.tan(cone), np.tan(cone)))
    direction = _unit(heading) + lateral * _unit(heading + np.pi / 2)
    direction /= np.linalg.norm(direction)
    # The rod moves by ``step``; drifting off the corner (it should not, the box only moves when
    # pushed) is pulled back with a gain of 0.2 per step.
    corner = box_xy + hitch * _unit(heading)
    rod = rod_xy + step * direction + 0.05 * (corner - rod_xy)
    return rod, index, remaining
