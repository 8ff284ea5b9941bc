"""Saved RL models (stable-baselines3 zip + an mp_gym sidecar) and training checkpoints.

A saved model is two files: ``<name>.zip`` (stable-baselines3's own format: weights, optimiser
state, hyper-parameters) and ``<name>.json`` (``format: mp_gym.rl.model``: the
:class:`~mp_gym._rl._setup.RLConfig` that rebuilds the env, the steps trained and the library
versions). Both are written atomically (temporary file + rename).

A checkpoint is a folder ``checkpoint-<timesteps>/`` (model, SAC replay buffer) and
``checkpoint.json`` naming the newest complete one, written last: an interruption at any point
leaves the previous checkpoint readable. The replay buffer is a pickle: checkpoints are
trusted local files written by mp_gym itself.
"""

from __future__ import annotations

import json
import os
import shutil
from pathlib import Path
from typing import Any

from mp_gym._files import atomic_write_json
from mp_gym.errors import PersistenceError

__all__ = ["CHECKPOINT_FORMAT", "MODEL_FORMAT", "load_checkpoint", "load_model", "save_checkpoint",
           "save_model"]

MODEL_FORMAT = "mp_gym.rl.model"
CHECKPOINT_FORMAT = "mp_gym.rl.checkpoint"
FORMAT_VERSION = 1


def _algo_class(algo: str) -> Any:
    from mp_gym._rl._algorithms import algorithm_class

    return algorithm_class(algo)


def _save_zip(model: Any, path: Path) -> None:
    """``model.save`` to a temporary name in the same folder, then rename over ``path``."""
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        with open(tmp, "wb") as file:
            model.save(file)
            file.flush()
            os.fsync(file.fileno())
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


def save_model(model: Any, path: str | os.PathLike[str], config: Any,
               extra: dict[str, Any] | None = None) -> Path:
    """Save ``model`` as ``<path>.zip`` with its sidecar ``<path>.json``; returns the zip path.

    ``path`` may end in ``.zip`` or have no suffix.
    """
    import stable_baselines3
    import torch

    import mp_gym

    path = Path(path)
    zip_path = path if path.suffix == ".zip" else path.with_name(path.name + ".zip")
    zip_path.parent.mkdir(parents=True, exist_ok=True)
    _save_zip(model, zip_path)
    atomic_write_json(zip_path.with_suffix(".json"), {
        "format": MODEL_FORMAT, "format_version": FORMAT_VERSION, "model": zip_path.name,
        "config": config.to_json(), "timesteps": int(model.num_timesteps),
        "versions": {"mp_gym": mp_gym.__version__, "stable_baselines3":
                     stable_baselines3.__version__, "torch": torch.__version__},
        **(extra or {})}, indent=2)
    return zip_path


def _read_json(path: Path, what: str) -> dict[str, Any]:
    try:
        document = json.loads(path.read_text())
    except FileNotFoundError as exc:
        raise PersistenceError(f"{what} {os.fspath(path)!r} does not exist") from exc
    except (OSError, ValueError) as exc:
        raise PersistenceError(f"{what} {os.fspath(path)!r} is not readable JSON: {exc}") from exc
    if not isinstance(document, dict):
        raise PersistenceError(f"{what} {os.fspath(path)!r} is not a JSON object")
    return document


