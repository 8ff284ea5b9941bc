"""``movement_primitives.spring_damper``: critically damped attractors."""

from mp_gym.policies._spring_damper import SpringDamper, SpringDamperOrientation

__all__ = ["SpringDamper", "SpringDamperOrientation"]
