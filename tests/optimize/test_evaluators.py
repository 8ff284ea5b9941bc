"""Evaluators: the same results whatever the engine, bad input, crashes, hangs."""

from __future__ import annotations

import os
import signal

import numpy as np
import pytest
from optimize.faulty_tasks import FaultyTask, failing_factory, hanging_factory

from mp_gym._toy_tasks import ToyReachTask
from mp_gym.errors import EvaluatorError
from mp_gym.evaluators import Evaluation, ProcessPoolEvaluator, SerialEvaluator

TASK = ToyReachTask()
SIZE = TASK.theta_size


def _batch(n: int = 12, seed: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    space = TASK.parameter_space()
    thetas = 0.2 * rng.uniform(space.lower, space.upper, size=(n, SIZE))
    return thetas, TASK.sample_contexts(rng, n), rng.integers(0, 1000, size=n)


@pytest.fixture(scope="module")
def pool():
    with ProcessPoolEvaluator(TASK, n_workers=2, theta_size=SIZE) as evaluator:
        yield evaluator


def test_serial_and_pool_give_identical_results_in_input_order(pool):
    thetas, contexts, seeds = _batch()
    serial = SerialEvaluator(TASK, theta_size=SIZE).evaluate(thetas, contexts, seeds)
    pooled = pool.evaluate(thetas, contexts, seeds)
    assert isinstance(pooled, Evaluation)
    np.testing.assert_array_equal(pooled.returns, serial.returns)
    assert pooled.infos == serial.infos
    reverse = pool.evaluate(thetas[::-1], contexts[::-1], seeds[::-1])
    np.testing.assert_array_equal(reverse.returns, serial.returns[::-1])


def test_the_seed_matters_and_defaults_to_the_index():
    thetas, contexts, _ = _batch(3)
    evaluator = SerialEvaluator(TASK)
    default = evaluator.evaluate(thetas, contexts)
    explicit = evaluator.evaluate(thetas, contexts, [0, 1, 2])
    other = evaluator.evaluate(thetas, contexts, [5, 6, 7])
    np.testing.assert_array_equal(default.returns, explicit.returns)
    assert np.all(default.returns != other.returns)


def test_bad_inputs_are_rejected_at_the_boundary():
    evaluator = SerialEvaluator(TASK, theta_size=SIZE, context_size=3,
                                context_check=TASK.check_contexts)
    thetas, contexts, _ = _batch(3)
    bad = thetas.copy()
    bad[1, 4] = np.nan
    with pytest.raises(ValueError, match=r"`thetas` must be finite; rows \[1\]"):
        evaluator.evaluate(bad, contexts)
    bad[1, 4] = np.inf
    with pytest.raises(ValueError, match=r"rows \[1\]"):
        evaluator.evaluate(bad, contexts)
    with pytest.raises(ValueError, match=rf"`thetas` must have shape \(n, {SIZE}\)"):
        evaluator.evaluate(thetas[:, :-1], contexts)
    with pytest.raises(ValueError, match=r"`contexts` must have shape \(3, 3\)"):
        evaluator.evaluate(thetas, contexts[:2])
    far = contexts.copy()
    far[2] += 1.0
    with pytest.raises(ValueError, match=r"rows \[2\] lie outside the target box"):
        evaluator.evaluate(thetas, far)
    with pytest.raises(ValueError, match="`seeds` must be integers"):
        evaluator.evaluate(thetas, contexts, [0.5, 1.0, 2.0])
    with pytest.raises(ValueError, match="`seeds` must be >= 0"):
        evaluator.evaluate(thetas, contexts, [0, -1, 2])
    with pytest.raises(ValueError, match="`factory` must be callable"):
        SerialEvaluator(42)  # type: ignore[arg-type]
    assert evaluator.evaluate(np.empty((0, SIZE)), np.empty((0, 3))).returns.shape == (0,)


def _check_faults(evaluator, clean, marker_dir):
    """Seeds 1: always raises, 2: flaky (first attempt), 4: NaN return; others clean."""
    thetas, contexts, _ = _batch(6)
    seeds = np.arange(6)
    returns, infos = evaluator.evaluate(thetas, contexts, seeds)
    expected, expected_infos = clean.evaluate(thetas, contexts, seeds)
    assert np.isnan(returns[1]) and infos[1]["failed"] and infos[1]["attempts"] == 2
    assert "ValueError: injected failure for seed 1" in infos[1]["error"]
    assert returns[2] == expected[2] and infos[2] == expected_infos[2]  # retried once, fine
    assert np.isnan(returns[4]) and "non-finite return" in infos[4]["error"]
    for i in (0, 3, 5):
        assert returns[i] == expected[i] and infos[i] == expected_infos[i]
    return returns, infos


def test_serial_retries_once_then_fails_the_episode(tmp_path):
    faulty = FaultyTask(raise_on=frozenset({1}), flaky_on=frozenset({2}),
                        nan_on=frozenset({4}), marker_dir=str(tmp_path))
    _check_faults(SerialEvaluator(faulty), SerialEvaluator(TASK), tmp_path)
    no_retry = SerialEvaluator(faulty, retries=0)
    _, infos = no_retry.evaluate(*_batch(2)[:2], [1, 0])
    assert infos[0]["attempts"] == 1


def test_pool_survives_raising_crashing_and_hanging_workers(tmp_path):
    faulty = FaultyTask(raise_on=frozenset({1}), flaky_on=frozenset({2}), crash_on=frozenset({3}),
                        hang_on=frozenset({5}), nan_on=frozenset({4}), marker_dir=str(tmp_path))
    thetas, contexts, _ = _batch(7)
    clean = SerialEvaluator(TASK).evaluate(thetas, contexts, np.arange(7))
    with ProcessPoolEvaluator(faulty, n_workers=2, timeout=1.0) as evaluator:
        returns, infos = evaluator.evaluate(thetas, contexts, np.arange(7))
        assert "ValueError: injected failure for seed 1" in infos[1]["error"]
        assert returns[2] == clean.returns[2]
        assert np.isnan(returns[3]) and infos[3]["attempts"] == 2
        assert "worker process died (exit code 3)" in infos[3]["error"]
        assert "non-finite return" in infos[4]["error"]
        assert np.isnan(returns[5]) and "timed out after 1.0 s" in infos[5]["error"]
        for i in (0, 6):
            assert returns[i] == clean.returns[i] and infos[i] == clean.infos[i]
        again = evaluator.evaluate(thetas[[0, 6]], contexts[[0, 6]], [0, 6])  # pool still works
        np.testing.assert_array_equal(again.returns, clean.returns[[0, 6]])


@pytest.mark.parametrize("engine", [SerialEvaluator, ProcessPoolEvaluator])
def test_a_factory_that_fails_raises_a_clear_error(engine):
    kwargs = {} if engine is SerialEvaluator else {"n_workers": 1}
    evaluator = engine(failing_factory, **kwargs)
    with pytest.raises(EvaluatorError, match=r"FileNotFoundError: model\.xml not found"):
        evaluator.evaluate(*_batch(2)[:2])
    evaluator.close()


def test_a_factory_that_hangs_is_given_up_on():
    with ProcessPoolEvaluator(hanging_factory, n_workers=1, start_timeout=0.5) as evaluator, \
            pytest.raises(EvaluatorError, match=r"did not start within 0\.5 s"):
        evaluator.evaluate(*_batch(1)[:2])


def test_pool_arguments_are_validated():
    with pytest.raises(ValueError, match="start_method"):
        ProcessPoolEvaluator(TASK, start_method="threads")
    with pytest.raises(ValueError, match="n_workers"):
        ProcessPoolEvaluator(TASK, n_workers=0)
    with pytest.raises(ValueError, match="timeout"):
        ProcessPoolEvaluator(TASK, timeout=-1.0)


def test_spawn_start_method_gives_the_same_results():
    thetas, contexts, seeds = _batch(4)
    serial = SerialEvaluator(TASK).evaluate(thetas, contexts, seeds)
    with ProcessPoolEvaluator(TASK, n_workers=1, start_method="spawn") as evaluator:
        spawned = evaluator.evaluate(thetas, contexts, seeds)
    np.testing.assert_array_equal(spawned.returns, serial.returns)


def test_batches_give_the_results_of_single_episodes(pool):
    thetas, contexts, seeds = _batch(10)
    single = SerialEvaluator(TASK).evaluate(thetas, contexts, seeds)
    batched = SerialEvaluator(TASK, batch_size=4).evaluate(thetas, contexts, seeds)
    np.testing.assert_array_equal(batched.returns, single.returns)  # run_batch == run
    assert batched.infos == single.infos
    with ProcessPoolEvaluator(TASK, n_workers=2, batch_size=3) as evaluator:
        pooled = evaluator.evaluate(thetas, contexts, seeds)
    np.testing.assert_array_equal(pooled.returns, single.returns)


def test_faults_inside_batches_are_attributed_to_one_episode(tmp_path):
    faulty = FaultyTask(raise_on=frozenset({1}), crash_on=frozenset({3}), hang_on=frozenset({6}),
                        marker_dir=str(tmp_path))
    thetas, contexts, _ = _batch(8)
    clean = SerialEvaluator(TASK).evaluate(thetas, contexts, np.arange(8))
    serial = SerialEvaluator(faulty, batch_size=4).evaluate(thetas[:3], contexts[:3], [0, 1, 2])
    assert serial.infos[1]["attempts"] == 2 and serial.returns[2] == clean.returns[2]
    with ProcessPoolEvaluator(faulty, n_workers=2, timeout=1.0, batch_size=4) as evaluator:
        returns, infos = evaluator.evaluate(thetas, contexts, np.arange(8))
    assert "injected failure for seed 1" in infos[1]["error"] and infos[1]["attempts"] == 2
    assert "died (exit code 3)" in infos[3]["error"] and infos[3]["attempts"] == 2
    assert "timed out after 1.0 s" in infos[6]["error"] and infos[6]["attempts"] == 1
    for i in (0, 2, 4, 5, 7):
        assert returns[i] == clean.returns[i] and infos[i] == clean.infos[i]


def test_a_worker_killed_between_calls_is_replaced(pool):
    thetas, contexts, seeds = _batch(4)
    before = pool.evaluate(thetas, contexts, seeds)
    victim = pool._backend.processes[0]
    os.kill(victim.pid, signal.SIGKILL)
    victim.join()
    after = pool.evaluate(thetas, contexts, seeds)
    np.testing.assert_array_equal(after.returns, before.returns)
    assert pool._backend.processes[0].pid != victim.pid


@pytest.mark.parametrize(("short", "message"), [
    (False, "RuntimeError: run_batch is broken"),
    (True, "run_batch returned 1 results for 4 episodes")])
def test_a_broken_run_batch_is_reported_not_hidden(short, message):
    from optimize.faulty_tasks import BrokenBatchTask

    thetas, contexts, seeds = _batch(4)
    result = SerialEvaluator(BrokenBatchTask(short=short), batch_size=4, retries=0).evaluate(
        thetas, contexts, seeds)
    assert np.isnan(result.returns).all()  # no silent fallback to the one-by-one results
    for info in result.infos:
        assert message in info["error"] and "a bug in run_batch" in info["error"]
