"""Dubins paths for the box-pushing demonstrator of :mod:`mp_gym.envs.panda_box_push` (numpy).

A box pushed at one face by a point rod turns towards the push direction when the rod slides
off the face centre, so it is driven like a car of bounded turn rate whose heading is the
pushed face's inward normal: the demonstrator plans the shortest path of bounded curvature
(Dubins 1957) from the start pose to the target with the final heading that gives the target
yaw, and a pure-pursuit law (Coulter 1992) on the measured box pose steers along it.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

__all__ = ["DubinsPath", "dubins_path", "dubins_words", "wrap"]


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
