"""Goal markers that read at 320 × 240: visual-only geoms (no contacts, no mass).

A marker is added to a (mocap) body that the task moves to the goal at reset; it never
touches the physics (``contype = conaffinity = 0``, ``group`` 2 of the visual geoms).
"""

from __future__ import annotations

import mujoco
import numpy as np

__all__ = ["GOAL_RGBA", "OUTLINE_BAR", "add_goal_marker", "add_outline_marker", "outline_geoms",
           "set_outline"]

GOAL_RGBA = (0.1, 0.9, 0.2, 0.55)
"""Translucent green of every goal marker (the arm is grey, the table brown)."""


def _visual(body: mujoco.MjsBody, **kwargs: object) -> None:
    body.add_geom(contype=0, conaffinity=0, group=2, mass=0.0, **kwargs)


def add_goal_marker(body: mujoco.MjsBody, *, radius: float = 0.03, axis_length: float = 0.1,
                    pin_length: float = 0.6, pin_sign: float = -1.0) -> None:
    """A goal pose: a translucent sphere, its x/y/z axes (red, green, blue) and a pin.

    The sphere (``radius``, m; 2.5 cm is about 5 px across at 320 × 240 from 2 m) marks the
    position, the axes of ``axis_length`` the orientation the TCP frame must take, and a thin
    pin of ``pin_length`` along ``pin_sign`` × the body's z axis shows where the goal stands
    over the table (the table hides the part below its top): ``pin_sign = +1`` for goals
    whose z axis points down, as a TCP pointing at the table does.
    """
    _visual(body, type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[radius, 0, 0], rgba=list(GOAL_RGBA))
    for axis, rgba in ((0, [0.9, 0.1, 0.1, 0.9]), (1, [0.1, 0.8, 0.1, 0.9]),
                       (2, [0.15, 0.3, 1.0, 0.9])):
        end = [0.0, 0.0, 0.0]
        end[axis] = axis_length
        _visual(body, type=mujoco.mjtGeom.mjGEOM_CAPSULE, fromto=[0, 0, 0, *end],
                size=[0.006, 0, 0], rgba=rgba)
    _visual(body, type=mujoco.mjtGeom.mjGEOM_CYLINDER,
            fromto=[0, 0, pin_sign * radius, 0, 0, pin_sign * pin_length],
            size=[0.003, 0, 0], rgba=[0.1, 0.6, 0.15, 0.6])


OUTLINE_BAR = 0.008
"""Half-thickness (m) of the bars of :func:`add_outline_marker`."""


def _edges(half_x: float, half_y: float) -> list[tuple[list[float], list[float]]]:
    """(pos, size) of the four bars of a ``2 half_x × 2 half_y`` outline."""
    b = OUTLINE_BAR
    return [([0.0, half_y, 0.0], [half_x + b, b, b / 2]),
            ([0.0, -half_y, 0.0], [half_x + b, b, b / 2]),
            ([half_x, 0.0, 0.0], [b, half_y, b / 2]),
            ([-half_x, 0.0, 0.0], [b, half_y, b / 2])]


def add_outline_marker(body: mujoco.MjsBody, name: str, half_x: float, half_y: float) -> None:
    """A rectangle outline (four green bars) in the body's x-y plane.

    Marks where a flat object must end up. The bars are named ``<name>_edge0`` … ``3``; a
    task resizes them per context with :func:`set_outline` (no rebuild).
    """
    for i, (pos, size) in enumerate(_edges(half_x, half_y)):
        _visual(body, name=f"{name}_edge{i}", type=mujoco.mjtGeom.mjGEOM_BOX, pos=pos,
                size=size, rgba=[0.1, 0.9, 0.2, 0.8])


def outline_geoms(model: mujoco.MjModel, name: str) -> list[int]:
    """Geom ids of the outline ``name`` in a compiled model."""
    return [model.geom(f"{name}_edge{i}").id for i in range(4)]


def set_outline(model: mujoco.MjModel, geoms: list[int], half_x: float, half_y: float) -> None:
    """Resize an outline of :func:`add_outline_marker` in the compiled model."""
    for g, (pos, size) in zip(geoms, _edges(half_x, half_y), strict=True):
        model.geom_pos[g] = pos
        model.geom_size[g] = size
        model.geom_rbound[g] = float(np.linalg.norm(size))
