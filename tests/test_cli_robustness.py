"""Output folders, locks, interrupts and help texts of the ``mp-gym`` commands.

Each command checks its arguments and output path before it computes anything: a rejected
command creates nothing and ends with one line on stderr and exit code 2.
"""

from __future__ import annotations

import errno
import json
import os
import shlex
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from mp_gym import _checkpoint
from mp_gym._files import OutputError, RunLock
from mp_gym.cli import build_parser, main
from mp_gym.optimize import OptimizeInterrupted

TESTS = Path(__file__).resolve().parent
sys.path.insert(0, str(TESTS))
from optimize.runs import toy_run  # noqa: E402

REACH = "mp_gym/PandaReach-v0"


def _one_line_error(capsys, code: int, *needles: str) -> str:
    err = capsys.readouterr().err
    assert code == 2, err
    assert err.count("\n") == 1 and "Traceback" not in err, err
    for needle in needles:
        assert needle in err, err
    return err


# --- output paths that are files, read-only or on a full disk ---------------------------


def _commands(blocker: Path) -> dict[str, list[str]]:
    """Each command with its output under ``blocker`` (a file, so never writable)."""
    out = str(blocker / "out")
    return {
        "demo": ["demo", "--quick", "--output", out],
        "demo-primitives": ["demo", "--primitives-only", "--output", out],
        "optimize": ["optimize", REACH, "--output", out],
        "fit": ["fit", REACH, "--output", out + "/fit.json"],
        "evaluate": ["evaluate", REACH, "--output", out + "/evaluation.json"],
        "train-rl": ["train-rl", REACH, "--budget", "16", "--output", out],
        "render": ["render", REACH, "--output", out + "/x.gif"],
        "check-trajectory": ["check-trajectory", "--demo", "--plot", out + "/plot.png"],
    }


@pytest.mark.parametrize("command", list(_commands(Path("x"))))
def test_an_output_under_a_file_is_one_line_before_any_work(tmp_path, capsys, monkeypatch,
                                                            command):
    from mp_gym.envs._base import MPGymEnv

    def no_simulation(*args, **kwargs):  # refused before computing: no env is ever built
        raise RuntimeError("a simulation was built before the output path was checked")

    monkeypatch.setattr(MPGymEnv, "__init__", no_simulation)
    blocker = tmp_path / "a_file"
    blocker.write_text("not a folder")
    code = main(_commands(blocker)[command])
    _one_line_error(capsys, code, "is a file, not a folder")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a_file"]


def test_an_output_folder_given_as_file_name(tmp_path, capsys):
    code = main(["evaluate", REACH, "--output", str(tmp_path)])
    _one_line_error(capsys, code, "is a folder; expected a file name")


@pytest.mark.skipif(os.geteuid() == 0 if hasattr(os, "geteuid") else True,
                    reason="root may write into read-only folders")
def test_a_read_only_folder_is_one_line(tmp_path, capsys):
    folder = tmp_path / "ro"
    folder.mkdir()
    folder.chmod(0o500)
    try:
        code = main(["optimize", REACH, "--output", str(folder / "run")])
        _one_line_error(capsys, code, "is not writable")
    finally:
        folder.chmod(0o700)


def test_read_only_is_refused_as_a_check(tmp_path, monkeypatch):
    """(The suite may run as root, for whom every folder is writable: the check itself.)"""
    from mp_gym import _files

    monkeypatch.setattr(_files.os, "access", lambda path, mode: False)
    with pytest.raises(OutputError, match="is not writable"):
        _files.check_output_dir(tmp_path / "run")
    with pytest.raises(OutputError, match="is not writable"):
        _files.check_output_file(tmp_path / "x.json")


def test_a_full_disk_is_one_line(tmp_path, capsys, monkeypatch):
    from mp_gym import _files

    def full(*args, **kwargs):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(tmp_path / "x"))

    monkeypatch.setattr(_files, "atomic_write_bytes", full)
    monkeypatch.setattr(_files.tempfile, "mkstemp", full)
    code = main(["demo", "--primitives-only", "--output", str(tmp_path / "demo")])
    _one_line_error(capsys, code, "No space left on device")


# --- existing runs, resume, rejected commands --------------------------------------------