def load_model(path: str | os.PathLike[str]) -> tuple[Any, Any, dict[str, Any]]:
    """Load a model saved by :func:`save_model`: ``(model, config, sidecar)``.

    ``path``: the ``.zip``, its ``.json`` sidecar, or a run folder holding ``model.zip``.

    Raises
    ------
    PersistenceError
        Missing files, a sidecar of another format or version, or an unreadable zip.
    """
    from mp_gym._rl._setup import RLConfig

    path = Path(path)
    if path.is_dir():
        path = path / "model.zip"
    sidecar_path = path.with_suffix(".json")
    sidecar = _read_json(sidecar_path, "RL model sidecar")
    if sidecar.get("format") != MODEL_FORMAT:
        raise PersistenceError(f"{os.fspath(sidecar_path)!r} is not an mp_gym RL model "
                               f"(format {sidecar.get('format')!r}, expected {MODEL_FORMAT!r})")
    if sidecar.get("format_version") != FORMAT_VERSION:
        raise PersistenceError(f"{os.fspath(sidecar_path)!r} has format version "
                               f"{sidecar.get('format_version')!r}; this mp_gym reads "
                               f"{FORMAT_VERSION}")
    try:
        config = RLConfig.from_json(sidecar["config"])
    except (KeyError, TypeError, ValueError) as exc:
        raise PersistenceError(f"{os.fspath(sidecar_path)!r} has a bad config: {exc}") from exc
    zip_path = sidecar_path.with_name(str(sidecar.get("model", path.name)))
    if not zip_path.is_file():
        raise PersistenceError(f"RL model {os.fspath(zip_path)!r} does not exist (named by "
                               f"{os.fspath(sidecar_path)!r})")
    try:
        model = _algo_class(config.algo).load(zip_path, device="cpu")
    except Exception as exc:  # sb3 raises many kinds for a damaged zip
        raise PersistenceError(f"{os.fspath(zip_path)!r} is not a readable "
                               f"{config.algo.upper()} model ({type(exc).__name__}: {exc})"
                               ) from exc
    return model, config, sidecar


def save_checkpoint(folder: str | os.PathLike[str], model: Any, config: Any,
                    state: dict[str, Any]) -> Path:
    """Write ``checkpoint-<timesteps>/`` then ``checkpoint.json``; drop older checkpoints."""
    folder = Path(folder)
    name = f"checkpoint-{int(model.num_timesteps)}"
    target = folder / name
    target.mkdir(parents=True, exist_ok=True)
    _save_zip(model, target / "model.zip")
    if hasattr(model, "replay_buffer") and model.replay_buffer is not None:
        tmp = target / f".replay_buffer.{os.getpid()}.tmp.pkl"
        model.save_replay_buffer(tmp)
        os.replace(tmp, target / "replay_buffer.pkl")
    atomic_write_json(folder / "checkpoint.json", {
        "format": CHECKPOINT_FORMAT, "format_version": FORMAT_VERSION, "run_id": config.run_id,
        "folder": name, "timesteps": int(model.num_timesteps), "config": config.to_json(),
        **state})
    for old in folder.glob("checkpoint-*"):
        if old.is_dir() and old.name != name:
            shutil.rmtree(old, ignore_errors=True)
    return target


def load_checkpoint(folder: str | os.PathLike[str], config: Any, env: Any
                    ) -> tuple[Any, dict[str, Any]]:
    """The model (on ``env``) and state of the newest checkpoint in ``folder`` for ``config``.

    Raises
    ------
    PersistenceError
        No checkpoint, another run's checkpoint (task, algorithm, options or seed differ),
        another format version, or damaged files.
    """
    folder = Path(folder)
    state = _read_json(folder / "checkpoint.json", "RL checkpoint")
    if state.get("format") != CHECKPOINT_FORMAT or state.get("format_version") != FORMAT_VERSION:
        raise PersistenceError(f"{os.fspath(folder / 'checkpoint.json')!r} is not an mp_gym RL "
                               f"checkpoint of format version {FORMAT_VERSION}")
    if state.get("run_id") != config.run_id:
        raise PersistenceError(
            f"the checkpoint in {os.fspath(folder)!r} belongs to run {state.get('run_id')!r}, "
            f"not to {config.run_id!r}; use another output folder or the same options")
    target = folder / str(state.get("folder"))
    try:
        model = _algo_class(config.algo).load(target / "model.zip", env=env, device="cpu")
        if (target / "replay_buffer.pkl").is_file():
            model.load_replay_buffer(target / "replay_buffer.pkl")
    except Exception as exc:
        raise PersistenceError(f"checkpoint {os.fspath(target)!r} is damaged "
                               f"({type(exc).__name__}: {exc})") from exc
    return model, state
