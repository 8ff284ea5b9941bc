"""``movement_primitives.dmp_potential_field``: the acceleration field of a 2-D DMP."""

from mp_gym.policies._potential_field import plot_potential_field_2d, potential_field_2d

__all__ = ["plot_potential_field_2d", "potential_field_2d"]
