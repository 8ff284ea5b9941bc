"""Validation helpers used at every public boundary of mp_gym.

Each helper names the argument, says what was expected and what came in. Hot loops never
call these: the public method validates once, the compiled kernel only computes.
This module imports only numpy so that every sub-package may use it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from numbers import Integral, Real
from typing import Any

import numpy as np
import numpy.typing as npt

__all__ = [
    "check_array",
    "check_choice",
    "check_int",
    "check_positive",
    "check_real",
    "check_vector",
]


def _describe(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 80 else text[:77] + "..."


def check_real(value: Any, name: str, *, allow_inf: bool = False) -> float:
    """Return ``value`` as a finite float or raise ``ValueError`` naming ``name``."""
    if isinstance(value, bool) or not isinstance(value, Real | np.floating | np.integer):
        if isinstance(value, np.ndarray) and value.ndim == 0:
            value = value.item()
        else:
            raise ValueError(f"`{name}` must be a real number; got {_describe(value)}")
    result = float(value)
    if math.isnan(result) or (math.isinf(result) and not allow_inf):
        raise ValueError(f"`{name}` must be finite; got {result}")
    return result


def check_positive(value: Any, name: str, *, allow_zero: bool = False) -> float:
    """Return ``value`` as a float that is > 0 (or >= 0 with ``allow_zero``)."""
    result = check_real(value, name)
    if result < 0.0 or (result == 0.0 and not allow_zero):
        bound = ">= 0" if allow_zero else "> 0"
        raise ValueError(f"`{name}` must be {bound}; got {result}")
    return result


def check_int(value: Any, name: str, *, minimum: int | None = None) -> int:
    """Return ``value`` as an int (not a bool, not a float) that is >= ``minimum``."""
    if isinstance(value, bool) or not isinstance(value, Integral):
        raise ValueError(f"`{name}` must be an integer; got {_describe(value)}")
    result = int(value)
    if minimum is not None and result < minimum:
        raise ValueError(f"`{name}` must be >= {minimum}; got {result}")
    return result


def check_choice(value: Any, name: str, choices: Sequence[Any]) -> Any:
    """Return ``value`` if it is one of ``choices``; otherwise list the valid ones."""
    if value not in choices:
        valid = ", ".join(repr(c) for c in choices)
        raise ValueError(f"`{name}` must be one of {valid}; got {_describe(value)}")
    return value


#: dtype kinds accepted as real numbers: float, signed and unsigned integers
_REAL_KINDS = frozenset("fiu")


def _shape_text(shape: tuple[int | None, ...]) -> str:
    inner = ", ".join("n" if s is None else str(s) for s in shape)
    return f"({inner},)" if len(shape) == 1 else f"({inner})"


def check_array(
    value: npt.ArrayLike,
    name: str,
    shape: tuple[int | None, ...] | None = None,
    *,
    ndim: int | None = None,
    finite: bool = True,
    copy: bool = True,
    hint: str = "",
) -> np.ndarray:
    """Return ``value`` as a float64 array with the expected shape.

    Parameters
    ----------
    value : array-like
        Input from the user: real numbers (booleans, complex numbers, strings and
        objects are rejected, never coerced).
    name : str
        Argument name used in the error message.
    shape : tuple of int or None, optional
        Expected shape; ``None`` entries accept any length.
    ndim : int, optional
        Expected number of dimensions when ``shape`` is not given.
    finite : bool, optional
        Reject NaN and infinite entries.
    copy : bool, optional
        Always return a new array, so the caller's array is never aliased.
    hint : str, optional
        Text appended to the expected shape, e.g. the meaning of the columns.
    """
    try:
        raw = value if isinstance(value, np.ndarray) else np.asarray(value)
        if raw.dtype.kind not in _REAL_KINDS:
            # bool, complex, str, bytes, object...: never coerced silently
            raise TypeError(raw.dtype)
        array = np.array(raw, dtype=np.float64, copy=copy or None)
    except (TypeError, ValueError) as exc:
        raise ValueError(
            f"`{name}` must be an array of real numbers (not bool, complex or str); "
            f"got {_describe(value)}"
        ) from exc
    if shape is not None:
        ok = array.ndim == len(shape) and all(
            s is None or s == a for s, a in zip(shape, array.shape, strict=False)
        )
        if not ok:
            extra = f" {hint}" if hint else ""
            raise ValueError(
                f"`{name}` must have shape {_shape_text(shape)}{extra}; got {array.shape}"
            )
    elif ndim is not None and array.ndim != ndim:
        raise ValueError(f"`{name}` must have {ndim} dimension(s); got shape {array.shape}")
    if finite and not np.all(np.isfinite(array)):
        raise ValueError(f"`{name}` must contain only finite values (no NaN or inf)")
    return array



def check_vector(value: npt.ArrayLike, name: str, length: int, *, hint: str = "") -> np.ndarray:
    """Return ``value`` as a finite float64 vector of the given length (a copy)."""
    return check_array(value, name, (length,), hint=hint)
