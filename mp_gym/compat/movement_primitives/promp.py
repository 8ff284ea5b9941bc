"""``movement_primitives.promp``: probabilistic movement primitives."""

from mp_gym.policies._promp import ProMP
from mp_gym.policies._promp_tools import via_points

__all__ = ["ProMP", "via_points"]
