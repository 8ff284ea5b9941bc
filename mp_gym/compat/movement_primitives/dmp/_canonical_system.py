"""``movement_primitives.dmp._canonical_system``."""

from mp_gym.policies._canonical_system import canonical_system_alpha, phase

__all__ = ["canonical_system_alpha", "phase"]
