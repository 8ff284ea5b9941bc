"""train_rl: imitation start, seeded reproducibility, resume, saved models, bad input."""

import json

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

from mp_gym import PersistenceError
from mp_gym.rl import evaluate_rl, load_rl_model, train_rl

REACH = "mp_gym/PandaReach-v0"
# tiny PPO rollouts so a run of a few dozen episodes updates the policy more than once
TINY_PPO = {"n_steps": 16, "batch_size": 8, "n_epochs": 2}


def _curve(history):
    return [{k: v for k, v in row.items() if k != "wall_time_s"} for row in history]


def _params(model):
    return {k: v.detach().numpy().copy() for k, v in model.policy.state_dict().items()}


@pytest.fixture(scope="module")
def ppo_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("ppo")
    result = train_rl(REACH, algo="ppo", mode="episodic", budget=48, seed=3, eval_every=16,
                      n_eval_contexts=4, algo_kwargs=TINY_PPO, output_dir=out)
    return out, result


def test_first_row_is_the_imitation_start(ppo_run):
    from mp_gym.pipeline import evaluate

    _, result = ppo_run
    start = result.history[0]
    assert start["timesteps"] == 0 and start["episodes"] == 0
    # the zeroed last layer makes the initial deterministic θ exactly 0: the same held-out
    # success and returns as the imitation's evaluation on the same seeds
    imitation = evaluate(REACH, None, mode="contextual", n_contexts=4)
    assert start["success_rate"] == imitation.success_rate
    assert start["mean_task_return"] == pytest.approx(imitation.mean_return, rel=1e-12)


def test_history_files_and_model_are_written(ppo_run):
    out, result = ppo_run
    timesteps = [row["timesteps"] for row in result.history]
    assert timesteps == [0, 16, 32, 48]
    assert result.timesteps == 48 and result.episodes == 48  # one step = one episode
    document = json.loads((out / "results.json").read_text())
    assert document["format"] == "mp_gym.rl.results" and document["status"] == "finished"
    assert _curve(document["history"]) == _curve(result.history)
    assert (out / "learning_curve.png").stat().st_size > 1000
    assert result.model_path == out / "model.zip"
    sidecar = json.loads((out / "model.json").read_text())
    assert sidecar["format"] == "mp_gym.rl.model" and sidecar["timesteps"] == 48
    assert sidecar["config"]["algo"] == "ppo" and sidecar["config"]["seed"] == 3


def test_saved_model_round_trips(ppo_run):
    out, result = ppo_run
    for path in (out / "model.zip", out / "model.json", out):
        model, config = load_rl_model(path)
        assert config == result.config
        for name, value in _params(result.model).items():
            np.testing.assert_array_equal(_params(model)[name], value)
    obs = np.random.default_rng(0).uniform(-1, 1, (5, *model.observation_space.shape))
    np.testing.assert_array_equal(model.predict(obs, deterministic=True)[0],
                                  result.model.predict(obs, deterministic=True)[0])
    # evaluating the saved model reproduces the run's last evaluation (same seeds)
    scores = evaluate_rl(out, n_contexts=4)
    assert scores["success_rate"] == result.history[-1]["success_rate"]
    assert scores["mean_return"] == pytest.approx(result.history[-1]["mean_return"], rel=1e-12)


def test_seeded_runs_repeat_exactly(ppo_run, tmp_path):
    _, first = ppo_run
    again = train_rl(REACH, algo="ppo", mode="episodic", budget=48, seed=3, eval_every=16,
                     n_eval_contexts=4, algo_kwargs=TINY_PPO)
    assert _curve(again.history) == _curve(first.history)
    for name, value in _params(first.model).items():
        np.testing.assert_array_equal(_params(again.model)[name], value)
    other = train_rl(REACH, algo="ppo", mode="episodic", budget=16, seed=4, eval_every=16,
                     n_eval_contexts=4, algo_kwargs=TINY_PPO)
    assert any(not np.array_equal(_params(other.model)[n], v)
               for n, v in _params(first.model).items())


