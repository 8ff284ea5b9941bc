"""An optimisation run's state as checkpoint data: snapshots, restore and their checks.

:func:`snapshot` turns the live state of :func:`mp_gym.optimize.optimize` (pycma's strategy,
the random states, the history) into the pure-data document and arrays of
:func:`mp_gym._checkpoint.save_checkpoint`, taken between generations so that an interrupt
can write the last finished one; :func:`restore` is its validating inverse (every field is
checked; a damaged one raises :class:`~mp_gym.errors.PersistenceError` naming it).
"""

from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from mp_gym._checkpoint import load_checkpoint
from mp_gym._checks import check_array, check_int, check_real
from mp_gym.errors import PersistenceError

__all__ = ["RESUME_KEYS", "restore", "snapshot", "snapshot_result"]

RESUME_KEYS = ("seed", "popsize", "sigma0", "n_contexts", "theta_size", "lower", "upper",
               "theta0", "theta_stdevs")
"""Settings that shape the search: a checkpoint resumes only with the same values."""


def snapshot(config: dict[str, Any], state: dict[str, Any], scale: np.ndarray
             ) -> tuple[dict[str, Any], list[np.ndarray]]:
    """The checkpoint document and arrays of ``state`` (pure data, taken between
    generations so that an interruption can write the last finished one)."""
    from mp_gym._cma_state import encode

    es_tree, arrays = encode(state["es"])
    numpy_tree, more = encode(state["numpy"])
    if more:  # numpy's legacy state: (name, keys, pos, has_gauss, cached_gaussian)
        numpy_tree = _shift_arrays(numpy_tree, len(arrays))
        arrays = arrays + more
    mean_theta = np.asarray(state["es"].result.xfavorite, dtype=float) * scale
    return {"config": config, "es": es_tree, "numpy": numpy_tree,
            "rng": state["rng"].bit_generator.state,
            "history": [stats._asdict() for stats in state["history"]],
            "mean_theta": mean_theta.tolist(),
            **{k: state[k] for k in ("n_episodes", "best", "stop_reason",
                                     "since_improvement")}}, arrays


def _shift_arrays(tree: Any, offset: int) -> Any:
    if isinstance(tree, dict):
        return {k: (v + offset if k in ("array", "scalar") else _shift_arrays(v, offset))
                for k, v in tree.items()}
    if isinstance(tree, list):
        return [_shift_arrays(v, offset) for v in tree]
    return tree


def restore(path: Path, task_id: str, config: dict[str, Any],
            fresh: Callable[[], dict[str, Any]]) -> dict[str, Any]:
    """The live state of the checkpoint at ``path``, laid over ``fresh()`` (the state a new
    run of these settings starts from)."""
    from mp_gym._cma_search import GenerationStats
    from mp_gym._cma_state import decode

    document = load_checkpoint(path, task_id)
    old = document["config"] if isinstance(document.get("config"), dict) else {}
    changed = [k for k in RESUME_KEYS if old.get(k) != config[k]]
    if changed:
        raise PersistenceError(
            f"checkpoint {os.fspath(path)!r} was written with other settings "
            f"({', '.join(f'{k}: {old.get(k)!r} != {config[k]!r}' for k in changed)}); "
            "resume with the same settings or start a new run")
    state = fresh()  # pycma's strategy for these settings: the template of the saved one
    field = "arrays"
    try:
        arrays = document["arrays"]
        field = "es"
        state["es"] = decode(document["es"], arrays, state["es"])
        field = "numpy"
        numpy_state = decode(document["numpy"], arrays, None)
        if numpy_state is not None:
            np.random.RandomState().set_state(numpy_state)
        state["numpy"] = numpy_state
        field = "rng"
        state["rng"].bit_generator.state = document["rng"]
        for field in ("n_episodes", "since_improvement"):
            state[field] = check_int(document[field], field, minimum=0)
        field = "best"
        state["best"] = _checked_best(document["best"], config["theta_size"])
        field = "stop_reason"
        state["stop_reason"] = document["stop_reason"]
        if state["stop_reason"] is not None and not isinstance(state["stop_reason"], str):
            raise TypeError("must be a string or null")
        field = "history"
        state["history"] = [GenerationStats(**h) for h in document["history"]]
    except (KeyError, TypeError, ValueError, AttributeError, IndexError) as exc:
        raise PersistenceError(f"checkpoint {os.fspath(path)!r} is damaged: {field!r} "
                               f"({type(exc).__name__}: {exc})") from exc
    if state["stop_reason"] != "all candidates failed":
        # re-check the stop criteria: the same settings stop at once (no random numbers are
        # drawn before that), a larger budget continues as if it had been given from the start
        state["stop_reason"] = None
    return state


def _checked_best(best: Any, size: int) -> dict[str, Any] | None:
    if best is None:
        return None
    theta = check_array(best["theta"], "best.theta", (size,))
    return {"theta": theta.tolist(), "return": check_real(best["return"], "best.return"),
            "success_rate": check_real(best["success_rate"], "best.success_rate"),
            "generation": check_int(best["generation"], "best.generation", minimum=0)}


def snapshot_result(document: dict[str, Any]) -> Any:
    """The :class:`~mp_gym.optimize.OptimizeResult` of a snapshot document."""
    from mp_gym._cma_search import GenerationStats, OptimizeResult

    best = document["best"]
    mean_theta = np.array(document["mean_theta"], dtype=float)
    history = [GenerationStats(**h) for h in document["history"]]
    if best is None:
        return OptimizeResult(mean_theta.copy(), mean_theta, float("nan"), 0.0,
                              document["n_episodes"], len(history), document["stop_reason"],
                              history)
    return OptimizeResult(np.array(best["theta"]), mean_theta, best["return"],
                          best["success_rate"], document["n_episodes"], len(history),
                          document["stop_reason"], history)
