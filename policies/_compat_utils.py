"""Argument helpers with the signatures of ``movement_primitives.utils`` (0.9.1)."""

from __future__ import annotations

from typing import Any

import numpy as np

from mp_gym._checks import check_array, check_int

__all__ = ["check_1d_array_length", "ensure_1d_array", "length_message"]


def length_message(name: str, expected: int, actual: int) -> str:
    """The peer's opening "Expected NAME with N element(s), got M." for a wrong length."""
    plural = "s" if expected > 1 else ""
    return f"Expected {name} with {expected} element{plural}, got {actual}."


def check_1d_array_length(var: Any, var_name: str, expected_length: int) -> None:
    """Raise ``ValueError`` unless ``len(var) == expected_length``.

    Parameters
    ----------
    var : sized
        The value to check.
    var_name : str
        Its name in the message.
    expected_length : int
        Required length.
    """
    actual = len(var)
    if actual != expected_length:
        raise ValueError(length_message(var_name, expected_length, actual))


def ensure_1d_array(value: Any, n_dims: int, var_name: str) -> np.ndarray:
    """A scalar or a vector of length ``n_dims`` as a float vector of shape (n_dims,).

    A scalar (or a vector of one element) is repeated ``n_dims`` times. Non-real input
    (strings, complex numbers, booleans) is rejected.

    Raises
    ------
    ValueError
        "``var_name`` has incorrect shape, expected (n_dims,) got ..." (the peer's words)
        or a non-real value.
    """
    n_dims = check_int(n_dims, "n_dims", minimum=1)
    array = np.atleast_1d(check_array(value, var_name, None, finite=False))
    if array.ndim == 1 and array.shape[0] == 1:
        array = np.repeat(array, n_dims)
    if array.ndim > 1 or array.shape[0] != n_dims:
        raise ValueError(
            f"{var_name} has incorrect shape, expected ({n_dims},) got {array.shape}")
    return array