def test_resume_after_interruption_continues_the_learning_curve(tmp_path, monkeypatch):
    from mp_gym._rl._evaluate import PolicyEvaluator

    calls = {"n": 0}
    original = PolicyEvaluator.__call__

    def interrupted(self, model):
        calls["n"] += 1
        if calls["n"] == 3:  # at step 32, after the rows of steps 0 and 16
            raise KeyboardInterrupt
        return original(self, model)

    kwargs = {"algo": "ppo", "mode": "episodic", "budget": 48, "seed": 5, "eval_every": 16,
              "n_eval_contexts": 3, "algo_kwargs": TINY_PPO, "output_dir": tmp_path}
    monkeypatch.setattr(PolicyEvaluator, "__call__", interrupted)
    with pytest.raises(KeyboardInterrupt):
        train_rl(REACH, **kwargs)
    monkeypatch.setattr(PolicyEvaluator, "__call__", original)
    # the interruption wrote a checkpoint of the 32 steps done, its history up to step 16
    state = json.loads((tmp_path / "checkpoint" / "checkpoint.json").read_text())
    assert state["timesteps"] == 32
    assert [row["timesteps"] for row in state["history"]] == [0, 16]
    resumed = train_rl(REACH, resume=True, **kwargs)
    steps = [row["timesteps"] for row in resumed.history]
    assert steps[:2] == [0, 16] and steps[-1] == 48
    assert steps == sorted(set(steps))
    assert _curve(resumed.history[:2]) == _curve(state["history"])
    assert resumed.timesteps == 48 and resumed.episodes == 48


def test_an_existing_run_is_never_replaced_by_mistake(ppo_run, tmp_path):
    out, _ = ppo_run
    before = (out / "results.json").read_bytes()
    with pytest.raises(ValueError, match="already holds a training run"):
        train_rl(REACH, budget=16, output_dir=out, n_eval_contexts=2, algo_kwargs=TINY_PPO)
    assert (out / "results.json").read_bytes() == before
    fresh = tmp_path / "copy"
    import shutil

    shutil.copytree(out, fresh)
    again = train_rl(REACH, budget=16, output_dir=fresh, overwrite=True, n_eval_contexts=2,
                     algo_kwargs=TINY_PPO)
    assert json.loads((fresh / "results.json").read_text())["history"][-1]["timesteps"] == \
        again.timesteps


def test_resume_refuses_another_run_or_a_missing_checkpoint(ppo_run, tmp_path):
    out, _ = ppo_run
    with pytest.raises(PersistenceError, match="belongs to run"):
        train_rl(REACH, algo="ppo", mode="episodic", budget=64, seed=99, n_eval_contexts=2,
                 algo_kwargs=TINY_PPO, output_dir=out, resume=True)
    with pytest.raises(PersistenceError, match="does not exist"):
        train_rl(REACH, budget=16, output_dir=tmp_path, resume=True, n_eval_contexts=2)


def test_residual_sac_starts_from_the_primitive_and_resumes(tmp_path):
    from mp_gym.pipeline import evaluate

    kwargs = {"algo": "sac", "mode": "residual", "seed": 0, "eval_every": 150,
              "n_eval_contexts": 2, "output_dir": tmp_path,
              "algo_kwargs": {"learning_starts": 50, "batch_size": 32}}
    first = train_rl(REACH, budget=150, **kwargs)
    imitation = evaluate(REACH, None, mode="contextual", n_contexts=2)
    assert first.history[0]["success_rate"] == imitation.success_rate
    # objective "success" adds the terminal objective; the task return is the imitation's
    assert first.history[0]["mean_task_return"] == pytest.approx(imitation.mean_return,
                                                                 rel=1e-9)
    resumed = train_rl(REACH, budget=300, resume=True, **kwargs)
    assert [row["timesteps"] for row in resumed.history] == [0, 150, 300]
    assert resumed.model.replay_buffer.size() == 300  # the buffer came back with the model
    model, config = load_rl_model(tmp_path)
    assert config.mode == "residual" and model.num_timesteps == 300


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"algo": "dqn"}, "algo"),
    ({"mode": "offline"}, "mode"),
    ({"budget": 0}, "budget"),
    ({"residual_position": -0.01}, "residual_position"),
    ({"residual_rotation": float("inf")}, "residual_rotation"),
    ({"context_mode": "global"}, "context_mode"),
    ({"n_eval_contexts": 0}, "n_eval_contexts"),
    ({"resume": True}, "output_dir"),
    ({"seed": -1}, "seed"),
])
def test_bad_options_raise_before_training(kwargs, match):
    with pytest.raises(ValueError, match=match):
        train_rl(REACH, **{"budget": 8, **kwargs})


