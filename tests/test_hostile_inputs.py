"""Malicious and damaged files, each with the loader it targets: nothing runs, one clear error.

Every crafted payload here would create ``pwned`` in the test folder if it ran; each test
checks that it did not. Files:

============================  ======================================================
file                          loader
============================  ======================================================
pickle with ``__reduce__``    ``optimize(resume=True)`` (``checkpoint.npz``), CLI
npz with an object array      ``mp_gym._checkpoint.load_checkpoint``
checkpoint naming os.system   ``mp_gym._cma_state.decode`` (pycma state)
checkpoint without ``rng``,   ``optimize(resume=True)``: PersistenceError, not KeyError/TypeError
bad history, bad counts
a folder as checkpoint        ``optimize(resume=True)``: not IsADirectoryError
SB3 zip, pickled entry        ``load_rl_model`` / ``evaluate --model`` (rebuilt, not unpickled)
SB3 zip, unknown pickled      ``load_rl_model``: refused unless ``trust_model``
pickled replay buffer         ``train_rl(resume=True)``
nested-bracket YAML / JSON    ``policies.read_yaml`` / ``read_json`` (refused at once)
============================  ======================================================
"""

from __future__ import annotations

import base64
import io
import json
import os
import pickle
import subprocess
import sys
import time
import zipfile
from pathlib import Path

import numpy as np
import pytest

from mp_gym import _checkpoint
from mp_gym.errors import PersistenceError

TESTS = Path(__file__).resolve().parent
sys.path.insert(0, str(TESTS))
from optimize.runs import toy_run  # noqa: E402


class _Payload:
    """Unpickling this creates ``path`` (the proof that code ran)."""

    def __init__(self, path: Path) -> None:
        self.path = str(path)

    def __reduce__(self):
        return (exec, (f"open({self.path!r}, 'w').write('ran')",))


def _rewrite(path: Path, edit) -> None:
    """Load a valid checkpoint, apply ``edit(document)`` and save it again."""
    document = _checkpoint.load_checkpoint(path, "toy-reach")
    arrays = document.pop("arrays")
    edit(document)
    _checkpoint.save_checkpoint(path, "toy-reach", document, arrays)


@pytest.fixture(scope="module")
def toy_checkpoint(tmp_path_factory) -> bytes:
    folder = tmp_path_factory.mktemp("toy")
    toy_run(str(folder / "ckpt.npz"), None, budget=192)
    return (folder / "ckpt.npz").read_bytes()


# --- optimize checkpoints ---------------------------------------------------------------


def test_a_pickle_checkpoint_is_refused_without_running(tmp_path):
    checkpoint = tmp_path / "ckpt.npz"
    checkpoint.write_bytes(pickle.dumps({"format": _checkpoint.CHECKPOINT_FORMAT,
                                         "es": _Payload(tmp_path / "pwned")}))
    with pytest.raises(PersistenceError, match="is a pickle .* never loaded"):
        toy_run(str(checkpoint), None, resume=True)
    assert not (tmp_path / "pwned").exists()


def test_an_object_array_in_the_npz_is_refused_without_running(tmp_path):
    checkpoint = tmp_path / "ckpt.npz"
    payload = np.empty(1, dtype=object)
    payload[0] = _Payload(tmp_path / "pwned")
    np.savez(checkpoint, document=np.frombuffer(b"{}", dtype=np.uint8), a0=payload)
    with pytest.raises(PersistenceError, match="not a readable optimisation checkpoint"):
        toy_run(str(checkpoint), None, resume=True)
    assert not (tmp_path / "pwned").exists()


@pytest.mark.parametrize("klass", ["posix:system", "builtins:eval", "cma.utilities.utils:os",
                                   "cma.evolution_strategy:CMAEvolutionStrategy.__init__"])
def test_a_checkpoint_naming_foreign_classes_is_refused(toy_checkpoint, tmp_path, klass):
    checkpoint = tmp_path / "ckpt.npz"
    checkpoint.write_bytes(toy_checkpoint)

    def edit(document):
        document["es"]["fields"]["sm"]["class"] = klass

    _rewrite(checkpoint, edit)
    with pytest.raises(PersistenceError, match="damaged.*(not one of pycma's|does not exist|"
                                               "where this pycma has)"):
        toy_run(str(checkpoint), None, resume=True)


