"""pycma's ``CMAEvolutionStrategy`` as data: saved field by field, restored without pickle.

:func:`encode` walks the object graph of a running strategy and returns a JSON-compatible
tree plus a list of NumPy arrays (for an ``.npz``); :func:`decode` lays such a tree over a
*fresh* strategy built from the same settings (the template) and so restores the state
bit for bit. Nothing in the file can run code:

- functions, methods and classes are never read from the file: the file only marks where
  they are (``{"fn": 1}``) and the template's own objects stay;
- ``opts``, ``inopts``, ``inputargs`` and ``logger`` (pycma evaluates option *strings*) are
  always the template's;
- an object is rebuilt only as the template's instance at the same place, or, where the
  template has none, as a class of pycma's own modules whose ``__new__`` is
  ``object.__new__`` (no ``__init__``, no ``__setstate__`` runs); its fields are then
  set one by one;
- shared references (``es.C is es.sm.C``) are kept through ids.

The format is private to :mod:`mp_gym._checkpoint`.
"""

from __future__ import annotations

import importlib
import sys
import types
from typing import Any

import numpy as np

from mp_gym.errors import PersistenceError

__all__ = ["decode", "encode"]

TEMPLATE_ONLY = frozenset({"opts", "inopts", "inputargs", "logger"})
_SCALARS = (bool, int, float, str, type(None))
_CALLABLES = (types.FunctionType, types.MethodType, types.BuiltinFunctionType,
              types.BuiltinMethodType, type, np.ufunc)
_BASES = {dict: dict, list: list, tuple: tuple, object: object}
_MAX_DEPTH = 64


def _is_callable(value: Any) -> bool:
    """Functions, classes and callable objects of other libraries: the template's own."""
    return isinstance(value, _CALLABLES) or (
        callable(value) and not type(value).__module__.startswith("cma"))


def _fields(value: Any) -> dict[str, Any]:
    return dict(getattr(value, "__dict__", {}))


def encode(root: Any) -> tuple[Any, list[np.ndarray]]:
    """Return ``(tree, arrays)``: ``tree`` is JSON-compatible, arrays are referenced by index.

    Raises
    ------
    TypeError
        On a value that is neither data, nor a pycma object, nor a callable.
    """
    arrays: list[np.ndarray] = []
    memo: dict[int, int] = {}
    keep_alive: list[Any] = []

    def array(value: np.ndarray | np.generic, kind: str) -> dict[str, Any]:
        data = np.asarray(value)
        if data.dtype.hasobject:
            raise TypeError("object arrays are not data")
        arrays.append(np.array(data, copy=True))
        return {kind: len(arrays) - 1}

    def template(value: Any) -> dict[str, Any]:
        if id(value) in memo:
            return {"ref": memo[id(value)]}
        memo[id(value)] = len(memo)
        keep_alive.append(value)
        return {"template": 1, "id": memo[id(value)]}

    def walk(value: Any, name: str, depth: int) -> Any:
        if depth > _MAX_DEPTH:
            raise TypeError(f"{name}: nested deeper than {_MAX_DEPTH}")
        if isinstance(value, _SCALARS) and type(value) in _SCALARS:
            return value
        if isinstance(value, np.generic):
            return array(value, "scalar")
        if _is_callable(value):
            return {"fn": 1}
        if id(value) in memo:
            return {"ref": memo[id(value)]}
        memo[id(value)] = len(memo)
        keep_alive.append(value)
        node: dict[str, Any] = {"id": memo[id(value)]}
        if isinstance(value, np.ndarray):
            node.update(array(value, "array"))
            return node
        cls = type(value)
        if cls in (dict, list, tuple, set):
            node["type"] = cls.__name__
        else:
            if not cls.__module__.startswith("cma"):
                raise TypeError(f"{name}: {cls.__module__}.{cls.__qualname__} is not pycma's")
            node["class"] = f"{cls.__module__}:{cls.__qualname__}"
        if isinstance(value, dict):
            node["items"] = [[walk(k, f"{name}[key]", depth + 1),
                              walk(v, f"{name}[{k!r}]", depth + 1)] for k, v in value.items()]
        elif isinstance(value, (list, tuple, set)):
            node["items"] = [walk(v, f"{name}[{i}]", depth + 1) for i, v in enumerate(value)]
        fields = _fields(value)
        if fields:
            node["fields"] = {k: (template(v) if depth == 0 and k in TEMPLATE_ONLY
                                  else walk(v, f"{name}.{k}", depth + 1))
                              for k, v in fields.items()}
        return node

    return walk(root, "es", 0), arrays


def _allowed_class(spec: Any) -> type:
    if not isinstance(spec, str) or spec.count(":") != 1:
        raise PersistenceError(f"bad class entry {spec!r}")
    module_name, qualname = spec.split(":")
    if not module_name.startswith("cma.") and module_name != "cma":
        raise PersistenceError(f"class {spec!r} is not one of pycma's")
    module = sys.modules.get(module_name) or importlib.import_module(module_name)
    cls: Any = module
    for part in qualname.split("."):
        cls = getattr(cls, part, None)
    if not isinstance(cls, type):
        raise PersistenceError(f"class {spec!r} does not exist in this pycma")
    base = next(b for b in cls.__mro__ if b in _BASES)
    if cls.__new__ is not base.__new__:  # type: ignore[comparison-overlap]
        raise PersistenceError(f"class {spec!r} has its own __new__; not rebuilt")
    return cls