@pytest.fixture(scope="module")
def finished_run(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("optimize") / "run"
    assert main(["optimize", REACH, "--budget", "64", "--output", str(out),
                 "--no-progress"]) == 0
    return out


def test_results_say_the_run_finished(finished_run):
    assert json.loads((finished_run / "results.json").read_text())["status"] == "finished"


def test_an_existing_run_needs_resume_or_overwrite(finished_run, capsys):
    before = (finished_run / "results.json").read_bytes()
    code = main(["optimize", REACH, "--budget", "64", "--output", str(finished_run)])
    _one_line_error(capsys, code, "already holds a run", "--resume", "--overwrite")
    assert (finished_run / "results.json").read_bytes() == before


def test_resume_without_checkpoint_is_an_error_and_creates_nothing(tmp_path, capsys):
    out = tmp_path / "run"
    _one_line_error(capsys, main(["optimize", REACH, "--output", str(out), "--resume"]),
                    "no checkpoint")
    _one_line_error(capsys, main(["train-rl", REACH, "--budget", "16", "--output", str(out),
                                  "--resume"]), "no checkpoint")
    assert not out.exists()


@pytest.mark.parametrize("argv", [
    ["--budget", "0"], ["--budget", "10"], ["--seed", "-1"], ["--contexts-per-candidate", "0"],
    ["--workers", "0"], ["--ray-address", "auto"], ["--resume", "--overwrite"]])
def test_a_rejected_optimize_creates_nothing(tmp_path, capsys, argv):
    out = tmp_path / "run"
    code = main(["optimize", REACH, "--output", str(out), *argv])
    _one_line_error(capsys, code)
    assert not out.exists()


# --- the lock and orphan temporary files --------------------------------------------------


def test_a_second_run_into_a_folder_in_use_is_refused(tmp_path):
    with RunLock(tmp_path), pytest.raises(OutputError, match="in use by another mp_gym run"):
        toy_run(str(tmp_path / "ckpt.npz"), None, budget=192)
    toy_run(str(tmp_path / "ckpt.npz"), None, budget=192)  # released: runs


def test_the_lock_refuses_another_process(tmp_path):
    code = ("import sys, time; from mp_gym._files import RunLock\n"
            "with RunLock(sys.argv[1]):\n    print('locked', flush=True); time.sleep(60)\n")
    holder = subprocess.Popen([sys.executable, "-c", code, str(tmp_path)],
                              stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "locked"
        with pytest.raises(OutputError, match=rf"pid {holder.pid}"):
            RunLock(tmp_path).__enter__()
    finally:
        holder.kill()
        holder.wait()
    with RunLock(tmp_path):  # the kernel released the dead holder's lock
        pass


def test_orphan_temporary_files_are_removed_on_the_next_start(tmp_path):
    orphan = tmp_path / ".ckpt.npz.k2j3h4.tmp"
    orphan.write_bytes(b"half a checkpoint")
    keep = tmp_path / "notes.tmp"  # not one of ours (not hidden)
    keep.write_text("mine")
    toy_run(str(tmp_path / "ckpt.npz"), None, budget=192)
    assert not orphan.exists() and keep.exists()


# --- interrupts ---------------------------------------------------------------------------


def test_an_interrupt_keeps_the_last_finished_generation(tmp_path):
    reference = toy_run(None, None)
    checkpoint, results = tmp_path / "ckpt.npz", tmp_path / "results.json"

    def interrupt(stats):
        if stats.generation == 2:
            raise KeyboardInterrupt

    with pytest.raises(OptimizeInterrupted) as caught:
        toy_run(str(checkpoint), str(results), callback=interrupt)
    # generation 2 finished before the interrupt: it is in the checkpoint
    assert caught.value.result.n_generations == 3
    assert _checkpoint.load_checkpoint(checkpoint, "toy-reach")["n_episodes"] \
        == caught.value.result.n_episodes
    document = json.loads(results.read_text())
    assert document["status"] == "interrupted" and len(document["history"]) == 3
    resumed = toy_run(str(checkpoint), str(results), resume=True)
    np.testing.assert_array_equal(resumed.theta, reference.theta)
    assert resumed.history == reference.history
    assert json.loads(results.read_text())["status"] == "finished"


def test_a_failure_is_recorded_in_the_results(tmp_path):
    results = tmp_path / "results.json"

    def fail(stats):
        if stats.generation == 1:
            raise RuntimeError("evaluator broke")

    with pytest.raises(RuntimeError, match="evaluator broke"):
        toy_run(str(tmp_path / "ckpt.npz"), str(results), callback=fail)
    document = json.loads(results.read_text())
    assert document["status"] == "failed" and len(document["history"]) == 2


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_cli_interrupt_writes_a_checkpoint_and_says_how_to_continue(tmp_path, sig):
    out = tmp_path / "run"
    argv = ["optimize", REACH, "--budget", "3000", "--output", str(out), "--no-progress"]
    process = subprocess.Popen([sys.executable, "-m", "mp_gym.cli", *argv],
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                               env={**os.environ, "MUJOCO_GL": "egl"})
    deadline = time.monotonic() + 120
    while not (out / "checkpoint.npz").exists() and time.monotonic() < deadline:
        time.sleep(0.1)  # written once the run starts (resumable from the very start)
    time.sleep(1.0)  # inside the first generation (its 64 episodes take seconds)
    process.send_signal(sig)
    _, err = process.communicate(timeout=120)
    assert process.returncode == 130, err
    last = err.strip().splitlines()[-1]
    assert last.startswith("interrupted after ") and "; continue with: mp-gym optimize " in last
    n = int(last.split()[2])
    assert shlex.split(last.split("continue with: ")[1])[1:] == [*argv, "--resume"]
    assert _checkpoint.load_checkpoint(out / "checkpoint.npz", _task_id(out))["n_episodes"] == n
    assert json.loads((out / "results.json").read_text())["status"] == "interrupted"
    # the printed command continues (with a budget that ends after one more generation)
    assert main([*argv[:3], str(n + 64), *argv[4:], "--resume"]) == 0
    assert json.loads((out / "results.json").read_text())["status"] == "finished"


def _task_id(out: Path) -> str:
    return json.loads((out / "results.json").read_text())["config"]["task_id"]


# --- help texts ---------------------------------------------------------------------------


def test_every_help_shows_the_defaults():
    parser = build_parser()
    sub = next(a for a in parser._actions if a.dest == "command")
    for name, command in sub.choices.items():
        formatter = command.formatter_class(prog=name)
        for action in command._actions:
            if action.option_strings and action.default not in (None, False, True, "==SUPPRESS=="):
                shown = formatter._get_help_string(action)
                assert "default" in shown, (name, action.dest, shown)
    text = " ".join(sub.choices["optimize"].format_help().split())
    # run-spec options default to the --config file's, else to the default their help names
    assert "stop when the best candidate reaches this success rate (default 1.0)" in text


def test_the_demo_replaces_its_own_run_and_says_so(tmp_path, capsys):
    out = tmp_path / "demo"
    assert main(["demo", "--primitives-only", "--output", str(out)]) == 0
    assert "replacing" not in capsys.readouterr().out
    assert main(["demo", "--primitives-only", "--output", str(out)]) == 0
    assert f"note: replacing the previous demo run in {out}" in capsys.readouterr().out
