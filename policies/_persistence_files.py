"""The file formats of saved primitives: JSON, YAML and pickle of the plain dictionary.

Every format carries the dictionary of :meth:`Persistent.to_dict
<mp_gym.policies._persistence.Persistent.to_dict>` and loads through
:func:`~mp_gym.policies._persistence.from_dict`. Readers check the size and the bracket nesting
before parsing, YAML refuses tags and aliases, and pickle refuses every global, so nothing in a
file is executed. Saving serialises in memory first, writes a temporary file in the target
directory and renames it over the target with :func:`os.replace`, so an interrupted save never
leaves a corrupt file.
"""

from __future__ import annotations

import json
import os
import pickle
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from mp_gym._files import atomic_write_bytes
from mp_gym.errors import PersistenceError
from mp_gym.policies._persistence import MAX_DEPTH, Persistent, from_dict

__all__ = [
    "MAX_FILE_BYTES",
    "read_json",
    "read_pickle",
    "read_yaml",
    "write_json",
    "write_pickle",
    "write_yaml",
]

#: Cap on the size of a file that the readers accept.
MAX_FILE_BYTES = 512 * 2**20


def _atomic_write(filename: str | os.PathLike[str], payload: bytes) -> None:
    atomic_write_bytes(filename, payload)


def _read_bytes(filename: str | os.PathLike[str]) -> bytes:
    path = Path(filename)
    size = path.stat().st_size
    if size > MAX_FILE_BYTES:
        raise PersistenceError(f"{path} has {size} bytes; the limit is {MAX_FILE_BYTES}")
    with path.open("rb") as f:
        data = f.read(MAX_FILE_BYTES + 1)
    if len(data) > MAX_FILE_BYTES:
        raise PersistenceError(f"{path} is larger than {MAX_FILE_BYTES} bytes")
    return data


def _check_size(data: bytes | str, what: str) -> None:
    if len(data) > MAX_FILE_BYTES:
        raise PersistenceError(f"{what} data has {len(data)} bytes; the limit is "
                               f"{MAX_FILE_BYTES}")


def _to_payload(obj: Any) -> dict[str, Any]:
    if not isinstance(obj, Persistent):
        raise PersistenceError(f"only registered mp_gym objects can be saved; got "
                               f"{type(obj).__name__}")
    return obj.to_dict()


def _load(parse: Callable[[bytes], Any], data: bytes, what: str) -> Persistent:
    try:
        tree = parse(data)
    except PersistenceError:
        raise
    except Exception as exc:
        # the parsers see only size- and nesting-checked bytes (tags, aliases and globals
        # are refused), so any failure of theirs means malformed input; they raise many types
        raise PersistenceError(f"not a valid {what} file: {exc}"[:500]) from exc
    try:
        return from_dict(tree)
    except RecursionError as exc:
        raise PersistenceError(f"{what} file is nested too deeply") from exc


def _check_nesting(data: bytes | str, what: str) -> None:
    """Refuse ``data`` whose brackets nest deeper than :data:`MAX_DEPTH`, before parsing.

    One vectorised pass over the bytes (brackets inside strings count too: no file mp_gym
    writes has any). PyYAML needs minutes for 100 kB of nested flow brackets; this takes
    milliseconds.
    """
    raw = np.frombuffer(data.encode("utf-8") if isinstance(data, str) else bytes(data),
                        dtype=np.uint8)
    step = (np.isin(raw, _OPENING).astype(np.int32) - np.isin(raw, _CLOSING).astype(np.int32))
    if step.size and int(np.cumsum(step).max()) > MAX_DEPTH:
        raise PersistenceError(f"not a valid {what} file: brackets nested deeper than "
                               f"{MAX_DEPTH} levels")


_OPENING = np.frombuffer(b"[{", dtype=np.uint8)
_CLOSING = np.frombuffer(b"]}", dtype=np.uint8)


def _reject_constant(token: str) -> Any:
    raise PersistenceError(f"JSON contains the non-finite constant {token}")


