"""CMA-ES refinement: improves the toy task, same result on every evaluator, stops cleanly."""

from __future__ import annotations

import json

import numpy as np
import pytest
from optimize.faulty_tasks import FaultyTask, FlatTask

from mp_gym._toy_tasks import ToyReachTask
from mp_gym.evaluators import ProcessPoolEvaluator, SerialEvaluator
from mp_gym.optimize import GenerationStats, OptimizeResult, optimize

TASK = ToyReachTask()
SPACE = TASK.parameter_space()


def _success_rate(theta: np.ndarray, n: int = 100) -> float:
    """Success over ``n`` seeded held-out targets (seeds and contexts unseen in training)."""
    rng = np.random.default_rng(2024)
    contexts = TASK.sample_contexts(rng, n)
    _, infos = SerialEvaluator(TASK).evaluate(np.tile(theta, (n, 1)), contexts,
                                              np.arange(10_000, 10_000 + n))
    return float(np.mean([info["is_success"] for info in infos]))


def _run(evaluator, **kwargs) -> OptimizeResult:
    options = {"budget": 1500, "n_contexts": 8, "seed": 3, "target_success": 1.0,
               "task_id": "toy-reach", **kwargs}
    return optimize(evaluator, SPACE, TASK.sample_contexts, **options)


def test_cma_es_turns_imitation_failure_into_success(tmp_path):
    assert _success_rate(np.zeros(SPACE.size)) == 0.0  # the sag defeats the imitation
    result = _run(SerialEvaluator(TASK, theta_size=SPACE.size),
                  results_path=tmp_path / "run.json", plot_path=tmp_path / "curve.png")
    assert result.stop_reason == "success" and result.n_episodes <= 1500
    assert _success_rate(result.theta) >= 0.95
    assert isinstance(result.history[0], GenerationStats)
    document = json.loads((tmp_path / "run.json").read_text())
    assert document["best"]["theta"] == result.theta.tolist()
    assert document["config"]["seed"] == 3 and document["config"]["popsize"] == 12
    assert len(document["history"]) == result.n_generations
    assert (tmp_path / "curve.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_serial_and_process_pool_runs_are_identical():
    serial = _run(SerialEvaluator(TASK), budget=480, target_success=None)
    with ProcessPoolEvaluator(TASK, n_workers=2) as pool:
        pooled = _run(pool, budget=480, target_success=None)
    np.testing.assert_array_equal(pooled.theta, serial.theta)
    assert pooled.history == serial.history and pooled.n_episodes == 480


def test_the_global_numpy_random_state_is_left_alone():
    np.random.seed(5)  # noqa: NPY002  (a user's legacy global state)
    before = np.random.get_state()[1].copy()  # noqa: NPY002
    a = _run(SerialEvaluator(TASK), budget=200, target_success=None)
    assert np.array_equal(np.random.get_state()[1], before)  # noqa: NPY002
    np.random.standard_normal(5)  # noqa: NPY002  (consuming it does not change the run)
    b = _run(SerialEvaluator(TASK), budget=200, target_success=None)
    assert a.history == b.history


def test_budget_is_never_exceeded():
    result = _run(SerialEvaluator(TASK), budget=300, target_success=None)
    assert result.stop_reason == "budget" and result.n_episodes == 288  # 3 × 12 × 8
    single = optimize(SerialEvaluator(TASK), SPACE, [TASK.context_center], budget=50, seed=0)
    assert single.n_episodes == 48 and single.stop_reason == "budget"


def test_stagnation_stops_the_run():
    result = optimize(SerialEvaluator(FlatTask(1e-6)), SPACE, np.zeros((1, 3)), budget=10_000,
                      patience=4, min_improvement=1e-3, seed=1)
    assert result.stop_reason == "stagnation" and result.n_generations == 5


def test_failed_candidates_do_not_stop_the_run(tmp_path):
    broken = FaultyTask(raise_always=True)
    everything_fails = optimize(SerialEvaluator(broken, retries=0), SPACE, TASK.sample_contexts,
                                n_contexts=2, budget=500, seed=0,
                                results_path=tmp_path / "run.json")
    assert json.loads((tmp_path / "run.json").read_text())["best"]["return"] is None
    assert everything_fails.stop_reason == "all candidates failed"
    assert everything_fails.n_generations == 0 and everything_fails.n_episodes == 24
    assert np.isnan(everything_fails.best_return)
    half = optimize(SerialEvaluator(FaultyTask(raise_above=0.0)), SPACE, TASK.sample_contexts,
                    n_contexts=2, budget=240, seed=0)
    assert half.stop_reason == "budget" and half.n_generations == 10
    assert sum(stats.n_failed for stats in half.history) > 0
    assert half.theta[0] <= 0.0 and np.isfinite(half.best_return)


def test_bad_arguments():
    serial = SerialEvaluator(TASK)
    with pytest.raises(ValueError, match=r"below one generation \(12 candidates × 8"):
        _run(serial, budget=50)
    with pytest.raises(ValueError, match="must match the 2 fixed contexts"):
        optimize(serial, SPACE, np.zeros((2, 3)) + TASK.context_center, n_contexts=3)
    with pytest.raises(ValueError, match="`theta0`"):
        optimize(serial, SPACE, [TASK.context_center], theta0=SPACE.upper + 1.0)
    with pytest.raises(ValueError, match="needs a `checkpoint_path`"):
        optimize(serial, SPACE, [TASK.context_center], resume=True)
    with pytest.raises(ValueError, match=r"`contexts\(rng, n_contexts\)` must have shape"):
        optimize(serial, SPACE, lambda rng, n: np.zeros((n + 1, 3)), n_contexts=2)
    with pytest.raises(ValueError, match="`sigma0` must be > 0"):
        optimize(serial, SPACE, [TASK.context_center], sigma0=0.0)
    with pytest.raises(ValueError, match="`contexts` must contain only finite"):
        optimize(serial, SPACE, [[np.nan, 0.0, 0.0]])
