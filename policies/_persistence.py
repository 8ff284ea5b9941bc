"""Safe persistence of primitives and coupling terms: plain dictionaries, JSON, YAML, pickle.

A saved object is the dictionary

``{"format": "mp_gym", "format_version": 1, "class": name, "args": {...}, "state": {...}}``

where ``args`` are the constructor's keyword arguments and ``state`` the learned values.
Arrays are stored as ``{"__ndarray__": {"dtype": "float64", "shape": [...], "data": nested
lists}}``. Loading looks the class name up in a fixed registry of mp_gym classes (it never
imports a module named by the data), builds the object with its own validating constructor
and hands the decoded state to the class, which validates shapes against its constructor
arguments. Every problem raises :class:`~mp_gym.errors.PersistenceError` (a ``ValueError``);
nothing in a file is ever executed.

Making a class persistent
-------------------------
Derive from :class:`Persistent`, decorate with :func:`register_persistent` and implement

- ``_constructor_args(self) -> dict``: JSON-able keyword arguments of ``__init__``
  (numbers, strings, bools, None, lists, dicts with string keys, numpy arrays); integer
  arguments that size allocations are named ``n_*`` (their product is capped on loading);
- ``_state(self) -> dict``: learned values (arrays, floats, bools, lists), ``{}`` if none;
- ``_restore_state(self, state) -> None``: validate (``check_array`` with the shapes implied
  by the constructor arguments) and set the learned values;
- classmethod ``_example(rng) -> instance`` returning a small fitted instance, and
  ``_rollout(self) -> ndarray`` returning a deterministic trajectory of it; the registry-wide
  round-trip test uses both.

The file formats (JSON, YAML, pickle) around this dictionary are in
:mod:`mp_gym.policies._persistence_files`.
"""

from __future__ import annotations

import abc
import math
from typing import Any, Self, TypeVar

import numpy as np

from mp_gym.errors import PersistenceError

__all__ = [
    "MAX_ARRAY_ELEMENTS",
    "MAX_DEPTH",
    "Persistent",
    "from_dict",
    "register_persistent",
    "registered_classes",
]

FORMAT = "mp_gym"
FORMAT_VERSION = 1
#: Cap on the total number of array elements (and of values) in one saved object.
MAX_ARRAY_ELEMENTS = 50_000_000
#: Cap on the nesting depth of a saved object.
MAX_DEPTH = 64
_ARRAY_KEY = "__ndarray__"
_DTYPES = {"float64": np.float64, "int64": np.int64, "bool": np.bool_}
_TOP_KEYS = ("format", "format_version", "class", "args", "state")

_REGISTRY: dict[str, type[Persistent]] = {}
_C = TypeVar("_C", bound=type)


def register_persistent(cls: _C) -> _C:
    """Class decorator: add an mp_gym class to the persistence registry under its name."""
    module = getattr(cls, "__module__", "")
    if not module.startswith("mp_gym."):
        raise ValueError(f"only mp_gym classes can be registered; got {module}.{cls.__name__}")
    if not (isinstance(cls, type) and issubclass(cls, Persistent)):
        raise ValueError(f"{cls.__name__} must derive from Persistent")
    previous = _REGISTRY.get(cls.__name__)
    if previous is not None and previous is not cls and previous.__module__ != module:
        raise ValueError(f"a persistent class named {cls.__name__!r} is already registered "
                         f"from {previous.__module__}")
    _REGISTRY[cls.__name__] = cls
    return cls


def registered_classes() -> dict[str, type[Persistent]]:
    """A copy of the registry: class name -> class."""
    return dict(_REGISTRY)


class Persistent(abc.ABC):
    """Mixin giving ``to_dict`` / ``from_dict``; see the module docstring for the contract."""

    @abc.abstractmethod
    def _constructor_args(self) -> dict[str, Any]:
        """JSON-able keyword arguments of ``__init__``."""

    @abc.abstractmethod
    def _state(self) -> dict[str, Any]:
        """Learned values (arrays, floats, bools, lists); ``{}`` if none."""

    @abc.abstractmethod
    def _restore_state(self, state: dict[str, Any]) -> None:
        """Validate and set the learned values of :meth:`_state`."""

    def __reduce__(self) -> tuple[Any, tuple[dict[str, Any]]]:
        """Pickle, ``copy.copy``, ``copy.deepcopy`` and cloudpickle through :meth:`to_dict`.

        The compiled kernels hold their state in C; this rebuilds the object with its
        constructor (validated like a new one) and restores the learned state, so the copy is
        independent and its rollouts are bit-identical. The stepwise state (``t``, the
        current state) is not copied: a copy starts from ``reset()``.
        """
        return (from_dict, (self.to_dict(),))

    def to_dict(self) -> dict[str, Any]:
        """Plain, JSON-able dictionary with the constructor arguments and learned state."""
        name = type(self).__name__
        if _REGISTRY.get(name) is not type(self):
            raise PersistenceError(f"{name} is not registered with register_persistent")
        return {
            "format": FORMAT,
            "format_version": FORMAT_VERSION,
            "class": name,
            "args": _encode(self._constructor_args(), "args"),
            "state": _encode(self._state(), "state"),
        }

    @classmethod
    def from_dict(cls, d: Any) -> Self:
        """Rebuild an object saved by :meth:`to_dict`; it must be an instance of ``cls``."""
        obj = from_dict(d)
        if not isinstance(obj, cls):
            raise PersistenceError(f"expected a saved {cls.__name__}; got {type(obj).__name__}")
        return obj


