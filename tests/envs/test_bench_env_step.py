"""Smoke run of benchmarks/bench_env_step.py with its tiny budget."""

import importlib.util
import json
from pathlib import Path

BENCH = Path(__file__).resolve().parents[2] / "benchmarks" / "bench_env_step.py"


def test_quick_benchmark_writes_results(tmp_path) -> None:
    spec = importlib.util.spec_from_file_location("bench_env_step", BENCH)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    out = tmp_path / "bench.json"
    assert module.main(["--quick", "--out", str(out)]) == 0
    rows = {row["env"]: row for row in json.loads(out.read_text())["results"]}
    assert {"mp_gym/PandaReach-v0", "Pusher-v5", "Reacher-v5"} <= rows.keys()
    assert all(row["step_us"] > 0 and row["raw_physics_us"] > 0 for row in rows.values())
