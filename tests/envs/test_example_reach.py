"""Smoke test of examples/reach_with_demonstrator.py with its tiny budget."""

import importlib.util
from pathlib import Path

EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "reach_with_demonstrator.py"


def test_quick_run(tmp_path) -> None:
    spec = importlib.util.spec_from_file_location("reach_with_demonstrator", EXAMPLE)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    result = module.run(quick=True, output_dir=tmp_path)
    assert result["successes"] == result["episodes"] == 1
    assert result["gif"].stat().st_size > 1000
