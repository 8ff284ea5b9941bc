"""Atomic files and the optimisation checkpoint format.

Checkpoints are pickles (they hold pycma's ``CMAEvolutionStrategy`` as it is): they are
trusted local files written by mp_gym itself, never a format to exchange. Loading an
untrusted pickle can run arbitrary code.
"""

from __future__ import annotations

import math
import os
import pickle
from typing import Any

from mp_gym._files import atomic_write_bytes, atomic_write_json
from mp_gym.errors import PersistenceError

__all__ = ["CHECKPOINT_FORMAT", "CHECKPOINT_VERSION", "load_checkpoint", "results_document",
           "save_checkpoint", "write_json"]

CHECKPOINT_FORMAT = "mp_gym.optimize.checkpoint"
CHECKPOINT_VERSION = 1


def write_json(path: str | os.PathLike[str], document: dict[str, Any]) -> None:
    """Write a JSON document atomically (floats keep their exact ``repr``)."""
    atomic_write_json(path, document)


def results_document(config: dict[str, Any], result: dict[str, Any], popsize: int,
                     wall_time: float) -> dict[str, Any]:
    """The results JSON of a run: config, best θ, per-generation statistics.

    ``result`` is :class:`~mp_gym.optimize.OptimizeResult` as a dict; a NaN best return (no
    candidate ever succeeded to run) becomes ``null``.
    """
    best_return = result["best_return"]
    return {
        "format": "mp_gym.optimize.results", "format_version": 1,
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


def save_checkpoint(path: str | os.PathLike[str], task_id: str, state: dict[str, Any]) -> None:
    """Write ``state`` with the format name, version and task id, atomically."""
    document = {"format": CHECKPOINT_FORMAT, "format_version": CHECKPOINT_VERSION,
                "task_id": task_id, **state}
    atomic_write_bytes(path, pickle.dumps(document, protocol=pickle.HIGHEST_PROTOCOL))


def load_checkpoint(path: str | os.PathLike[str], task_id: str) -> dict[str, Any]:
    """Read a checkpoint written by :func:`save_checkpoint` for ``task_id``.

    Raises
    ------
    PersistenceError
        The file is not an mp_gym checkpoint, has another format version or belongs to
        another task.
    """
    try:
        with open(path, "rb") as file:
            document = pickle.load(file)
    except (pickle.UnpicklingError, EOFError, AttributeError, ImportError, ValueError,
            TypeError) as exc:
        raise PersistenceError(f"{os.fspath(path)!r} is not a readable optimisation checkpoint "
                               f"({type(exc).__name__}: {exc})") from exc
    if not isinstance(document, dict) or document.get("format") != CHECKPOINT_FORMAT:
        raise PersistenceError(f"{os.fspath(path)!r} is not an mp_gym optimisation checkpoint")
    version = document.get("format_version")
    if version != CHECKPOINT_VERSION:
        raise PersistenceError(
            f"checkpoint {os.fspath(path)!r} has format version {version!r}; this mp_gym "
            f"reads version {CHECKPOINT_VERSION} (start a new run without resume)")
    if document.get("task_id") != task_id:
        raise PersistenceError(
            f"checkpoint {os.fspath(path)!r} belongs to task {document.get('task_id')!r}, "
            f"not to {task_id!r}; use another checkpoint path or the matching task")
    return document