def test_unknown_task_raises():
    with pytest.raises(ValueError, match="env_id"):
        train_rl("mp_gym/NoSuchTask-v0", budget=8)


def test_loading_foreign_or_damaged_files_raises(ppo_run, tmp_path):
    out, _ = ppo_run
    with pytest.raises(PersistenceError, match="does not exist"):
        load_rl_model(tmp_path / "missing.zip")
    (tmp_path / "other.json").write_text(json.dumps({"format": "mp_gym.optimize.results"}))
    with pytest.raises(PersistenceError, match="not an mp_gym RL model"):
        load_rl_model(tmp_path / "other.json")
    (tmp_path / "broken.json").write_text("{not json")
    with pytest.raises(PersistenceError, match="not readable JSON"):
        load_rl_model(tmp_path / "broken.json")
    sidecar = json.loads((out / "model.json").read_text())
    (tmp_path / "model.json").write_text(json.dumps(sidecar))
    (tmp_path / "model.zip").write_bytes(b"PK\x03\x04 truncated")
    with pytest.raises(PersistenceError, match="not a readable PPO model"):
        load_rl_model(tmp_path / "model.zip")
    sidecar["format_version"] = 99
    (tmp_path / "model.json").write_text(json.dumps(sidecar))
    with pytest.raises(PersistenceError, match="format version"):
        load_rl_model(tmp_path)


def test_module_example_runs():
    import doctest

    import mp_gym.rl

    assert doctest.testmod(mp_gym.rl, verbose=False).failed == 0


def test_sac_actor_waits_for_the_critic_burn_in():
    kwargs = {"algo": "sac", "mode": "residual", "budget": 120, "eval_every": 120,
              "n_eval_contexts": 1}
    frozen = train_rl(REACH, algo_kwargs={"actor_burn_in": 1000, "batch_size": 32}, **kwargs)
    actor = frozen.model.actor
    # the zeroed mean layer is still zero: 120 steps of critic updates left the actor alone
    assert not actor.mu.weight.detach().any() and not actor.mu.bias.detach().any()
    # ... while the critic learnt (the Polyak-averaged target starts equal and now lags)
    critic, target = frozen.model.critic.state_dict(), frozen.model.critic_target.state_dict()
    assert not np.array_equal(critic["qf0.0.weight"].numpy(), target["qf0.0.weight"].numpy())
    moving = train_rl(REACH, algo_kwargs={"actor_burn_in": 0, "batch_size": 32}, **kwargs)
    assert moving.model.actor.mu.weight.detach().abs().sum() > 0


def test_seeded_residual_sac_runs_repeat_exactly():
    kwargs = {"algo": "sac", "mode": "residual", "budget": 150, "seed": 2, "eval_every": 75,
              "n_eval_contexts": 1, "algo_kwargs": {"actor_burn_in": 50, "batch_size": 32}}
    first, again = train_rl(REACH, **kwargs), train_rl(REACH, **kwargs)
    assert _curve(first.history) == _curve(again.history)
    for name, value in _params(first.model).items():
        np.testing.assert_array_equal(_params(again.model)[name], value)
    # the actor did learn after its burn-in, so the equality is not that of two frozen actors
    assert first.model.actor.mu.weight.detach().abs().sum() > 0