# --- encoding ------------------------------------------------------------------------------
def _encode(value: Any, where: str) -> Any:
    if isinstance(value, np.ndarray):
        dtype = "bool" if value.dtype == np.bool_ else (
            "int64" if np.issubdtype(value.dtype, np.integer) else "float64")
        data = value.astype(_DTYPES[dtype])
        if dtype == "float64" and not np.all(np.isfinite(data)):
            raise PersistenceError(f"`{where}` contains non-finite values; cannot save")
        return {_ARRAY_KEY: {"dtype": dtype, "shape": list(data.shape), "data": data.tolist()}}
    if isinstance(value, bool | str) or value is None:
        return value
    if isinstance(value, int | np.integer):
        return int(value)
    if isinstance(value, float | np.floating):
        if not math.isfinite(value):
            raise PersistenceError(f"`{where}` is not finite ({value}); cannot save")
        return float(value)
    if isinstance(value, list | tuple):
        return [_encode(v, f"{where}[{i}]") for i, v in enumerate(value)]
    if isinstance(value, dict):
        if not all(isinstance(k, str) for k in value):
            raise PersistenceError(f"`{where}` must have string keys")
        return {k: _encode(v, f"{where}.{k}") for k, v in value.items()}
    if isinstance(value, Persistent):
        return {"__object__": value.to_dict()}
    raise PersistenceError(f"`{where}` has a type that cannot be saved: {type(value).__name__}")


class _Budget:
    def __init__(self) -> None:
        self.left = MAX_ARRAY_ELEMENTS

    def spend(self, n: int, where: str) -> None:
        self.left -= n
        if self.left < 0:
            raise PersistenceError(f"`{where}`: more than {MAX_ARRAY_ELEMENTS} values in total")


def _decode(value: Any, where: str, budget: _Budget, depth: int = 0) -> Any:
    if depth > MAX_DEPTH:
        raise PersistenceError(f"`{where}` is nested deeper than {MAX_DEPTH} levels")
    budget.spend(1, where)
    if isinstance(value, bool | str) or value is None:
        return value
    if isinstance(value, int):
        return value
    if isinstance(value, float):
        if not math.isfinite(value):
            raise PersistenceError(f"`{where}` must be finite; got {value}")
        return value
    if isinstance(value, list):
        return [_decode(v, f"{where}[{i}]", budget, depth + 1) for i, v in enumerate(value)]
    if isinstance(value, dict):
        if not all(isinstance(k, str) for k in value):
            raise PersistenceError(f"`{where}` must have string keys")
        if _ARRAY_KEY in value:
            return _decode_array(value, where, budget)
        if "__object__" in value:
            if len(value) != 1:
                raise PersistenceError(f"`{where}`: an object entry has only `__object__`")
            return _from_dict(value["__object__"], budget, depth + 1)
        return {k: _decode(v, f"{where}.{k}", budget, depth + 1) for k, v in value.items()}
    raise PersistenceError(f"`{where}` has an unsupported type {type(value).__name__}")


