"""``--config run.yaml``: command-line flags == the config file == a rerun of the run folder's
saved ``config.yaml``, bit-identical on a tiny budget; bad files are one clear error."""

import json

import pytest

from mp_gym.cli import main
from mp_gym.specs import RunSpec

REACH = "mp_gym/PandaReach-v0"


def _best_and_history(folder):
    document = json.loads((folder / "results.json").read_text())
    return document["best"], document["history"], document["config"]["task_id"]


def test_optimize_flags_config_and_saved_config_agree(tmp_path):
    flags = ["--learn", "goal", "--budget", "16", "--contexts-per-candidate", "1",
             "--seed", "3", "--episode-duration", "2.5", "--target-success", "2.0"]
    assert main(["optimize", REACH, *flags, "--output", str(tmp_path / "a"),
                 "--no-progress"]) == 0
    saved = RunSpec.read(tmp_path / "a" / "config.yaml")
    assert saved.learn == ("goal",) and saved.seed == 3 and saved.budget == 16
    assert saved.env_kwargs == {"episode_duration": 2.5} and saved.target_success == 2.0
    # a hand-written config file with the same fields
    (tmp_path / "run.yaml").write_text(
        "env_id: mp_gym/PandaReach-v0\nlearn: [goal]\nbudget: 16\ncontexts_per_candidate: 1\n"
        "seed: 3\nenv_kwargs: {episode_duration: 2.5}\ntarget_success: 2.0\n")
    assert main(["optimize", "--config", str(tmp_path / "run.yaml"), "--output",
                 str(tmp_path / "b"), "--no-progress"]) == 0
    assert main(["optimize", "--config", str(tmp_path / "a" / "config.yaml"), "--output",
                 str(tmp_path / "c"), "--no-progress"]) == 0
    a, b, c = (_best_and_history(tmp_path / x) for x in "abc")
    assert a == b == c  # bit-identical θ, returns and history
    assert RunSpec.read(tmp_path / "c" / "config.yaml") == saved
    # a flag overrides the file's field
    assert main(["optimize", "--config", str(tmp_path / "run.yaml"), "--seed", "4",
                 "--output", str(tmp_path / "d"), "--no-progress"]) == 0
    assert RunSpec.read(tmp_path / "d" / "config.yaml") == saved.replace(seed=4)


