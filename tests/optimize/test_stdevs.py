"""Per-entry initial standard deviations of CMA-ES (``theta_stdevs``, pycma's ``CMA_stds``)."""

from __future__ import annotations

import numpy as np
import pytest
from optimize.runs import toy_run

from mp_gym._toy_tasks import ToyReachTask
from mp_gym.errors import PersistenceError
from mp_gym.evaluators import SerialEvaluator
from mp_gym.optimize import optimize

TASK = ToyReachTask()
SPACE = TASK.parameter_space()


def _first_generation(theta_stdevs: np.ndarray | None) -> np.ndarray:
    """θ of the candidates of generation 0 (recorded by a wrapping evaluator)."""
    seen: list[np.ndarray] = []
    serial = SerialEvaluator(TASK)

    class Recorder:
        def evaluate(self, thetas, contexts, seeds):
            if not seen:
                seen.append(np.array(thetas))
            return serial.evaluate(thetas, contexts, seeds)

    optimize(Recorder(), SPACE, [TASK.context_center], budget=400, popsize=200,
             theta_stdevs=theta_stdevs, patience=None, seed=1)
    return seen[0]


def test_initial_spread_follows_theta_stdevs() -> None:
    half = (SPACE.upper - SPACE.lower) / 2
    stdevs = np.linspace(0.01, 0.04, SPACE.size) * half
    thetas = _first_generation(stdevs)
    # 200 samples: the empirical std is within ~15 % of the requested (5 sigma of its error)
    np.testing.assert_allclose(thetas.std(axis=0), stdevs, rtol=0.15)
    uniform = _first_generation(None)
    np.testing.assert_allclose(uniform.std(axis=0), 0.2 * half, rtol=0.15)


def test_theta_stdevs_are_validated_and_part_of_the_resume_settings(tmp_path) -> None:
    serial = SerialEvaluator(TASK)
    with pytest.raises(ValueError, match="theta_stdevs"):
        optimize(serial, SPACE, [TASK.context_center], theta_stdevs=np.ones(SPACE.size + 1))
    with pytest.raises(ValueError, match="theta_stdevs"):
        optimize(serial, SPACE, [TASK.context_center], theta_stdevs=np.zeros(SPACE.size))
    checkpoint = tmp_path / "run.npz"
    stdevs = 0.05 * (SPACE.upper - SPACE.lower)
    first = toy_run(checkpoint, theta_stdevs=stdevs, budget=96)
    resumed = toy_run(checkpoint, theta_stdevs=stdevs, budget=96, resume=True)
    np.testing.assert_array_equal(first.theta, resumed.theta)
    with pytest.raises(PersistenceError, match="theta_stdevs"):
        toy_run(checkpoint, budget=96, resume=True)
