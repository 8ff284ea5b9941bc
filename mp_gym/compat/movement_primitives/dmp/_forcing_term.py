"""``movement_primitives.dmp._forcing_term``."""

from mp_gym.policies._forcing_term import ForcingTerm

__all__ = ["ForcingTerm"]
