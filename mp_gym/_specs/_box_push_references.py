"""Object-centric references of the contextual PandaBoxPush imitation.

A push depends on the target *relative to the box*, not on where the box is: the table is
isotropic, the box a plain square (its pose matters modulo a quarter turn) and the physics
mirror-symmetric. In the box start's frame (origin at its centre, x along one face normal) a
context is the target's position ``(u, v)`` and its yaw ``ψ`` relative to the box, modulo 90°.
Each demonstration therefore stands for eight: its quarter-turn rotations ``R_j`` (j = 0…3)
and their mirror images ``M`` (``v → −v``, ``ψ → −ψ``), moved rigidly onto any box start.

:func:`box_frame_target` maps a context to ``(u, v, ψ)``; :func:`nearest_image` finds the
reference and the symmetry whose image of the reference target is nearest to a context's;
:func:`move_path` moves a reference TCP path with it; :func:`select_references` picks
the reference set from training contexts by greedy farthest-point sampling in the same metric.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import NamedTuple

import numpy as np

__all__ = ["ImageMatch", "box_frame_target", "move_path", "nearest_image",
           "select_references"]

QUARTER = np.pi / 2


def wrap_quarter(angle: np.ndarray | float) -> np.ndarray:
    """Angle wrapped to [−45°, 45°) (the square box: modulo a quarter turn)."""
    return (np.asarray(angle) + QUARTER / 2) % QUARTER - QUARTER / 2


def _rot(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s], [s, c]])


def box_frame_target(contexts: np.ndarray, box_start: np.ndarray) -> np.ndarray:
    """Target in the box start's frame: ``(u, v, ψ)`` per context row.

    Parameters
    ----------
    contexts : array, shape (n, 6)
        Target x, y, yaw, box start offset dx, dy, dyaw.
    box_start : array, shape (2,)
        Nominal box start (the offsets are relative to it).

    Returns
    -------
    array, shape (n, 3)
        ``u, v`` (m) in the frame rotated by the box's start yaw, ``ψ`` (rad, [−π/4, π/4))
        the target yaw relative to the box yaw, modulo 90°.
    """
    contexts = np.atleast_2d(np.asarray(contexts, dtype=float))
    start = box_start + contexts[:, 3:5]
    d = contexts[:, :2] - start
    c, s = np.cos(contexts[:, 5]), np.sin(contexts[:, 5])
    u = c * d[:, 0] + s * d[:, 1]
    v = -s * d[:, 0] + c * d[:, 1]
    return np.column_stack([u, v, wrap_quarter(contexts[:, 2] - contexts[:, 5])])


def _images(local: np.ndarray) -> np.ndarray:
    """The 8 symmetry images (j, mirror) of box-frame targets: shape (n, 8, 3), image index
    ``2 j + mirror``."""
    out = np.empty((local.shape[0], 8, 3))
    for j in range(4):
        uv = local[:, :2] @ _rot(j * QUARTER).T
        out[:, 2 * j, :2], out[:, 2 * j, 2] = uv, local[:, 2]
        out[:, 2 * j + 1, 0], out[:, 2 * j + 1, 1] = uv[:, 0], -uv[:, 1]
        out[:, 2 * j + 1, 2] = -local[:, 2]
    return out


def _distance(a: np.ndarray, b: np.ndarray, scales: tuple[float, float]) -> np.ndarray:
    """Scaled distance of box-frame targets ``a`` (..., 3) and ``b`` (..., 3)."""
    position, yaw = scales
    dp = np.linalg.norm(a[..., :2] - b[..., :2], axis=-1) / position
    dy = wrap_quarter(a[..., 2] - b[..., 2]) / yaw
    return np.hypot(dp, dy)


class ImageMatch(NamedTuple):
    """The reference and symmetry nearest to a context (see :func:`nearest_image`)."""

    index: int
    """Row of the reference."""
    quarter_turns: int
    """``j``: the reference is turned by ``j`` quarter turns in its box frame."""
    mirror: bool
    """Whether the image is mirrored (``v → −v``) after the turn."""
    distance: float
    """Scaled distance between the context's box-frame target and the image's."""


def nearest_image(context: np.ndarray, references: np.ndarray, box_start: np.ndarray,
                  scales: tuple[float, float]) -> ImageMatch:
    """The reference context and symmetry whose image is nearest to ``context``.

    Parameters
    ----------
    context : array, shape (6,)
    references : array, shape (m, 6)
        Reference contexts.
    box_start : array, shape (2,)
    scales : (float, float)
        Position (m) and yaw (rad) units of the distance.
    """
    target = box_frame_target(context, box_start)[0]
    images = _images(box_frame_target(references, box_start))  # (m, 8, 3)
    d = _distance(images, target, scales)
    row, image = np.unravel_index(int(np.argmin(d)), d.shape)
    return ImageMatch(int(row), int(image) // 2, bool(image % 2), float(d[row, image]))


def move_path(points: np.ndarray, reference: np.ndarray, context: np.ndarray,
              match: ImageMatch, box_start: np.ndarray) -> np.ndarray:
    """Planar points (n, 2) of a reference push moved to the box start of ``context``.

    ``x → s + R(β) M R_j R(−β_ref) (x − s_ref)``: into the reference box frame, the
    symmetry of ``match``, out of the context's box frame (``s`` box start, ``β`` its yaw).
    """
    s_ref, s = box_start + reference[3:5], box_start + context[3:5]
    A = _rot(match.quarter_turns * QUARTER) @ _rot(-float(reference[5]))
    if match.mirror:
        A = np.diag([1.0, -1.0]) @ A
    A = _rot(float(context[5])) @ A
    return s + (np.asarray(points, dtype=float) - s_ref) @ A.T


def moved_target(reference: np.ndarray, context: np.ndarray, match: ImageMatch,
                 box_start: np.ndarray) -> np.ndarray:
    """The reference target's position moved with :func:`move_path` (2,)."""
    return move_path(reference[None, :2], reference, context, match, box_start)[0]


