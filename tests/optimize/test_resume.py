"""Checkpoints: a run killed at any moment resumes to the uninterrupted result, bit for bit."""

from __future__ import annotations

import json
import os
import pickle
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from optimize.runs import toy_run

from mp_gym import _checkpoint
from mp_gym.errors import PersistenceError

TESTS = Path(__file__).resolve().parents[1]


def _subprocess(checkpoint: Path, results: Path, exit_after: str, cost: int = 1
                ) -> subprocess.Popen:
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(
        p for p in (str(TESTS), os.environ.get("PYTHONPATH")) if p)}
    return subprocess.Popen([sys.executable, "-m", "optimize.runs", str(checkpoint),
                             str(results), exit_after, str(cost)], env=env, cwd=TESTS)


def _same(a, b) -> None:
    np.testing.assert_array_equal(a.theta, b.theta)
    np.testing.assert_array_equal(a.mean_theta, b.mean_theta)
    assert a.history == b.history
    assert (a.n_episodes, a.stop_reason, a.best_return) == (b.n_episodes, b.stop_reason,
                                                            b.best_return)


def _document(path: Path) -> dict:
    document = json.loads(path.read_text())
    document.pop("wall_time_s")
    return document


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    folder = tmp_path_factory.mktemp("reference")
    result = toy_run(str(folder / "ckpt.npz"), str(folder / "results.json"))
    return result, _document(folder / "results.json")


def test_killed_run_resumes_to_the_uninterrupted_result(reference, tmp_path):
    checkpoint, results = tmp_path / "ckpt.npz", tmp_path / "results.json"
    # dies right after generation 3; the last checkpoint is from generation 2
    assert _subprocess(checkpoint, results, "3").wait() == 17
    assert checkpoint.exists() and not results.exists()
    state = _checkpoint.load_checkpoint(checkpoint, "toy-reach")
    assert len(state["history"]) == 2
    resumed = toy_run(str(checkpoint), str(results), resume=True)
    _same(resumed, reference[0])
    assert _document(results) == reference[1]
    again = toy_run(str(checkpoint), None, resume=True)  # a finished run stays finished
    _same(again, reference[0])


@pytest.mark.slow
def test_sigkill_at_an_arbitrary_moment(reference, tmp_path):
    checkpoint, results = tmp_path / "ckpt.npz", tmp_path / "results.json"
    process = _subprocess(checkpoint, results, "-", cost=100)
    while not checkpoint.exists() and process.poll() is None:
        time.sleep(0.05)
    time.sleep(float(np.random.default_rng().uniform(0.0, 0.5)))  # anywhere after it
    process.send_signal(signal.SIGKILL)
    assert process.wait() == -signal.SIGKILL  # killed, not finished
    resumed = toy_run(str(checkpoint), str(results), resume=True)
    _same(resumed, reference[0])


def test_a_failed_write_keeps_the_previous_checkpoint(tmp_path, monkeypatch):
    path = tmp_path / "ckpt.npz"
    _checkpoint.save_checkpoint(path, "toy-reach", {"history": [1]})

    def broken_replace(src, dst):
        raise OSError("disk full")

    monkeypatch.setattr(_checkpoint.os, "replace", broken_replace)
    with pytest.raises(OSError, match="disk full"):
        _checkpoint.save_checkpoint(path, "toy-reach", {"history": [1, 2]})
    monkeypatch.undo()
    assert _checkpoint.load_checkpoint(path, "toy-reach")["history"] == [1]
    assert list(tmp_path.iterdir()) == [path]  # no temporary file left behind


def test_foreign_corrupt_and_mismatched_checkpoints_are_refused(reference, tmp_path):
    checkpoint = tmp_path / "ckpt.npz"
    toy_run(str(checkpoint), None, budget=200)
    with pytest.raises(PersistenceError, match="belongs to task 'toy-reach', not to 'other'"):
        toy_run(str(checkpoint), None, resume=True, task_id="other")
    with pytest.raises(PersistenceError, match=r"other settings \(seed: 7 != 8"):
        toy_run(str(checkpoint), None, resume=True, seed=8)
    document = _checkpoint.load_checkpoint(checkpoint, "toy-reach")
    arrays = document.pop("arrays")
    document["format_version"] = 99
    _checkpoint.save_checkpoint(checkpoint, "toy-reach", document, arrays)
    with pytest.raises(PersistenceError, match="format version 99; this mp_gym reads version 2"):
        toy_run(str(checkpoint), None, resume=True)
    checkpoint.write_bytes(b"PK\x03\x04 not a zip")
    with pytest.raises(PersistenceError, match="not a readable optimisation checkpoint"):
        toy_run(str(checkpoint), None, resume=True)
    checkpoint.write_bytes(b"not an archive")
    with pytest.raises(PersistenceError, match="not an mp_gym optimisation checkpoint"):
        toy_run(str(checkpoint), None, resume=True)
    checkpoint.write_bytes(pickle.dumps({"some": "dict"}))
    with pytest.raises(PersistenceError, match="is a pickle"):
        toy_run(str(checkpoint), None, resume=True)


def test_a_larger_budget_extends_a_finished_run(tmp_path):
    checkpoint = tmp_path / "ckpt.npz"
    short = toy_run(str(checkpoint), None, budget=480)
    assert short.stop_reason == "budget" and short.n_episodes == 480
    extended = toy_run(str(checkpoint), None, resume=True, budget=960)
    direct = toy_run(None, None, budget=960)
    _same(extended, direct)