@pytest.mark.parametrize(("text", "message"), [
    ("env_id: mp_gym/PandaReach-v0\nsigma: 0.1\n", r"unknown key\(s\) \['sigma'\]"),
    ("env_id: mp_gym/PandaReach-v0\nbudget: many\n", "`budget` must be an integer; got str"),
    ("env_id: mp_gym/PandaReach-v0\nmethod: rl\nbudget: 8\n", "method 'rl'"),
    ("- a\n- b\n", "must be a mapping"),
])
def test_optimize_rejects_a_bad_config_naming_the_key(tmp_path, capsys, text, message):
    (tmp_path / "run.yaml").write_text(text)
    assert main(["optimize", "--config", str(tmp_path / "run.yaml"), "--output",
                 str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and pytest.importorskip("re").search(message, err), err
    assert not (tmp_path / "out").exists()


def test_a_flag_error_names_the_flag(tmp_path, capsys):
    assert main(["optimize", REACH, "--budget", "0", "--output", str(tmp_path)]) == 2
    assert "--budget" in capsys.readouterr().err


def test_evaluate_honours_the_run_spec_of_the_results(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["optimize", REACH, "--learn", "goal", "--budget", "9",
                 "--contexts-per-candidate", "1", "--episode-duration", "2.5",
                 "--output", str(out), "--no-progress"]) == 0
    evaluation = tmp_path / "evaluation.json"
    # no --learn, --episode-duration: the results' run spec supplies them
    assert main(["evaluate", REACH, "--results", str(out / "results.json"), "--n", "2",
                 "--output", str(evaluation)]) == 0
    report = json.loads(evaluation.read_text())
    assert report["mode"] == "contextual" and report["held_out"] is True
    assert report["env_kwargs"] == {"episode_duration": 2.5}
    capsys.readouterr()
    assert main(["evaluate", "mp_gym/PandaBoxPush-v0", "--results", str(out / "results.json"),
                 "--n", "1", "--output", str(evaluation)]) == 2
    err = capsys.readouterr().err
    assert "task mismatch" in err and REACH in err and "PandaBoxPush" in err


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("tiny") / "run"
    assert main(["optimize", REACH, "--learn", "goal", "--budget", "9",
                 "--contexts-per-candidate", "1", "--output", str(out), "--no-progress"]) == 0
    return out


@pytest.mark.parametrize(("change", "message"), [
    (lambda d: d["config"].update(task_id=17), "must be a string; got int"),
    (lambda d: d["config"].update(task_id="mp_gym/PandaReach-v0|CartesianDMP"), "not a run spec"),
    (lambda d: d["best"].update(theta=["0.1"] * 6), "finite real numbers"),
    (lambda d: d["best"].update(theta=None), "finite real numbers"),
    (lambda d: d["best"].update(theta=[True] * 6), "finite real numbers"),
])
def test_malformed_results_are_one_clear_error(tiny_run, tmp_path, capsys, change, message):
    out = tmp_path / "run"
    out.mkdir()
    document = json.loads((tiny_run / "results.json").read_text())
    change(document)
    (out / "results.json").write_text(json.dumps(document))
    capsys.readouterr()
    for command in (["evaluate", REACH, "--n", "1", "--output", str(tmp_path / "e.json")],
                    ["render", REACH, "--output", str(tmp_path / "v.gif")]):
        assert main([*command, "--results", str(out / "results.json")]) == 2
        err = capsys.readouterr().err
        assert message in err and err.count("\n") == 1, err


@pytest.mark.slow
def test_train_rl_flags_config_and_saved_config_agree(tmp_path):
    pytest.importorskip("stable_baselines3")
    import torch

    def weights(folder):
        from mp_gym.rl import load_rl_model

        model, _ = load_rl_model(folder)
        return [p.detach().clone() for p in model.policy.parameters()]

    common = ["--eval-contexts", "2", "--eval-every", "32", "--no-progress"]
    assert main(["train-rl", REACH, "--budget", "32", "--seed", "2", "--episode-duration",
                 "2.5", "--output", str(tmp_path / "a"), *common]) == 0
    saved = RunSpec.read(tmp_path / "a" / "config.yaml")
    assert (saved.method, saved.algo, saved.rl_mode, saved.budget, saved.seed) == (
        "rl", "ppo", "episodic", 32, 2)
    (tmp_path / "run.yaml").write_text(
        "env_id: mp_gym/PandaReach-v0\nmethod: rl\nbudget: 32\nseed: 2\n"
        "env_kwargs: {episode_duration: 2.5}\n")
    assert main(["train-rl", "--config", str(tmp_path / "run.yaml"), "--output",
                 str(tmp_path / "b"), *common]) == 0
    assert main(["train-rl", "--config", str(tmp_path / "a" / "config.yaml"), "--output",
                 str(tmp_path / "c"), *common]) == 0
    histories = []
    for x in "abc":
        document = json.loads((tmp_path / x / "results.json").read_text())
        histories.append([{k: v for k, v in row.items() if "time" not in k and k != "fps"}
                          for row in document["history"]])
    assert histories[0] == histories[1] == histories[2]
    a, b, c = (weights(tmp_path / x) for x in "abc")
    assert all(torch.equal(p, q) and torch.equal(p, r) for p, q, r in zip(a, b, c, strict=True))
    assert RunSpec.read(tmp_path / "c" / "config.yaml") == saved


def test_one_default_mode_and_the_oracle_is_never_held_out(tmp_path, capsys):
    from mp_gym._demo_run import _MODE
    from mp_gym.cli import build_parser
    from mp_gym.commands.optimize import run_spec

    args = build_parser().parse_args(["optimize", REACH, "--context-seed", "3"])
    assert run_spec(args).mode == "contextual" == _MODE
    evaluation = tmp_path / "e.json"
    assert main(["evaluate", REACH, "--learn", "goal", "--n", "1", "--output",
                 str(evaluation)]) == 0
    assert json.loads(evaluation.read_text())["mode"] == "contextual"
    assert main(["evaluate", REACH, "--mode", "oracle", "--learn", "goal", "--n", "1",
                 "--output", str(evaluation)]) == 0
    report = json.loads(evaluation.read_text())
    assert report["mode"] == "oracle" and report["held_out"] is False
    assert "not held out" in capsys.readouterr().out
    with pytest.raises(SystemExit):
        main(["evaluate", REACH, "--mode", "per_context"])
    assert "renamed 'oracle'" in capsys.readouterr().err
