"""Task specs and run specs: one record per task, a frozen run spec that round trips."""

import json

import pytest

from mp_gym.specs import TASKS, RunSpec, task_spec


def test_task_specs_name_their_ids_and_files():
    from mp_gym.assets import asset_path

    for name, spec in TASKS.items():
        assert spec.name == name and spec.env_id == f"mp_gym/{name}-v0"
        assert task_spec(spec.env_id) is task_spec(name) is spec
        assert task_spec(spec.episodic_id(spec.default_primitive)) is spec
        assert asset_path("demos", spec.demo_file).is_file()
        with pytest.raises(TypeError):
            spec.search_scales["weights"] = 1.0  # frozen
    with pytest.raises(ValueError, match="known task"):
        task_spec("mp_gym/NoSuchTask-v0")


def test_run_spec_resolves_defaults_and_round_trips():
    spec = RunSpec("PandaReach", budget=64, env_kwargs={"episode_duration": 2.0})
    assert spec.env_id == "mp_gym/PandaReach-v0" and spec.primitive == "CartesianDMP"
    assert spec.mode == "contextual" and spec.method == "cmaes"
    assert RunSpec.from_json(spec.to_json()) == spec
    assert RunSpec.from_yaml(spec.to_yaml()) == spec
    assert RunSpec.from_json(json.loads(json.dumps(spec.to_json()))) == spec
    assert spec.replace(budget=128).run_id == spec.run_id  # a resumed run may grow
    assert spec.replace(seed=1).run_id != spec.run_id
    rl = RunSpec("mp_gym/PandaReach-v0", method="rl", rl_mode="residual", budget=100)
    assert rl.algo == "sac" and "sigma0" not in rl.to_json()
    assert RunSpec.from_yaml(rl.to_yaml()) == rl


@pytest.mark.parametrize(("document", "message"), [
    ({"env_id": "mp_gym/PandaReach-v0", "sigma": 0.2}, r"unknown key\(s\) \['sigma'\]"),
    ({"env_id": "mp_gym/PandaReach-v0", "seed": 1.5}, "`seed` must be an integer; got float"),
    ({"env_id": "mp_gym/PandaReach-v0", "seed": True}, "`seed` must be an integer; got bool"),
    ({"env_id": "mp_gym/PandaReach-v0", "budget": "300"}, "`budget` must be an integer"),
    ({"env_id": "mp_gym/PandaReach-v0", "learn": "goal"}, "`learn` must be a list"),
    ({"env_id": "mp_gym/PandaReach-v0", "env_kwargs": [1]}, "`env_kwargs` must be a mapping"),
    ({"env_id": 3}, "`env_id` must be a task id string; got int"),
    ({"env_id": "mp_gym/PandaReach-v0", "mode": "per_context"}, "renamed 'oracle'"),
    ({"env_id": "mp_gym/PandaReach-v0", "primitive": "DualProDMP"}, "`primitive` must be one of"),
    ({"env_id": "mp_gym/PandaReach-v0", "method": "rl"}, "`budget` is required"),
    ({"env_id": "mp_gym/PandaReach-v0", "sigma0": 0.1, "method": "rl", "budget": 5},
     r"\['sigma0'\] do not apply to method 'rl'"),
    ({"env_id": "mp_gym/PandaReach-v0", "sigma0": -1.0}, "`sigma0` must be a finite number"),
    ({"primitive": "ProMP"}, "`env_id` is required"),
    ([1, 2], "must be a mapping"),
])
def test_run_spec_rejects_bad_documents_naming_the_key(document, message):
    with pytest.raises(ValueError, match=message):
        RunSpec.from_json(document)


def test_run_spec_files(tmp_path):
    spec = RunSpec("mp_gym/DualPandaPanelRotate-v0", learn=("goal",), budget=20)
    spec.write(tmp_path / "config.yaml")
    assert RunSpec.read(tmp_path / "config.yaml") == spec
    (tmp_path / "run.json").write_text(json.dumps(spec.to_json()))
    assert RunSpec.read(tmp_path / "run.json") == spec
    (tmp_path / "bad.yaml").write_text("env_id: [unclosed\n")
    with pytest.raises(ValueError, match="not valid YAML"):
        RunSpec.read(tmp_path / "bad.yaml")
    with pytest.raises(ValueError, match="cannot read"):
        RunSpec.read(tmp_path / "missing.yaml")
    with pytest.raises(ValueError, match="not a run spec"):
        RunSpec.from_run_id("mp_gym/PandaReach-v0|CartesianDMP|per_context|goal|success")