def _decode_array(value: dict[str, Any], where: str, budget: _Budget) -> np.ndarray:
    spec = value[_ARRAY_KEY]
    if len(value) != 1 or not isinstance(spec, dict) or set(spec) != {"dtype", "shape", "data"}:
        raise PersistenceError(f"`{where}` must be {{{_ARRAY_KEY!r}: {{'dtype', 'shape', "
                               "'data'}}")
    dtype, shape, data = spec["dtype"], spec["shape"], spec["data"]
    if not isinstance(dtype, str) or dtype not in _DTYPES:
        raise PersistenceError(f"`{where}.dtype` must be one of {sorted(_DTYPES)}; got {dtype!r}")
    if (not isinstance(shape, list) or len(shape) > 32
            or not all(isinstance(s, int) and not isinstance(s, bool) and s >= 0 for s in shape)):
        raise PersistenceError(f"`{where}.shape` must be a list of non-negative integers")
    size = math.prod(shape)
    budget.spend(size, where)
    flat = _flatten(data, len(shape), where)
    if len(flat) != size:
        raise PersistenceError(f"`{where}` has {len(flat)} values but shape {tuple(shape)}")
    kinds = {"float64": (int, float), "int64": (int,), "bool": (bool,)}[dtype]
    for v in flat:
        if not isinstance(v, kinds) or (dtype != "bool" and isinstance(v, bool)):
            raise PersistenceError(f"`{where}` must hold {dtype} values; got {type(v).__name__}")
    try:
        array = np.array(flat, dtype=_DTYPES[dtype]).reshape(shape)
    except (OverflowError, ValueError) as exc:
        raise PersistenceError(f"`{where}` does not hold {dtype} values: {exc}") from exc
    if dtype == "float64" and not np.all(np.isfinite(array)):
        raise PersistenceError(f"`{where}` must contain only finite values")
    return array


def _flatten(data: Any, ndim: int, where: str) -> list[Any]:
    if ndim == 0:
        return [data]
    level = [data]
    for _ in range(ndim):
        nxt: list[Any] = []
        for item in level:
            if not isinstance(item, list):
                raise PersistenceError(f"`{where}.data` is not nested {ndim} levels deep")
            nxt.extend(item)
        level = nxt
    return level


# --- loading -------------------------------------------------------------------------------
def from_dict(d: Any) -> Persistent:
    """Rebuild any registered mp_gym object from the output of ``to_dict``.

    Examples
    --------
    >>> import numpy as np
    >>> from mp_gym.policies import ProMP, from_dict
    >>> promp = ProMP(1, 3).from_weight_distribution(np.zeros(3), np.eye(3))
    >>> d = promp.to_dict()
    >>> d["class"], d["format_version"], d["args"]
    ('ProMP', 1, {'n_dims': 1, 'n_weights_per_dim': 3})
    >>> bool(np.array_equal(from_dict(d).weight_cov, promp.weight_cov))
    True

    Raises
    ------
    PersistenceError
        Unknown class, missing or extra keys, wrong types, shapes or sizes, non-finite values.
    """
    return _from_dict(d, _Budget(), 0)


def _from_dict(d: Any, budget: _Budget, depth: int) -> Persistent:
    if not isinstance(d, dict):
        raise PersistenceError(f"a saved object must be a mapping; got {type(d).__name__}")
    if set(d) != set(_TOP_KEYS):
        missing = sorted(set(_TOP_KEYS) - set(d))
        extra = sorted(str(k) for k in set(d) - set(_TOP_KEYS))
        raise PersistenceError(f"a saved object needs keys {list(_TOP_KEYS)}; missing "
                               f"{missing}, unexpected {extra}")
    if not isinstance(d["format"], str) or d["format"] != FORMAT:
        raise PersistenceError(f"`format` must be {FORMAT!r}; got {d['format']!r:.80}")
    version = d["format_version"]
    if type(version) is not int or version != FORMAT_VERSION:
        raise PersistenceError(f"`format_version` must be {FORMAT_VERSION}; got {version!r:.80}")
    name = d["class"]
    if not isinstance(name, str) or name not in _REGISTRY:
        valid = ", ".join(sorted(_REGISTRY))
        raise PersistenceError(f"`class` must be one of {valid}; got {name!r:.80}")
    cls = _REGISTRY[name]
    if not isinstance(d["args"], dict) or not isinstance(d["state"], dict):
        raise PersistenceError("`args` and `state` must be mappings")
    args = _decode(d["args"], "args", budget, depth + 1)
    state = _decode(d["state"], "state", budget, depth + 1)
    _check_sizes(args)
    try:
        obj = cls(**args)
        obj._restore_state(state)
    except PersistenceError:
        raise
    except (ValueError, TypeError, KeyError, IndexError, OverflowError) as exc:
        raise PersistenceError(f"cannot restore {name}: {exc}") from exc
    return obj


def _check_sizes(args: dict[str, Any]) -> None:
    """Size arguments (integers named ``n_*``) allocate memory: cap their product."""
    total = 1
    for key, v in args.items():
        if key.startswith("n_") and isinstance(v, int) and not isinstance(v, bool) and v > 0:
            total *= v
            if total > MAX_ARRAY_ELEMENTS:
                raise PersistenceError(f"`args.{key}`: integer arguments multiply to more than "
                                       f"{MAX_ARRAY_ELEMENTS}")