def test_template_only_fields_are_never_read_from_the_file(toy_checkpoint, tmp_path):
    """pycma evaluates option strings: ``opts`` always comes from the fresh strategy."""
    checkpoint = tmp_path / "ckpt.npz"
    checkpoint.write_bytes(toy_checkpoint)
    evil = f"__import__('pathlib').Path({str(tmp_path / 'pwned')!r}).touch()"

    def edit(document):
        ident = document["es"]["fields"]["opts"]["id"]
        document["es"]["fields"]["opts"] = {"id": ident, "type": "dict",
                                            "items": [["tolfun", evil]]}

    _rewrite(checkpoint, edit)
    result = toy_run(str(checkpoint), None, resume=True, budget=384)
    assert result.n_episodes == 384
    assert not (tmp_path / "pwned").exists()


@pytest.mark.parametrize(("edit", "what"), [
    (lambda d: d.pop("rng"), "rng.*KeyError"),
    (lambda d: d.update(rng={"bit_generator": "PCG64", "state": "x"}), "rng"),
    (lambda d: d.update(history=[1, 2]), "history.*TypeError"),
    (lambda d: d.update(history=[{"generation": 0}]), "history.*TypeError"),
    (lambda d: d.update(n_episodes="12"), "n_episodes"),
    (lambda d: d.update(n_episodes=-5), "n_episodes"),
    (lambda d: d.update(best={"theta": [1.0]}), "best"),
    (lambda d: d["es"].update(fields=[]), "es.*fields"),
    (lambda d: d.update(numpy={"id": 9, "type": "tuple", "items": ["MT19937"]}), "numpy"),
])
def test_damaged_checkpoints_are_persistence_errors(toy_checkpoint, tmp_path, edit, what):
    checkpoint = tmp_path / "ckpt.npz"
    checkpoint.write_bytes(toy_checkpoint)
    _rewrite(checkpoint, edit)
    with pytest.raises(PersistenceError, match=f"damaged.*{what}"):
        toy_run(str(checkpoint), None, resume=True)


def test_a_folder_or_empty_file_as_checkpoint(tmp_path):
    folder = tmp_path / "ckpt.npz"
    folder.mkdir()
    with pytest.raises(PersistenceError, match="is a folder"):
        toy_run(str(folder), None, resume=True)
    empty = tmp_path / "empty.npz"
    empty.write_bytes(b"")
    with pytest.raises(PersistenceError, match="not an mp_gym optimisation checkpoint"):
        toy_run(str(empty), None, resume=True)


def test_cli_refuses_an_old_pickle_checkpoint_in_one_line(tmp_path):
    out = tmp_path / "run"
    out.mkdir()
    (out / "checkpoint.npz").write_bytes(pickle.dumps(_Payload(tmp_path / "pwned")))
    process = subprocess.run(
        [sys.executable, "-m", "mp_gym.cli", "optimize", "mp_gym/PandaReach-v0", "--budget",
         "64", "--output", str(out), "--resume", "--no-progress"],
        capture_output=True, text=True, env={**os.environ, "MUJOCO_GL": "egl"}, timeout=300)
    assert process.returncode == 2, process.stderr
    assert process.stderr.count("\n") == 1 and "Traceback" not in process.stderr
    assert "is a pickle" in process.stderr
    assert not (tmp_path / "pwned").exists()


# --- YAML / JSON primitive files ---------------------------------------------------------


@pytest.mark.parametrize(("reader", "size"), [("read_yaml", 20_000), ("read_yaml", 100_000),
                                              ("read_json", 100_000)])
