"""``movement_primitives.data``: toy data sets.

``load_lasa`` (a download of the LASA handwriting data set) is not provided: mp_gym loads
nothing from the network (see ``docs/compatibility.md``).
"""

from mp_gym.policies._data import generate_1d_trajectory_distribution
from mp_gym.policies._minimum_jerk import generate_minimum_jerk

__all__ = ["generate_1d_trajectory_distribution", "generate_minimum_jerk", "load_lasa"]


def load_lasa(shape_idx: int) -> None:
    """Not available: the peer downloads the LASA data set; mp_gym loads nothing remote.

    Raises
    ------
    OSError
        Always (the peer raises ``URLError``, an ``OSError``, when it cannot download).
    """
    raise OSError(f"load_lasa({shape_idx!r}): mp_gym does not download data sets; "
                  "load the LASA files yourself")
