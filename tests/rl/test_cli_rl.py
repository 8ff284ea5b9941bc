"""``mp-gym train-rl`` and the ``--model`` options of ``mp-gym evaluate`` and ``mp-gym render``."""

import json
import shutil
import sys

import pytest

pytest.importorskip("stable_baselines3")

from mp_gym.cli import main

REACH = "mp_gym/PandaReach-v0"
FAST_RENDER = ["--size", "64", "48", "--every", "10"]


def _frames(path):
    import imageio.v2 as imageio

    return list(imageio.get_reader(path))


@pytest.fixture(scope="module")
def episodic_run(tmp_path_factory):
    """A tiny episodic PPO run (one PPO rollout of 32 episodes)."""
    out = tmp_path_factory.mktemp("episodic") / "run"
    assert main(["train-rl", REACH, "--budget", "32", "--eval-contexts", "2", "--eval-every",
                 "16", "--output", str(out), "--no-progress"]) == 0
    return out


def test_train_rl_episodic_writes_results_and_model(episodic_run, capsys):
    results = json.loads((episodic_run / "results.json").read_text())
    assert results["format"] == "mp_gym.rl.results" and results["status"] == "finished"
    assert results["config"]["algo"] == "ppo"  # the default for --mode episodic
    history = results["history"]
    assert history[0]["timesteps"] == 0 and history[0]["success_rate"] == 1.0  # the imitation
    assert history[-1]["timesteps"] >= 32
    for name in ("model.zip", "learning_curve.png"):
        assert (episodic_run / name).stat().st_size > 1000, name
    assert json.loads((episodic_run / "model.json").read_text())["format"] == "mp_gym.rl.model"


def test_evaluate_and_render_an_episodic_model(episodic_run, tmp_path, capsys):
    evaluation = tmp_path / "evaluation.json"
    assert main(["evaluate", REACH, "--model", str(episodic_run), "--n", "3",
                 "--output", str(evaluation)]) == 0
    assert "success" in capsys.readouterr().out
    report = json.loads(evaluation.read_text())
    assert report["n_contexts"] == 3 and len(report["successes"]) == 3
    assert 0.0 <= report["success_rate"] <= 1.0
    assert report["config"]["mode"] == "episodic"
    video = tmp_path / "policy.gif"
    assert main(["render", REACH, "--model", str(episodic_run / "model.zip"), "--output",
                 str(video), *FAST_RENDER]) == 0
    assert str(video) in capsys.readouterr().out
    frames = _frames(video)
    assert len(frames) >= 10  # 150 control steps, every 10th kept
    assert frames[0].shape[:2] == (48, 64)
    assert max(float(f.std()) for f in frames) > 10.0  # not a blank image


def test_resume_continues_the_run(episodic_run, tmp_path, capsys):
    out = tmp_path / "run"
    shutil.copytree(episodic_run, out)
    first = json.loads((out / "results.json").read_text())["history"]
    assert main(["train-rl", REACH, "--budget", "96", "--eval-contexts", "2", "--eval-every",
                 "16", "--output", str(out), "--resume", "--no-progress"]) == 0
    history = json.loads((out / "results.json").read_text())["history"]
    assert history[:len(first)] == first  # continued, not restarted
    assert history[-1]["timesteps"] > first[-1]["timesteps"]
    assert json.loads((out / "model.json").read_text())["timesteps"] >= 96


def test_residual_sac_train_evaluate_render(tmp_path, capsys):
    out = tmp_path / "residual"
    assert main(["train-rl", REACH, "--mode", "residual", "--budget", "400", "--eval-contexts",
                 "2", "--eval-every", "200", "--output", str(out), "--no-progress"]) == 0
    assert "residual SAC" in capsys.readouterr().out  # SAC is the default for residual
    history = json.loads((out / "results.json").read_text())["history"]
    assert history[-1]["timesteps"] == 400  # SAC stops at the budget exactly
    evaluation = tmp_path / "evaluation.json"
    assert main(["evaluate", REACH, "--model", str(out / "model.json"), "--n", "3",
                 "--output", str(evaluation)]) == 0
    assert 0.0 <= json.loads(evaluation.read_text())["success_rate"] <= 1.0
    video = tmp_path / "residual.gif"
    assert main(["render", REACH, "--model", str(out), "--output", str(video),
                 *FAST_RENDER]) == 0
    assert len(_frames(video)) >= 10


def test_help_documents_budget_units_and_examples(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["train-rl", "--help"])
    assert exc.value.code == 0
    out = " ".join(capsys.readouterr().out.split())  # help text wraps at the terminal width
    assert "examples:" in out and "episodes in episodic mode" in out
    assert "ppo for --mode episodic, sac for --mode residual" in out


def test_bad_budget_and_algo_are_clear_errors(tmp_path, capsys):
    assert main(["train-rl", REACH, "--budget", "0", "--output", str(tmp_path)]) == 2
    assert "--budget" in capsys.readouterr().err
    with pytest.raises(SystemExit) as exc:
        main(["train-rl", REACH, "--algo", "dqn", "--budget", "8", "--output", str(tmp_path)])
    assert exc.value.code == 2
    assert "invalid choice: 'dqn'" in capsys.readouterr().err
    assert not any(tmp_path.iterdir())  # nothing written


def test_missing_rl_extra_is_a_clear_error(tmp_path, monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "stable_baselines3", None)  # import fails
    assert main(["train-rl", REACH, "--budget", "8", "--output", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("mp-gym train-rl: error: ") and "pip install" in err


@pytest.mark.parametrize("command", ["evaluate", "render"])
def test_model_must_exist_and_be_a_model(episodic_run, tmp_path, capsys, command):
    extra = ["--output", str(tmp_path / ("e.json" if command == "evaluate" else "v.gif"))]
    assert main([command, REACH, "--model", str(tmp_path / "nope.zip"), *extra]) == 2
    assert "does not exist" in capsys.readouterr().err
    assert main([command, REACH, "--model", str(episodic_run / "results.json"), *extra]) == 2
    assert "is not an mp_gym RL model" in capsys.readouterr().err
    assert main([command, "mp_gym/PandaBoxPush-v0", "--model", str(episodic_run), *extra]) == 2
    assert f"belongs to task {REACH!r}" in capsys.readouterr().err
    assert not (tmp_path / "e.json").exists() and not (tmp_path / "v.gif").exists()


def test_evaluate_model_refuses_task_options(episodic_run, tmp_path, capsys):
    assert main(["evaluate", REACH, "--model", str(episodic_run), "--primitive", "ProMP",
                 "--output", str(tmp_path / "e.json")]) == 2
    assert "--primitive" in capsys.readouterr().err
