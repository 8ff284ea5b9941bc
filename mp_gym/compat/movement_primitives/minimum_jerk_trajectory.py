"""``movement_primitives.minimum_jerk_trajectory``."""

from mp_gym.policies._minimum_jerk import MinimumJerkTrajectory

__all__ = ["MinimumJerkTrajectory"]
