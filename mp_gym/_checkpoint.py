"""Atomic files and the optimisation checkpoint format.

Checkpoints are ``.npz`` archives of a JSON document plus numeric arrays (pycma's
``CMAEvolutionStrategy`` field by field, see :mod:`mp_gym._cma_state`). They are read
with ``allow_pickle=False`` and a JSON parser: loading a checkpoint, even a crafted one,
runs no code. Pickle checkpoints of older versions are refused, never unpickled.
"""

from __future__ import annotations

import io
import json
import math
import os
import zipfile
from collections.abc import Sequence
from typing import Any

import numpy as np

from mp_gym._files import atomic_write_bytes, atomic_write_json
from mp_gym.errors import PersistenceError

__all__ = ["CHECKPOINT_FORMAT", "CHECKPOINT_VERSION", "load_checkpoint", "results_document",
           "save_checkpoint", "write_json"]

CHECKPOINT_FORMAT = "mp_gym.optimize.checkpoint"
CHECKPOINT_VERSION = 2
MAX_MEMBER_BYTES = 2**31  # one array or the document; far above any real run


def write_json(path: str | os.PathLike[str], document: dict[str, Any]) -> None:
    """Write a JSON document atomically (floats keep their exact ``repr``)."""
    atomic_write_json(path, document)


def results_document(config: dict[str, Any], result: dict[str, Any], popsize: int,
                     wall_time: float, status: str = "finished") -> dict[str, Any]:
    """The results JSON of a run: how it ended, config, best θ, per-generation statistics.

    ``result`` is :class:`~mp_gym.optimize.OptimizeResult` as a dict; a NaN best return (no
    candidate ever succeeded to run) becomes ``null``. ``status``: ``"finished"``,
    ``"interrupted"`` (Ctrl-C/SIGTERM; resumable) or ``"failed"`` (an error; the results are
    those of the last finished generation).
    """
    best_return = result["best_return"]
    return {
        "format": "mp_gym.optimize.results", "format_version": 1, "status": status,
        "config": {**config, "popsize": popsize},
        "stop_reason": result["stop_reason"], "n_episodes": result["n_episodes"],
        "n_generations": result["n_generations"],
        "best": {"theta": result["theta"].tolist(),
                 "return": best_return if math.isfinite(best_return) else None,
                 "success_rate": result["best_success_rate"]},
        "mean_theta": result["mean_theta"].tolist(),
        "history": [stats._asdict() for stats in result["history"]],
        "wall_time_s": wall_time,
    }


def save_checkpoint(path: str | os.PathLike[str], task_id: str, state: dict[str, Any],
                    arrays: Sequence[np.ndarray] = ()) -> None:
    """Write ``state`` (JSON-compatible) and ``arrays`` as one ``.npz``, atomically.

    The file is an uncompressed NumPy archive: member ``document`` holds the JSON text of
    ``state`` with the format name, version and task id, members ``a0``, ``a1``, ... hold
    ``arrays`` (numeric dtypes only, never object arrays).
    """
    document = {"format": CHECKPOINT_FORMAT, "format_version": CHECKPOINT_VERSION,
                "task_id": task_id, **state}
    members = {"document": np.frombuffer(json.dumps(document).encode(), dtype=np.uint8)}
    for i, array in enumerate(arrays):
        array = np.asarray(array)
        if array.dtype.hasobject:
            raise TypeError(f"checkpoint array {i} has dtype object")
        members[f"a{i}"] = array
    buffer = io.BytesIO()
    np.savez(buffer, **members)  # type: ignore[arg-type]
    atomic_write_bytes(path, buffer.getvalue())


def _refuse(path: str | os.PathLike[str], why: str) -> PersistenceError:
    return PersistenceError(f"{os.fspath(path)!r} {why}")


def _read_members(path: str | os.PathLike[str]) -> tuple[bytes, list[np.ndarray]]:
    name = os.fspath(path)
    if os.path.isdir(name):
        raise _refuse(path, "is a folder, not an optimisation checkpoint")
    with open(name, "rb") as file:
        head = file.read(4)
    if head[:1] == b"\x80":
        raise _refuse(path, "is a pickle (a checkpoint of mp_gym < 0.2 or a foreign file); "
                      "pickles can run code and are never loaded: start a new run "
                      "(--overwrite) instead of resuming")
    if head != b"PK\x03\x04":
        raise _refuse(path, "is not an mp_gym optimisation checkpoint (not an .npz archive)")
    try:
        with zipfile.ZipFile(name) as archive:
            for info in archive.infolist():
                if info.file_size > MAX_MEMBER_BYTES:
                    raise _refuse(path, f"holds a member of {info.file_size} bytes (limit "
                                  f"{MAX_MEMBER_BYTES}); not an mp_gym checkpoint")
        with np.load(name, allow_pickle=False) as archive:
            names = set(archive.files)
            count = len(names) - 1
            if "document" not in names or names != {"document", *(f"a{i}" for i in range(count))}:
                raise _refuse(path, "is not an mp_gym optimisation checkpoint")
            document = archive["document"]
            if document.dtype != np.uint8 or document.ndim != 1:
                raise _refuse(path, "is not an mp_gym optimisation checkpoint")
            return document.tobytes(), [archive[f"a{i}"] for i in range(count)]
    except PersistenceError:
        raise
    except (OSError, ValueError, EOFError, zipfile.BadZipFile, KeyError) as exc:
        raise _refuse(path, f"is not a readable optimisation checkpoint "
                      f"({type(exc).__name__}: {exc})") from exc


def load_checkpoint(path: str | os.PathLike[str], task_id: str) -> dict[str, Any]:
    """Read a checkpoint written by :func:`save_checkpoint` for ``task_id``; runs no code.

    Returns the document with the arrays under ``"arrays"`` (a list).

    Raises
    ------
    PersistenceError
        The file is a pickle, not an mp_gym checkpoint, damaged, of another format version
        or of another task.
    """
    text, arrays = _read_members(path)
    try:
        document = json.loads(text.decode())
    except (UnicodeDecodeError, ValueError, RecursionError) as exc:
        raise _refuse(path, f"is not a readable optimisation checkpoint "
                      f"({type(exc).__name__})") from exc
    if not isinstance(document, dict) or document.get("format") != CHECKPOINT_FORMAT:
        raise _refuse(path, "is not an mp_gym optimisation checkpoint")
    version = document.get("format_version")
    if version != CHECKPOINT_VERSION:
        raise PersistenceError(
            f"checkpoint {os.fspath(path)!r} has format version {version!r}; this mp_gym "
            f"reads version {CHECKPOINT_VERSION} (start a new run without resume)")
    if document.get("task_id") != task_id:
        raise PersistenceError(
            f"checkpoint {os.fspath(path)!r} belongs to task {document.get('task_id')!r}, "
            f"not to {task_id!r}; use another checkpoint path or the matching task")
    document["arrays"] = arrays
    return document
