"""RayEvaluator: same results as the serial evaluator; crashes and hangs handled (needs Ray)."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest
from optimize.faulty_tasks import FaultyTask, failing_factory

from mp_gym._toy_tasks import ToyReachTask
from mp_gym.errors import EvaluatorError
from mp_gym.evaluators import SerialEvaluator

ray = pytest.importorskip("ray", reason='Ray is optional: pip install "mp_gym[ray]"')

from mp_gym.evaluators import RayEvaluator  # noqa: E402

TASK = ToyReachTask()


@pytest.fixture(scope="module")
def ray_cluster():
    # Ray workers do not inherit sys.path: make tests/ (optimize.faulty_tasks) importable.
    tests = str(Path(__file__).resolve().parents[1])
    path = os.pathsep.join(p for p in (tests, os.environ.get("PYTHONPATH")) if p)
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False,
             runtime_env={"env_vars": {"PYTHONPATH": path}})
    yield
    ray.shutdown()


def _batch(n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(3)
    space = TASK.parameter_space()
    return (0.2 * rng.uniform(space.lower, space.upper, size=(n, space.size)),
            TASK.sample_contexts(rng, n), np.arange(n))


def test_ray_equals_serial(ray_cluster):
    thetas, contexts, seeds = _batch(6)
    clean = SerialEvaluator(TASK).evaluate(thetas, contexts, seeds)
    with RayEvaluator(TASK, n_workers=2) as evaluator:
        result = evaluator.evaluate(thetas, contexts, seeds)
    np.testing.assert_array_equal(result.returns, clean.returns)
    assert result.infos == clean.infos


@pytest.mark.slow
def test_ray_handles_raising_crashing_and_hanging_actors(ray_cluster, tmp_path):
    thetas, contexts, seeds = _batch(6)
    clean = SerialEvaluator(TASK).evaluate(thetas, contexts, seeds)
    faulty = FaultyTask(raise_on=frozenset({1}), flaky_on=frozenset({2}), crash_on=frozenset({3}),
                        hang_on=frozenset({4}), marker_dir=str(tmp_path))
    with RayEvaluator(faulty, n_workers=2, timeout=2.0) as evaluator:
        returns, infos = evaluator.evaluate(thetas, contexts, seeds)
    assert "ValueError: injected failure for seed 1" in infos[1]["error"]
    assert returns[2] == clean.returns[2]
    assert np.isnan(returns[3]) and "died" in infos[3]["error"] and infos[3]["attempts"] == 2
    assert np.isnan(returns[4]) and "timed out after 2.0 s" in infos[4]["error"]
    for i in (0, 5):
        assert returns[i] == clean.returns[i]


def test_ray_factory_failure(ray_cluster):
    with RayEvaluator(failing_factory, n_workers=1) as evaluator, \
            pytest.raises(EvaluatorError, match="FileNotFoundError"):
        evaluator.evaluate(*_batch(1)[:2])