def test_nested_brackets_are_refused_at_once(tmp_path, reader, size):
    import mp_gym.policies as policies

    path = tmp_path / "primitive"
    path.write_text("[" * (size // 2) + "]" * (size // 2))
    start = time.perf_counter()
    with pytest.raises(PersistenceError, match="nested deeper than 64"):
        getattr(policies, reader)(path)
    assert time.perf_counter() - start < 5.0  # was 30 s for 20 kB of YAML; now milliseconds


# --- RL models and checkpoints ------------------------------------------------------------


@pytest.fixture(scope="module")
def saved_ppo(tmp_path_factory):
    pytest.importorskip("stable_baselines3")
    from stable_baselines3.common.env_util import make_vec_env

    from mp_gym._rl._io import save_model
    from mp_gym._rl._setup import RLConfig, build_model, make_env

    config = RLConfig(env_id="mp_gym/PandaReach-v0", algo="ppo", mode="episodic",
                      seed=1,
                      algo_kwargs={"n_steps": 8, "batch_size": 8, "n_epochs": 1})
    model = build_model(config, make_vec_env(lambda: make_env(config), n_envs=1, seed=1))
    folder = tmp_path_factory.mktemp("ppo")
    save_model(model, folder / "model", config)
    return folder


def _inject(zip_path: Path, entries: dict) -> None:
    """Rewrite ``zip_path`` with ``entries`` (name -> object) cloudpickled into ``data``."""
    with zipfile.ZipFile(zip_path) as archive:
        members = {name: archive.read(name) for name in archive.namelist()}
    data = json.loads(members["data"])
    for key, value in entries.items():
        data[key] = {":type:": "<class 'object'>",
                     ":serialized:": base64.b64encode(pickle.dumps(value)).decode()}
    members["data"] = json.dumps(data).encode()
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w") as archive:
        for name, content in members.items():
            archive.writestr(name, content)
    zip_path.write_bytes(buffer.getvalue())


def test_pickled_entries_of_a_model_are_rebuilt_not_unpickled(saved_ppo, tmp_path):
    from mp_gym.rl import load_rl_model

    folder = tmp_path / "model"
    folder.mkdir()
    for name in ("model.zip", "model.json"):
        (folder / name).write_bytes((saved_ppo / name).read_bytes())
    data = json.loads(zipfile.ZipFile(folder / "model.zip").read("data"))
    pickled = [k for k, v in data.items() if isinstance(v, dict) and ":serialized:" in v]
    assert "policy_class" in pickled and "observation_space" in pickled
    _inject(folder / "model.zip", {key: _Payload(tmp_path / "pwned") for key in pickled})
    model, config = load_rl_model(folder)
    assert not (tmp_path / "pwned").exists()
    assert model.observation_space.shape == (config and model.observation_space.shape)
    reference, _ = load_rl_model(saved_ppo)
    obs = np.zeros(model.observation_space.shape, dtype=np.float32)
    np.testing.assert_array_equal(model.predict(obs, deterministic=True)[0],
                                  reference.predict(obs, deterministic=True)[0])


def test_an_unknown_pickled_entry_is_refused_unless_trusted(saved_ppo, tmp_path):
    from mp_gym.rl import load_rl_model

    folder = tmp_path / "model"
    folder.mkdir()
    for name in ("model.zip", "model.json"):
        (folder / name).write_bytes((saved_ppo / name).read_bytes())
    _inject(folder / "model.zip", {"surprise": _Payload(tmp_path / "pwned")})
    with pytest.raises(PersistenceError, match=r"cannot rebuild .*surprise.*--trust-model"):
        load_rl_model(folder)
    assert not (tmp_path / "pwned").exists()
    load_rl_model(folder, trust_model=True)  # the user's explicit choice: it runs
    assert (tmp_path / "pwned").exists()


def test_cli_evaluate_refuses_an_unknown_pickled_entry_in_one_line(saved_ppo, tmp_path):
    folder = tmp_path / "model"
    folder.mkdir()
    for name in ("model.zip", "model.json"):
        (folder / name).write_bytes((saved_ppo / name).read_bytes())
    _inject(folder / "model.zip", {"surprise": _Payload(tmp_path / "pwned")})
    process = subprocess.run(
        [sys.executable, "-m", "mp_gym.cli", "evaluate", "mp_gym/PandaReach-v0", "--model",
         str(folder), "--n", "1", "--output", str(tmp_path / "evaluation.json")],
        capture_output=True, text=True, env={**os.environ, "MUJOCO_GL": "egl"}, timeout=300)
    assert process.returncode == 2, process.stderr
    assert "--trust-model" in process.stderr and "Traceback" not in process.stderr
    assert not (tmp_path / "pwned").exists() and not (tmp_path / "evaluation.json").exists()


def test_a_damaged_replay_buffer_is_refused(tmp_path):
    pytest.importorskip("stable_baselines3")
    from mp_gym._rl._io import _load_replay_buffer

    class Buffer:
        buffer_size = 4
        observations = np.zeros((4, 1, 3), dtype=np.float32)
        next_observations = None
        actions = np.zeros((4, 1, 2), dtype=np.float32)
        rewards = dones = timeouts = np.zeros((4, 1), dtype=np.float32)
        pos, full = 0, False

    payload = np.empty(1, dtype=object)
    payload[0] = _Payload(tmp_path / "pwned")
    np.savez(tmp_path / "object.npz", observations=payload)
    with pytest.raises(ValueError):
        _load_replay_buffer(Buffer(), tmp_path / "object.npz")
    assert not (tmp_path / "pwned").exists()
    fields = {"observations": np.ones((4, 1, 3), np.float32),
              "actions": np.ones((4, 1, 2), np.float32), "rewards": np.ones((4, 1), np.float32),
              "dones": np.ones((4, 1), np.float32), "timeouts": np.ones((4, 1), np.float32)}
    np.savez(tmp_path / "pos.npz", pos=np.int64(7), full=np.bool_(True), **fields)
    with pytest.raises(ValueError, match="pos"):
        _load_replay_buffer(Buffer(), tmp_path / "pos.npz")
    np.savez(tmp_path / "shape.npz", pos=np.int64(1), full=np.bool_(True),
             **{**fields, "actions": np.ones((4, 1, 5), np.float32)})
    with pytest.raises(ValueError, match="actions has shape"):
        _load_replay_buffer(Buffer(), tmp_path / "shape.npz")
    np.savez(tmp_path / "good.npz", pos=np.int64(3), full=np.bool_(True), **fields)
    buffer = Buffer()
    buffer.observations = buffer.observations.copy()
    _load_replay_buffer(buffer, tmp_path / "good.npz")
    assert (buffer.pos, buffer.full, buffer.observations.sum()) == (3, True, 12.0)


@pytest.fixture(scope="module")
def ppo_checkpoint(tmp_path_factory):
    pytest.importorskip("stable_baselines3")
    from mp_gym.rl import train_rl

    out = tmp_path_factory.mktemp("ppo_run")
    kwargs = {"algo": "ppo", "budget": 16, "seed": 2, "eval_every": 8, "n_eval_contexts": 1,
              "algo_kwargs": {"n_steps": 8, "batch_size": 8, "n_epochs": 1}, "output_dir": out}
    train_rl("mp_gym/PandaReach-v0", **kwargs)
    return out, kwargs


def _copy_run(source: Path, target: Path) -> Path:
    import shutil

    shutil.copytree(source, target)
    return target


@pytest.mark.parametrize("damage", ["folder", "escape", "pickled_buffer", "truncated_zip"])
def test_damaged_rl_checkpoints_are_persistence_errors(ppo_checkpoint, tmp_path, damage):
    from mp_gym.rl import train_rl

    source, kwargs = ppo_checkpoint
    out = _copy_run(source, tmp_path / "run")
    state_path = out / "checkpoint" / "checkpoint.json"
    state = json.loads(state_path.read_text())
    if damage == "folder":  # IsADirectoryError before
        state_path.unlink()
        state_path.mkdir()
        match = "is a folder"
    elif damage == "escape":
        state["folder"] = "../../elsewhere"
        state_path.write_text(json.dumps(state))
        match = "bad checkpoint folder"
    elif damage == "pickled_buffer":
        (out / "checkpoint" / state["folder"] / "replay_buffer.pkl").write_bytes(
            pickle.dumps(_Payload(tmp_path / "pwned")))
        match = "pickled replay buffer"
    else:
        zip_path = out / "checkpoint" / state["folder"] / "model.zip"
        zip_path.write_bytes(zip_path.read_bytes()[:100])
        match = "not a readable PPO model"
    with pytest.raises(PersistenceError, match=match):
        train_rl("mp_gym/PandaReach-v0", **{**kwargs, "output_dir": out, "budget": 24},
                 resume=True)
    assert not (tmp_path / "pwned").exists()


def test_cli_train_rl_resume_of_a_damaged_checkpoint_is_one_line(ppo_checkpoint, tmp_path):
    source, _ = ppo_checkpoint
    out = _copy_run(source, tmp_path / "run")
    (out / "checkpoint" / "checkpoint.json").write_text('{"format": "mp_gym.rl.checkpoint"')
    process = subprocess.run(
        [sys.executable, "-m", "mp_gym.cli", "train-rl", "mp_gym/PandaReach-v0", "--budget",
         "24", "--output", str(out), "--resume", "--no-progress"],
        capture_output=True, text=True, env={**os.environ, "MUJOCO_GL": "egl"}, timeout=300)
    assert process.returncode == 2, process.stderr
    assert process.stderr.count("\n") == 1 and "Traceback" not in process.stderr
    assert "not readable JSON" in process.stderr