def dumps_json(obj: Persistent) -> bytes:
    """JSON bytes of ``obj.to_dict()``."""
    return json.dumps(_to_payload(obj), allow_nan=False).encode("utf-8")


def loads_json(data: bytes | str) -> Persistent:
    """Inverse of :func:`dumps_json` (validating; size and nesting checked before parsing)."""
    _check_size(data, "JSON")
    _check_nesting(data, "JSON")
    return _load(lambda b: json.loads(b, parse_constant=_reject_constant), data, "JSON")


# PyYAML is a dependency of mp_gym but not of the primitives: import it on first use.


def write_json(filename: str | os.PathLike[str], obj: Persistent) -> None:
    """Save ``obj`` as JSON (atomically: temporary file, then rename)."""
    _atomic_write(filename, dumps_json(obj))


def read_json(filename: str | os.PathLike[str]) -> Persistent:
    """Load an object saved by :func:`write_json`; raises :class:`PersistenceError`."""
    return loads_json(_read_bytes(filename))


def _yaml() -> Any:
    """PyYAML, imported on first use (``mp_gym.policies`` imports only numpy and scipy)."""
    import yaml

    return yaml


def _safe_yaml(data: bytes | str) -> Any:
    """``yaml.safe_load`` that also refuses tags and aliases (no objects, no alias bombs)."""
    yaml = _yaml()
    for event in yaml.parse(data, Loader=yaml.SafeLoader):
        if isinstance(event, yaml.AliasEvent):
            raise PersistenceError("YAML aliases are not allowed")
        if getattr(event, "tag", None) is not None:
            raise PersistenceError(f"YAML tags are not allowed; got {event.tag!r:.80}")
    return yaml.safe_load(data)


def dumps_yaml(obj: Persistent) -> bytes:
    """YAML bytes of ``obj.to_dict()`` (``yaml.safe_dump``)."""
    return _yaml().safe_dump(_to_payload(obj), sort_keys=False).encode("utf-8")


def loads_yaml(data: bytes | str) -> Persistent:
    """Inverse of :func:`dumps_yaml` (safe loader, no tags, no aliases; size and nesting
    checked before parsing)."""
    _check_size(data, "YAML")
    _check_nesting(data, "YAML")
    return _load(_safe_yaml, data, "YAML")


def write_yaml(filename: str | os.PathLike[str], obj: Persistent) -> None:
    """Save ``obj`` as YAML (atomically)."""
    _atomic_write(filename, dumps_yaml(obj))


def read_yaml(filename: str | os.PathLike[str]) -> Persistent:
    """Load an object saved by :func:`write_yaml`; raises :class:`PersistenceError`."""
    return loads_yaml(_read_bytes(filename))


class _DataOnlyUnpickler(pickle.Unpickler):
    """Unpickler that refuses every global: only plain containers and numbers load."""

    def find_class(self, module: str, name: str) -> Any:
        raise PersistenceError(f"pickle refers to {module}.{name:.40}; only plain data loads")


def dumps_pickle(obj: Persistent) -> bytes:
    """Pickle bytes of ``obj.to_dict()`` (plain data, protocol 4)."""
    return pickle.dumps(_to_payload(obj), protocol=4)


def loads_pickle(data: bytes) -> Persistent:
    """Inverse of :func:`dumps_pickle`; refuses any pickle that names a class or function."""
    import io

    return _load(lambda b: _DataOnlyUnpickler(io.BytesIO(b)).load(), data, "pickle")


def write_pickle(filename: str | os.PathLike[str], obj: Persistent) -> None:
    """Save ``obj`` as a pickle of its plain-data dictionary (atomically).

    Unlike ``pickle.dump(obj)``, the file names no class, so :func:`read_pickle` can load it
    with an unpickler that executes nothing.
    """
    _atomic_write(filename, dumps_pickle(obj))


def read_pickle(filename: str | os.PathLike[str]) -> Persistent:
    """Load an object saved by :func:`write_pickle`; raises :class:`PersistenceError`."""
    return loads_pickle(_read_bytes(filename))