def decode(tree: Any, arrays: list[np.ndarray], template: Any) -> Any:
    """Lay ``tree`` (from :func:`encode`) over ``template`` (a fresh strategy); return it.

    Raises
    ------
    PersistenceError
        The tree is malformed or does not fit the template.
    """
    memo: dict[int, Any] = {}

    def get_array(index: Any) -> np.ndarray:
        if not isinstance(index, int) or isinstance(index, bool) or not 0 <= index < len(arrays):
            raise PersistenceError(f"array index {index!r} out of range")
        return arrays[index]

    def walk(node: Any, tmpl: Any, name: str, depth: int) -> Any:
        if depth > _MAX_DEPTH:
            raise PersistenceError(f"{name}: nested deeper than {_MAX_DEPTH}")
        if isinstance(node, _SCALARS):
            return node
        if not isinstance(node, dict):
            raise PersistenceError(f"{name}: unexpected {type(node).__name__}")
        if "scalar" in node:
            return get_array(node["scalar"])[()]
        if "fn" in node or "template" in node:
            if tmpl is _MISSING:
                raise PersistenceError(f"{name}: no such field in this pycma's strategy")
            if "template" in node:
                if not isinstance(node.get("id"), int) or node["id"] in memo:
                    raise PersistenceError(f"{name}: bad object id {node.get('id')!r}")
                memo[node["id"]] = tmpl
            return tmpl
        if "ref" in node:
            if node["ref"] not in memo:
                raise PersistenceError(f"{name}: reference to unknown object {node['ref']!r}")
            return memo[node["ref"]]
        ident = node.get("id")
        if not isinstance(ident, int) or ident in memo:
            raise PersistenceError(f"{name}: bad object id {ident!r}")
        if "array" in node:
            memo[ident] = np.array(get_array(node["array"]), copy=True)
            return memo[ident]
        if "type" in node:
            kind = {"dict": dict, "list": list, "tuple": tuple, "set": set}.get(node["type"])
            if kind is None:
                raise PersistenceError(f"{name}: bad container type {node['type']!r}")
            items = node.get("items", [])
            if not isinstance(items, list):
                raise PersistenceError(f"{name}: items must be a list")
            if kind is dict:
                value: Any = {}
                memo[ident] = value
                for pair in items:
                    if not isinstance(pair, list) or len(pair) != 2:
                        raise PersistenceError(f"{name}: bad dict item")
                    key = walk(pair[0], _MISSING, f"{name}[key]", depth + 1)
                    sub = tmpl.get(key, _MISSING) if isinstance(tmpl, dict) else _MISSING
                    value[key] = walk(pair[1], sub, f"{name}[{key!r}]", depth + 1)
                return value
            if kind is list:
                value = []
                memo[ident] = value
                value.extend(walk(v, _item(tmpl, i), f"{name}[{i}]", depth + 1)
                             for i, v in enumerate(items))
                return value
            # tuples and sets cannot hold themselves; memoised once built
            value = kind(walk(v, _item(tmpl, i), f"{name}[{i}]", depth + 1)
                         for i, v in enumerate(items))
            memo[ident] = value
            return value
        cls = _allowed_class(node.get("class"))
        if tmpl is not _MISSING and type(tmpl) is cls:
            obj = tmpl
        elif tmpl is _MISSING or tmpl is None:
            obj = cls.__new__(cls)
        else:
            raise PersistenceError(f"{name}: {node.get('class')} where this pycma has "
                                   f"{type(tmpl).__qualname__}")
        memo[ident] = obj
        if isinstance(obj, dict):
            entries = walk({"id": -1 - ident, "type": "dict", "items": node.get("items", [])},
                           dict(obj), name, depth + 1)
            dict.clear(obj)
            dict.update(obj, entries)
        elif isinstance(obj, list):
            entries = walk({"id": -1 - ident, "type": "list", "items": node.get("items", [])},
                           list(obj), name, depth + 1)
            list.clear(obj)
            list.extend(obj, entries)
        fields = node.get("fields", {})
        if not isinstance(fields, dict):
            raise PersistenceError(f"{name}: fields must be a mapping")
        current = _fields(obj)
        for key, sub in fields.items():
            if depth == 0 and key in TEMPLATE_ONLY:  # the template's, whatever the file says
                ident = sub.get("id") if isinstance(sub, dict) else None
                if isinstance(ident, int) and ident not in memo and key in current:
                    memo[ident] = current[key]
                continue
            object.__setattr__(obj, key, walk(sub, current.get(key, _MISSING), f"{name}.{key}",
                                              depth + 1))
        return obj

    return walk(tree, template, "es", 0)


class _Missing:
    def __repr__(self) -> str:
        return "<missing>"


_MISSING: Any = _Missing()


def _item(template: Any, index: int) -> Any:
    if isinstance(template, (list, tuple)) and index < len(template):
        return template[index]
    return _MISSING
