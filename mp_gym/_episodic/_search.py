"""What CMA-ES refines in the episodic envs: a success-aligned objective and search scales.

Two things decide whether refinement keeps or finds success (measured on contextual
PandaReach: with the task's dense return and a scalar ``sigma0 = 0.2`` of the bound half-width,
the success rate fell from 100 % at θ = 0 to 0 % while the return rose):

- **the objective**: the dense (and temporal-sparse) returns reward being *near* the goal for
  most of the episode, not meeting the success tolerances at its end, so a search can trade the
  second for the first. :func:`success_objective` scores an episode by the success criterion
  itself: a bonus for success plus the terminal errors in units of their tolerances.
- **the initial search distribution**: a step of 0.2 half-widths puts ±2 cm of noise on a
  goal offset (bound 0.1 m) when success needs < 1 cm, so almost every candidate of the first
  generation fails and there is nothing to select. :func:`search_stdevs` sets one initial
  standard deviation per θ entry from the task's :attr:`TaskAdapter.search_scales`, which the
  adapters derive from their success tolerances (about a fifth of the tolerance for goal
  offsets); ``EpisodicMPEnv.search_stdevs`` further caps the weights by their effect on the path.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

__all__ = ["DEFAULT_SEARCH_SCALES", "OBJECTIVES", "SUCCESS_BONUS", "search_stdevs",
           "success_objective"]

OBJECTIVES = ("return", "success")
SUCCESS_BONUS = 10.0
"""Bonus of a successful episode: every error term of a success is below 1 and a task has
at most 4, so a success always scores above any failure (whose objective is ≤ 0)."""
_ERROR_CAP = 10.0
"""Cap of one normalised error term: far misses and diverged episodes stay finite."""

DEFAULT_SEARCH_SCALES: dict[str, float] = {
    "weights": 0.05,        # θ units = the imitated weights' RMS per dimension
    "goal_position": 0.005,  # m
    "goal_rotation": 0.02,  # rad
    "duration": 0.05,       # log of the duration scale (±5 % of the execution time)
}


def success_objective(info: Mapping[str, Any], tolerances: Mapping[str, float]) -> float:
    """Episode objective aligned with the success criterion (higher is better).

    .. math::

        J = b \\, [\\text{success}] - \\sum_k \\min(e_k / \\epsilon_k, c)

    with the terminal task metrics :math:`e_k` (``info[name]``, after the last control step)
    and their success tolerances :math:`\\epsilon_k`, bonus :math:`b` = :data:`SUCCESS_BONUS`
    and cap :math:`c` = 10. A metric missing from ``info`` (a diverged episode) counts as
    the cap.

    Parameters
    ----------
    info : mapping
        The episode's info (``is_success`` and the metrics).
    tolerances : mapping of str to float
        Metric name -> tolerance of the task's success criterion.

    Examples
    --------
    >>> success_objective({"is_success": True, "position_error": 0.005}, {"position_error": 0.01})
    9.5
    """
    total = SUCCESS_BONUS if info.get("is_success", False) else 0.0
    for name, tolerance in tolerances.items():
        value = info.get(name)
        if value is None or not math.isfinite(float(value)):
            total -= _ERROR_CAP
        else:
            total -= min(abs(float(value)) / tolerance, _ERROR_CAP)
    return total


def search_stdevs(space: Any, scales: Mapping[str, float]) -> np.ndarray:
    """Initial CMA-ES standard deviation (θ units) of every entry of a ParameterSpace's θ.

    Parameters
    ----------
    space : ParameterSpace
        With ``slices`` of the parts ``weights``, ``goal`` (6 per arm: position m, rotation
        vector rad) and ``duration``.
    scales : mapping of str to float
        ``weights``, ``goal_position``, ``goal_rotation``, ``duration`` (missing keys: the
        :data:`DEFAULT_SEARCH_SCALES`).

    Returns
    -------
    array, shape (space.size,)
        Never above the bound half-width of the entry.
    """
    scales = {**DEFAULT_SEARCH_SCALES, **scales}
    out = np.empty(space.size)
    for part, index in space.slices.items():
        if part == "goal":
            n = index.stop - index.start
            rotation = (np.arange(n) % 6) >= 3
            out[index] = np.where(rotation, scales["goal_rotation"], scales["goal_position"])
        else:
            out[index] = scales[part]
    half = 0.5 * (np.asarray(space.upper) - np.asarray(space.lower))
    return np.minimum(out, half)
