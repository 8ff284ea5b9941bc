"""Run logs: progress.csv next to every results.json, TensorBoard event files read back."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest

from mp_gym._run_logs import OptimizeTensorBoard, write_progress_csv
from mp_gym._toy_tasks import ToyReachTask
from mp_gym.evaluators import SerialEvaluator
from mp_gym.optimize import optimize


def _toy_run(tmp_path, callback=None):
    task = ToyReachTask()
    return optimize(SerialEvaluator(task), task.parameter_space(), task.sample_contexts,
                    n_contexts=4, budget=200, seed=1, results_path=tmp_path / "results.json",
                    callback=callback)


def _events(logdir):
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    acc = EventAccumulator(str(logdir), size_guidance={"scalars": 0})
    acc.Reload()
    return {tag: acc.Scalars(tag) for tag in acc.Tags()["scalars"]}


def test_progress_csv_next_to_results_reads_back_as_the_history(tmp_path):
    result = _toy_run(tmp_path)
    with open(tmp_path / "progress.csv", newline="") as file:
        rows = list(csv.DictReader(file))
    history = json.loads((tmp_path / "results.json").read_text())["history"]
    assert len(rows) == len(history) == result.n_generations > 1
    for row, stats in zip(rows, result.history, strict=True):
        assert row.keys() == stats._asdict().keys()
        for key, value in stats._asdict().items():
            assert type(value)(row[key]) == value, key  # full repr: exact round trip


def test_progress_csv_leaves_missing_entries_empty(tmp_path):
    path = write_progress_csv(tmp_path / "p.csv", [{"a": 1, "b": None}, {"a": 2, "c": 0.5}])
    assert path.read_text() == "a,b,c\n1,,\n2,,0.5\n"


def test_optimize_tensorboard_event_file_reads_back(tmp_path):
    pytest.importorskip("tensorboard")
    board = OptimizeTensorBoard(tmp_path / "tb")
    result = _toy_run(tmp_path, callback=board)
    board.close()
    events = _events(tmp_path / "tb")
    assert {"optimize/best", "optimize/mean", "optimize/success_rate", "optimize/sigma",
            "optimize/episodes_per_s", "optimize/mean_success_rate",
            "optimize/best_so_far"} <= events.keys()
    steps = [s.n_episodes for s in result.history]
    assert [e.step for e in events["optimize/best"]] == steps
    # event files store float32
    np.testing.assert_allclose([e.value for e in events["optimize/mean"]],
                               [s.mean_return for s in result.history], rtol=1e-6)
    np.testing.assert_allclose([e.value for e in events["optimize/sigma"]],
                               [s.sigma for s in result.history], rtol=1e-6)
    assert len(events["optimize/episodes_per_s"]) == len(steps) - 1  # from generation 2 on
    assert all(e.value > 0 for e in events["optimize/episodes_per_s"])


def test_train_rl_writes_sb3_tensorboard_and_progress_csv(tmp_path):
    pytest.importorskip("stable_baselines3")
    pytest.importorskip("tensorboard")
    from mp_gym.rl import train_rl

    result = train_rl("mp_gym/PandaReach-v0", algo="ppo", mode="episodic", budget=32, seed=0,
                      eval_every=16, n_eval_contexts=2,
                      algo_kwargs={"n_steps": 16, "batch_size": 8, "n_epochs": 1},
                      output_dir=tmp_path / "run", tensorboard=tmp_path / "tb")
    events = _events(tmp_path / "tb")
    # SB3's own scalars and mp_gym's, per rollout of 16 episodes
    for tag in ("rollout/ep_rew_mean", "time/fps", "train/std", "mp_gym/best", "mp_gym/mean",
                "mp_gym/success_rate", "mp_gym/sigma", "mp_gym/episodes_per_s",
                "eval/success_rate"):
        assert tag in events, tag
    assert [e.step for e in events["mp_gym/mean"]] == [16, 32]
    assert events["eval/success_rate"][-1].step == 32
    assert events["eval/success_rate"][-1].value == result.history[-1]["success_rate"]
    with open(tmp_path / "run" / "progress.csv", newline="") as file:
        rows = list(csv.DictReader(file))
    assert [int(r["timesteps"]) for r in rows] == [r["timesteps"] for r in result.history]


def test_cli_optimize_writes_progress_csv_and_tensorboard(tmp_path):
    pytest.importorskip("tensorboard")
    from mp_gym.cli import main

    out, tb = tmp_path / "run", tmp_path / "tb"
    assert main(["optimize", "mp_gym/PandaReach-v0", "--budget", "32",
                 "--contexts-per-candidate", "1", "--target-success", "2", "--output", str(out),
                 "--tensorboard", str(tb), "--no-progress"]) == 0
    history = json.loads((out / "results.json").read_text())["history"]
    with open(out / "progress.csv", newline="") as file:
        assert len(list(csv.DictReader(file))) == len(history) == 2
    assert [e.step for e in _events(tb)["optimize/best"]] == [h["n_episodes"] for h in history]
