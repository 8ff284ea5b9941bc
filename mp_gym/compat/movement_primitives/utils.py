"""``movement_primitives.utils``: argument helpers."""

from mp_gym.policies._compat_utils import check_1d_array_length, ensure_1d_array

__all__ = ["check_1d_array_length", "ensure_1d_array"]
