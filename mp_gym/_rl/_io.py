"""Saved RL models (stable-baselines3 zip + an mp_gym sidecar) and training checkpoints.

A saved model is two files: ``<name>.zip`` (stable-baselines3's own format: weights, optimiser
state, hyper-parameters) and ``<name>.json`` (``format: mp_gym.rl.model``: the
:class:`~mp_gym._rl._setup.RLConfig` that rebuilds the env, the steps trained and the library
versions). Both are written atomically (temporary file + rename).

A checkpoint is a folder ``checkpoint-<timesteps>/`` (model, SAC replay buffer) and
``checkpoint.json`` naming the newest complete one, written last: an interruption at any point
leaves the previous checkpoint readable. The SAC replay buffer is ``replay_buffer.npz``
(its arrays, ``pos`` and ``full``; read with ``allow_pickle=False``).

Loading unpickles nothing. stable-baselines3 stores some entries of a model's ``data``
(policy class, spaces, schedules, ...) as cloudpickle; :func:`load_model` and
:func:`load_checkpoint` read ``data`` as JSON first and pass *every* such entry through
``custom_objects``, taken from a fresh model built from the sidecar's
:class:`~mp_gym._rl._setup.RLConfig`. An entry that cannot be rebuilt this way refuses the
file unless ``trust_model=True`` (``--trust-model``: then stable-baselines3 unpickles it, which
can run code). The weights (``*.pth``) are read by stable-baselines3 with torch's
``weights_only=True``.
"""

from __future__ import annotations

import io
import json
import os
import shutil
import zipfile
from pathlib import Path
from typing import Any

import numpy as np

from mp_gym._files import atomic_write_bytes, atomic_write_json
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


MAX_DATA_BYTES = 16 * 2**20  # the JSON ``data`` of a stable-baselines3 zip (a few kB in practice)
_BUFFER_FIELDS = ("observations", "next_observations", "actions", "rewards", "dones", "timeouts")


def _zip_data(zip_path: Path, algo: str) -> dict[str, Any]:
    """The ``data`` JSON of a stable-baselines3 zip, read without stable-baselines3."""
    try:
        with zipfile.ZipFile(zip_path) as archive:
            info = archive.getinfo("data")
            if info.file_size > MAX_DATA_BYTES:
                raise PersistenceError(f"{os.fspath(zip_path)!r}: its 'data' entry has "
                                       f"{info.file_size} bytes (limit {MAX_DATA_BYTES})")
            data = json.loads(archive.read("data").decode())
    except PersistenceError:
        raise
    except (OSError, KeyError, ValueError, RecursionError, zipfile.BadZipFile,
            UnicodeDecodeError) as exc:
        raise PersistenceError(f"{os.fspath(zip_path)!r} is not a readable {algo.upper()} "
                               f"model ({type(exc).__name__}: {exc})") from exc
    if not isinstance(data, dict):
        raise PersistenceError(f"{os.fspath(zip_path)!r} is not a readable {algo.upper()} model")
    return data


def _custom_objects(zip_path: Path, config: Any, env: Any, trust_model: bool
                    ) -> dict[str, Any]:
    """A replacement for every cloudpickled entry of the zip, from a fresh model of ``config``.

    Raises
    ------
    PersistenceError
        An entry that a fresh model does not have (unless ``trust_model``).
    """
    from mp_gym._rl._setup import build_model, make_env

    data = _zip_data(zip_path, config.algo)
    pickled = [key for key, value in data.items()
               if isinstance(value, dict) and ":serialized:" in value]
    if not pickled:
        return {}
    fresh = _quietly_built(build_model, config, env if env is not None else make_env(config))
    custom: dict[str, Any] = {}
    missing = []
    for key in pickled:
        if key in fresh.__dict__ or hasattr(type(fresh), key):
            custom[key] = getattr(fresh, key)
        else:
            missing.append(key)
    if missing and not trust_model:
        raise PersistenceError(
            f"{os.fspath(zip_path)!r} holds pickled entries that mp_gym cannot rebuild from "
            f"its config ({', '.join(sorted(missing))}); unpickling them could run code. "
            "Pass --trust-model (trust_model=True) only for a file you made yourself")
    return custom


def _quietly_built(build: Any, config: Any, env: Any) -> Any:
    """``build(config, env)`` leaving Python's, NumPy's and torch's global random states as
    they were (stable-baselines3 seeds all three; a resumed run must not notice)."""
    import random

    import torch

    python_state, numpy_state = random.getstate(), np.random.get_state()  # noqa: NPY002
    with torch.random.fork_rng():
        try:
            return build(config, env)
        finally:
            random.setstate(python_state)
            np.random.set_state(numpy_state)  # noqa: NPY002


def _load_zip(config: Any, zip_path: Path, env: Any, trust_model: bool) -> Any:
    custom = _custom_objects(zip_path, config, env, trust_model)
    return _algo_class(config.algo).load(zip_path, env=env, device="cpu",
                                         custom_objects=custom)


