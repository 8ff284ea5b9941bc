"""The pipeline functions and their commands: evaluate over held-out contexts, refine."""

import json

import numpy as np
import pytest

from mp_gym.cli import main
from mp_gym.pipeline import evaluate, held_out_contexts, refine

REACH = "mp_gym/PandaReach-v0"


def test_held_out_contexts_are_seeded_and_distinct():
    contexts, seeds = held_out_contexts(REACH, 3)
    again, _ = held_out_contexts(REACH, 3)
    np.testing.assert_array_equal(contexts, again)
    np.testing.assert_array_equal(seeds, [10_000, 10_001, 10_002])
    assert len({tuple(c) for c in contexts}) == 3


def test_imitation_succeeds_on_held_out_reach_contexts():
    report = evaluate(REACH, n_contexts=3)
    assert report.success_rate == 1.0  # the imitated demonstrator reaches every target
    assert report.returns.shape == (3,) and np.all(np.isfinite(report.returns))
    assert json.loads(json.dumps(report.to_json()))["n_contexts"] == 3


def test_evaluate_rejects_a_theta_of_the_wrong_length():
    with pytest.raises(ValueError, match="theta"):
        evaluate(REACH, np.zeros(3), n_contexts=1)


def test_refine_writes_results_and_resumes(tmp_path):
    contexts, _ = held_out_contexts(REACH, 1)
    first = refine(REACH, learn=("goal", "duration"), context=contexts[0], budget=12,
                   target_success=None, output_dir=tmp_path, progress=False)
    assert (tmp_path / "results.json").exists() and (tmp_path / "learning_curve.png").exists()
    assert first.n_episodes <= 12
    resumed = refine(REACH, learn=("goal", "duration"), context=contexts[0], budget=24,
                     target_success=None, output_dir=tmp_path, resume=True, progress=False)
    assert resumed.n_episodes > first.n_episodes
    assert resumed.history[: len(first.history)] == first.history  # continued, not restarted


def test_optimize_and_evaluate_commands(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["optimize", REACH, "--context-seed", "10000", "--learn", "goal", "duration",
                 "--budget", "12", "--output", str(out), "--no-progress"]) == 0
    assert "best success" in capsys.readouterr().out
    evaluation = tmp_path / "evaluation.json"
    assert main(["evaluate", REACH, "--results", str(out / "results.json"), "--learn", "goal",
                 "duration", "--n", "2", "--output", str(evaluation)]) == 0
    report = json.loads(evaluation.read_text())
    assert report["n_contexts"] == 2 and 0.0 <= report["success_rate"] <= 1.0


def test_evaluate_refuses_a_foreign_results_file(tmp_path, capsys):
    bogus = tmp_path / "results.json"
    bogus.write_text(json.dumps({"format": "something else"}))
    assert main(["evaluate", REACH, "--results", str(bogus), "--n", "1",
                 "--output", str(tmp_path / "e.json")]) == 2
    assert "not a results.json of mp-gym optimize" in capsys.readouterr().err


def test_evaluate_on_given_contexts_and_unseen_panel_widths():
    contexts, _ = held_out_contexts("mp_gym/DualPandaPanelRotate-v0", 2,
                                    env_kwargs={"widths": "test"})
    assert set(np.round(contexts[:, 0], 2)) <= {0.35, 0.45}  # the widths never trained on
    report = evaluate("mp_gym/DualPandaPanelRotate-v0", contexts=contexts)
    np.testing.assert_array_equal(report.contexts, contexts)
    np.testing.assert_array_equal(report.seeds, [-1, -1])
    with pytest.raises(ValueError, match="contexts"):
        evaluate(REACH, contexts=np.full((1, 4), 99.0))


def test_contextual_reach_refinement_keeps_success() -> None:
    # measured failure before the task search scales and the success objective: σ0 = 0.2
    # half-widths (±2 cm on the goal for a 1 cm tolerance) and the dense return drove the
    # contextual policy from 100 % to 0 % success in 192 episodes
    result = refine(REACH, mode="contextual", n_contexts=2, budget=200, target_success=None,
                    seed=0, progress=False)
    assert result.n_episodes <= 200
    contexts, _ = held_out_contexts(REACH, 10)
    report = evaluate(REACH, result.mean_theta, mode="contextual", contexts=contexts)
    assert report.success_rate >= 0.9


@pytest.mark.parametrize(("env_id", "cls", "tolerance_m"), [
    ("mp_gym/PandaReach-v0", "CartesianDMP", 2e-3),            # measured 0.6 mm
    ("mp_gym/DualPandaPanelRotate-v0", "DualCartesianDMP", 2e-3),  # measured 0.5 mm
])
def test_fit_imitates_a_shipped_demonstration_and_saves_it(env_id, cls, tolerance_m, tmp_path):
    from mp_gym.pipeline import fit
    from mp_gym.policies import read_json

    path = tmp_path / "fit.json"
    report = fit(env_id, output=path)
    assert type(report.primitive).__name__ == cls
    assert report.max_position_error_m < tolerance_m
    restored = read_json(path)
    np.testing.assert_array_equal(restored.open_loop()[1], report.primitive.open_loop()[1])
    with pytest.raises(ValueError, match="demo_index"):
        fit(env_id, demo_index=10_000)


def test_fit_command(tmp_path, capsys):
    out = tmp_path / "reach.json"
    assert main(["fit", REACH, "--output", str(out)]) == 0
    assert out.exists() and "CartesianDMP fitted" in capsys.readouterr().out
