"""Smoke runs of benchmarks/bench_episodes.py: a broken benchmark fails CI, not a measurement.

The figures of a smoke run mean nothing (one repeat on a shared machine); what is checked is
that every variant runs, the raw-physics replay reproduces the episode's physics (the
benchmark raises otherwise) and the results file is complete.
"""

import importlib.util
import json
import sys
from pathlib import Path

import pytest

BENCH = Path(__file__).resolve().parents[1] / "benchmarks" / "bench_episodes.py"


@pytest.fixture(scope="module")
def bench():
    sys.path.insert(0, str(BENCH.parent))  # the benchmark imports _timing from its folder
    try:
        spec = importlib.util.spec_from_file_location("bench_episodes", BENCH)
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
        yield module
    finally:
        sys.path.remove(str(BENCH.parent))


def test_single_episode_variants_run_and_write_results(bench, tmp_path) -> None:
    out = tmp_path / "episodes.json"
    results = bench.main(["--quick", "--single", "--out", str(out)])
    rates = results["episodes_per_second"]
    assert set(rates) == {"raw_physics", "raw_physics_held", "closed_loop", "batch",
                          "run_targets"}
    assert all(rate > 0 for rate in rates.values())
    saved = json.loads(out.read_text())
    assert saved["ratio_to_raw_physics"]["raw_physics"] == 1.0
    assert saved["physics_steps_per_episode"] > 0 and "load_average" in saved


def test_raw_physics_replay_is_the_episode(bench) -> None:
    """The baseline replays exactly the env's physics: mismatches raise inside."""
    from mp_gym.episodic import EpisodicFactory
    from mp_gym.pipeline import held_out_contexts

    env = EpisodicFactory(bench.ENV_ID).make_env()
    contexts, _ = held_out_contexts(bench.ENV_ID, 1)
    run = bench.raw_physics_episode(env, contexts[0])  # raises unless bit-identical
    run()
    env.close()


@pytest.mark.slow
def test_quick_run_with_batches_and_pools(bench, tmp_path) -> None:
    results = bench.main(["--quick", "--out", str(tmp_path / "all.json")])
    assert {"fast_batch_1thread", "fast_batch_2threads", "pool_1worker",
            "pool_2workers"} <= set(results["episodes_per_second"])
