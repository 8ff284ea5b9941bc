"""Smoke test of examples/condition_contextual_promp.py with its tiny budget."""

import importlib.util
from pathlib import Path

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "condition_contextual_promp.py"


def test_quick_run_generalises_to_unseen_width(tmp_path):
    spec = importlib.util.spec_from_file_location("condition_contextual_promp", EXAMPLE)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    result = module.run(quick=True, output_dir=tmp_path, new_width=0.7)
    # quick budget (8 weights, 2 demos per width): measured 9e-3 m; the width is linear in
    # the context, so the hand distance is recovered to ~2e-3 m
    assert result["max_position_error_m"] < 0.02
    assert result["max_hand_distance_error_m"] < 0.005
    assert (tmp_path / "contextual_promp_positions.png").exists()
    assert (tmp_path / "contextual_promp_poses.png").exists()