def _save_replay_buffer(buffer: Any, path: Path) -> None:
    fields = {name: getattr(buffer, name) for name in _BUFFER_FIELDS
              if getattr(buffer, name, None) is not None}
    for name, value in fields.items():
        if not isinstance(value, np.ndarray) or value.dtype.hasobject:
            raise TypeError(f"replay buffer field {name} is not a numeric array; mp_gym saves "
                            "only stable-baselines3's ReplayBuffer with array observations")
    output = io.BytesIO()
    np.savez(output, pos=np.int64(buffer.pos), full=np.bool_(buffer.full), **fields)
    atomic_write_bytes(path, output.getvalue())


def _load_replay_buffer(buffer: Any, path: Path) -> None:
    """Fill ``buffer`` (the loaded model's empty one) from ``replay_buffer.npz``."""
    with np.load(path, allow_pickle=False) as saved:
        names = set(saved.files)
        expected = {"pos", "full", *(n for n in _BUFFER_FIELDS
                                     if getattr(buffer, n, None) is not None)}
        if names != expected:
            raise ValueError(f"fields {sorted(names)}, expected {sorted(expected)}")
        arrays = {name: saved[name] for name in names}
    for name in expected - {"pos", "full"}:
        old = getattr(buffer, name)
        if arrays[name].shape != old.shape or arrays[name].dtype != old.dtype:
            raise ValueError(f"{name} has shape {arrays[name].shape} {arrays[name].dtype}, "
                             f"expected {old.shape} {old.dtype}")
    pos = int(arrays["pos"])
    if arrays["pos"].shape != () or not 0 <= pos < buffer.buffer_size:
        raise ValueError(f"pos {arrays['pos']!r} outside [0, {buffer.buffer_size})")
    for name in expected - {"pos", "full"}:
        getattr(buffer, name)[...] = arrays[name]
    buffer.pos, buffer.full = pos, bool(arrays["full"])


def _read_json(path: Path, what: str) -> dict[str, Any]:
    if path.is_dir():
        raise PersistenceError(f"{what} {os.fspath(path)!r} is a folder, not a file")
    if path.is_file() and path.stat().st_size > MAX_DATA_BYTES:
        raise PersistenceError(f"{what} {os.fspath(path)!r} has {path.stat().st_size} bytes "
                               f"(limit {MAX_DATA_BYTES}); not an mp_gym file")
    try:
        document = json.loads(path.read_text())
    except FileNotFoundError as exc:
        raise PersistenceError(f"{what} {os.fspath(path)!r} does not exist") from exc
    except (OSError, ValueError, RecursionError) as exc:
        raise PersistenceError(f"{what} {os.fspath(path)!r} is not readable JSON: {exc}") from exc
    if not isinstance(document, dict):
        raise PersistenceError(f"{what} {os.fspath(path)!r} is not a JSON object")
    return document


def load_model(path: str | os.PathLike[str], *, trust_model: bool = False
               ) -> tuple[Any, Any, dict[str, Any]]:
    """Load a model saved by :func:`save_model`: ``(model, config, sidecar)``; unpickles nothing.

    ``path``: the ``.zip``, its ``.json`` sidecar, or a run folder holding ``model.zip``.
    ``trust_model``: let stable-baselines3 unpickle entries mp_gym cannot rebuild (can run
    code; only for files you made yourself).

    Raises
    ------
    PersistenceError
        Missing files, a sidecar of another format or version, an unreadable zip, or pickled
        entries that cannot be rebuilt (without ``trust_model``).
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
    custom = _custom_objects(zip_path, config, None, trust_model)
    try:
        model = _algo_class(config.algo).load(zip_path, device="cpu", custom_objects=custom)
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
    if getattr(model, "replay_buffer", None) is not None:
        _save_replay_buffer(model.replay_buffer, target / "replay_buffer.npz")
    atomic_write_json(folder / "checkpoint.json", {
        "format": CHECKPOINT_FORMAT, "format_version": FORMAT_VERSION, "run_id": config.run_id,
        "folder": name, "timesteps": int(model.num_timesteps), "config": config.to_json(),
        **state})
    for old in folder.glob("checkpoint-*"):
        if old.is_dir() and old.name != name:
            shutil.rmtree(old, ignore_errors=True)
    return target


def load_checkpoint(folder: str | os.PathLike[str], config: Any, env: Any, *,
                    trust_model: bool = False) -> tuple[Any, dict[str, Any]]:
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
    name = state.get("folder")
    if not isinstance(name, str) or not name.startswith("checkpoint-") or "/" in name \
            or os.sep in name:
        raise PersistenceError(f"{os.fspath(folder / 'checkpoint.json')!r} names a bad "
                               f"checkpoint folder {name!r}")
    target = folder / name
    if (target / "replay_buffer.pkl").exists():
        raise PersistenceError(f"{os.fspath(target)!r} holds a pickled replay buffer (an older "
                               "mp_gym); pickles are never loaded: start again with --overwrite")
    try:
        model = _load_zip(config, target / "model.zip", env, trust_model)
        if getattr(model, "replay_buffer", None) is not None:
            _load_replay_buffer(model.replay_buffer, target / "replay_buffer.npz")
    except PersistenceError:
        raise
    except Exception as exc:
        raise PersistenceError(f"checkpoint {os.fspath(target)!r} is damaged "
                               f"({type(exc).__name__}: {exc})") from exc
    return model, state
