"""The θ layout shared by the pose ProMP and ProDMP parameter spaces of the episodic env."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np

from mp_gym._checks import check_choice

__all__ = ["PARTS", "ThetaLayout"]

PARTS = ("weights", "goal", "duration")
"""θ's parts, in their order in θ."""


class ThetaLayout:
    """θ = the learned ``PARTS`` in order: ``slices``, ``names``, ``size``, ``lower``/``upper``.

    Weight offsets are bounded ± ``weight_bound`` (units of the imitated weights' RMS), the
    goal offsets ± ``goal_bound`` (m and rad), the log duration scale by
    ``log(duration_bounds)``.
    """

    learn: tuple[str, ...]
    slices: dict[str, slice]
    names: list[str]
    size: int
    lower: np.ndarray
    upper: np.ndarray

    def _lay_out(self, learn: Sequence[str], sizes: Mapping[str, int], weight_bound: float,
                 goal_bound: float, duration_bounds: tuple[float, float]) -> None:
        """Set the layout attributes for the parts in ``learn`` (sizes per part)."""
        for part in learn:
            check_choice(part, "learn", PARTS)
        self.learn = tuple(p for p in PARTS if p in learn)
        lo, hi = duration_bounds
        bounds = {"weights": (-weight_bound, weight_bound), "goal": (-goal_bound, goal_bound),
                  "duration": (math.log(lo), math.log(hi))}
        self.slices, lower, upper, self.names, offset = {}, [], [], [], 0
        for part in self.learn:
            self.slices[part] = slice(offset, offset + sizes[part])
            offset += sizes[part]
            lower += [bounds[part][0]] * sizes[part]
            upper += [bounds[part][1]] * sizes[part]
            self.names += ([f"{part}[{i}]" for i in range(sizes[part])] if part != "duration"
                           else ["log_duration_scale"])
        self.size = offset
        self.lower, self.upper = np.array(lower), np.array(upper)
