"""Ray on a local two-node cluster (``ray.cluster_utils.Cluster``): optimize through the
library and the CLI, with a worker killed mid-generation and a node removed mid-run; the
results stay bit-identical to an undisturbed serial run."""

from __future__ import annotations

import os
import threading
from pathlib import Path

import numpy as np
import pytest
from optimize.faulty_tasks import FaultyTask
from optimize.runs import toy_run

from mp_gym._toy_tasks import ToyReachTask

ray = pytest.importorskip("ray", reason='Ray is optional: pip install "mp_gym[ray]"')
cluster_utils = pytest.importorskip("ray.cluster_utils")

from mp_gym.evaluators import RayEvaluator  # noqa: E402

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def cluster():
    tests = str(Path(__file__).resolve().parents[1])
    path = os.pathsep.join(p for p in (tests, os.environ.get("PYTHONPATH")) if p)
    if ray.is_initialized():
        ray.shutdown()
    local = cluster_utils.Cluster(initialize_head=True, head_node_args={"num_cpus": 1})
    local.add_node(num_cpus=1)
    ray.init(address=local.address, include_dashboard=False, log_to_driver=False,
             runtime_env={"env_vars": {"PYTHONPATH": path}})
    local.wait_for_nodes()
    yield local
    ray.shutdown()
    local.shutdown()


def _same(a, b) -> None:
    np.testing.assert_array_equal(a.theta, b.theta)
    np.testing.assert_array_equal(a.mean_theta, b.mean_theta)
    assert a.history == b.history and a.n_episodes == b.n_episodes


def test_two_nodes_and_a_worker_killed_mid_generation(cluster, tmp_path):
    assert len([n for n in ray.nodes() if n["Alive"]]) == 2
    reference = toy_run(None, None, budget=192)
    # the worker running every 7th episode of the run dies on its first attempt (several
    # generations are hit); the episode seeds are those an undisturbed run draws
    task = ToyReachTask()
    space = task.parameter_space()
    seeds = _episode_seeds(budget=192)
    faulty = FaultyTask(crash_once_on=frozenset(seeds[::7]), marker_dir=str(tmp_path))
    with RayEvaluator(faulty, n_workers=2, theta_size=space.size,
                      context_check=task.check_contexts) as evaluator:
        result = toy_run(None, None, budget=192, evaluator=evaluator)
    assert len(list(tmp_path.glob("crashed-*"))) == len(set(seeds[::7]))  # the kills happened
    _same(result, reference)


def test_a_node_removed_mid_run(cluster, tmp_path):
    reference = toy_run(None, None, budget=128, task=ToyReachTask(cost_factor=100))
    task = ToyReachTask(cost_factor=100)  # slow enough episodes to remove a node in flight
    space = task.parameter_space()
    extra = cluster.add_node(num_cpus=1)
    cluster.wait_for_nodes()
    removed = threading.Event()

    def remove(stats) -> None:
        if stats.generation == 0 and not removed.is_set():
            threading.Timer(0.3, lambda: (cluster.remove_node(extra), removed.set())).start()

    with RayEvaluator(task, n_workers=3, theta_size=space.size,
                      context_check=task.check_contexts, timeout=120.0) as evaluator:
        result = toy_run(None, None, budget=128, task=task, evaluator=evaluator, callback=remove)
    assert removed.wait(60)
    _same(result, reference)


def test_cli_optimize_on_the_cluster_equals_serial(cluster, tmp_path, capsys):
    from mp_gym.cli import main

    common = ["optimize", "mp_gym/PandaReach-v0", "--budget", "64", "--no-progress",
              "--target-success", "2"]
    assert main([*common, "--output", str(tmp_path / "serial")]) == 0
    assert main([*common, "--output", str(tmp_path / "ray"), "--evaluator", "ray",
                 "--ray-address", cluster.address, "--workers", "2"]) == 0
    import json

    serial, on_ray = (json.loads((tmp_path / name / "results.json").read_text())
                      for name in ("serial", "ray"))
    assert on_ray["config"]["evaluator"] == "RayEvaluator"
    assert on_ray["best"] == serial["best"] and on_ray["history"] == serial["history"]


def _episode_seeds(budget: int) -> list[int]:
    """The episode seeds a toy run of ``budget`` episodes uses (recorded by a serial run)."""
    seen: list[int] = []

    class Recorder:
        def __init__(self) -> None:
            self.inner = ToyReachTask()()

        def run(self, theta, context, seed):
            seen.append(int(seed))
            return self.inner.run(theta, context, seed)

    from mp_gym.evaluators import SerialEvaluator

    task = ToyReachTask()
    evaluator = SerialEvaluator(Recorder, theta_size=task.parameter_space().size,
                                context_check=task.check_contexts)
    toy_run(None, None, budget=budget, evaluator=evaluator)
    return seen