def select_references(candidates: np.ndarray, n: int, box_start: np.ndarray,
                      scales: tuple[float, float],
                      accept: Callable[[int], bool] | None = None) -> np.ndarray:
    """Rows of ``n`` candidate contexts that cover the box-frame targets of all candidates
    (greedy farthest-point sampling, up to the 8 symmetries, from the first accepted one).

    Parameters
    ----------
    candidates : array, shape (m, 6)
        Training contexts.
    n : int
    box_start : array, shape (2,)
    scales : (float, float)
        Position (m) and yaw (rad) units of the distance.
    accept : callable, optional
        ``accept(row) -> bool``: whether candidate ``row`` may be a reference (e.g. its
        demonstration succeeds); called on each row the greedy choice proposes, in order.

    Returns
    -------
    array of int, shape (n,)
        In the order chosen.
    """
    local = box_frame_target(candidates, box_start)
    images = _images(local)  # (m, 8, 3)
    nearest = np.full(len(candidates), np.inf)
    rejected = np.zeros(len(candidates), dtype=bool)  # refused by accept, or chosen
    chosen: list[int] = []
    while len(chosen) < n:
        gap = np.where(rejected, -1.0, nearest)
        if gap.max() < 0:
            raise ValueError(f"only {len(chosen)} of the {len(candidates)} candidates are "
                             f"accepted; {n} references were asked for")
        k = 0 if not chosen and not rejected[0] else int(np.argmax(gap))
        if accept is not None and not accept(k):
            rejected[k] = True
            continue
        chosen.append(k)
        rejected[k] = True
        nearest = np.minimum(nearest, _distance(images[k][None], local[:, None, :],
                                                scales).min(axis=1))
    return np.array(chosen)
