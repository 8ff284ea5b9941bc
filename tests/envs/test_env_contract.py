"""Contract tests for every registered step-based mp_gym environment id.

The ids come from Gymnasium's registry after ``import mp_gym``, so every task registered in
``mp_gym/_registration.py`` is covered without editing this file.
"""

import importlib
import pickle

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import mp_gym  # noqa: F401  (registers the ids)
from mp_gym.envs._base import REWARD_VARIANTS, MPGymEnv


def _entry_class(env_id: str) -> type:
    module, name = gym.registry[env_id].entry_point.split(":")
    return getattr(importlib.import_module(module), name)


ENV_IDS = sorted(
    env_id
    for env_id in gym.registry
    if env_id.startswith("mp_gym/") and issubclass(_entry_class(env_id), MPGymEnv)
)


def _rollout(env: gym.Env, seed: int, n: int):
    rng = np.random.default_rng(seed)
    obs, _ = env.reset(seed=seed)
    env.action_space.seed(seed)
    out = [obs]
    for _ in range(n):
        action = rng.uniform(env.action_space.low, env.action_space.high)
        obs, reward, terminated, truncated, info = env.step(action)
        out.append((obs, reward, terminated, truncated, info))
        if terminated or truncated:
            break
    return out


def test_at_least_panda_reach_is_registered() -> None:
    assert "mp_gym/PandaReach-v0" in ENV_IDS


@pytest.mark.parametrize("env_id", ENV_IDS)
# The observation Box is unbounded by design (velocities, object poses); Gymnasium warns.
@pytest.mark.filterwarnings("ignore:.*observation space m.* value is .*infinity")
def test_check_env(env_id: str) -> None:
    env = gym.make(env_id)
    check_env(env.unwrapped)
    env.close()


@pytest.mark.parametrize("env_id", ENV_IDS)
@pytest.mark.parametrize("variant", REWARD_VARIANTS)
def test_reward_is_exact_sum_of_terms(env_id: str, variant: str) -> None:
    env = gym.make(env_id, reward_variant=variant).unwrapped
    for _, reward, _, truncated, info in _rollout(env, 0, 25)[1:]:
        terms = [v for k, v in info.items() if k.startswith("reward_")]
        assert terms, "info must carry the reward terms"
        assert reward == sum(terms)  # exact: the env sums the same floats in the same order
        assert isinstance(info["is_success"], bool) and isinstance(info["success_any"], bool)
        if variant == "sparse":
            assert reward == (1.0 if truncated and info["is_success"] else 0.0)


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_same_seed_gives_bit_identical_rollouts(env_id: str) -> None:
    a = _rollout(gym.make(env_id).unwrapped, 7, 20)
    b = _rollout(gym.make(env_id).unwrapped, 7, 20)
    np.testing.assert_array_equal(a[0], b[0])
    for x, y in zip(a[1:], b[1:], strict=True):
        np.testing.assert_array_equal(x[0], y[0])
        assert x[1:4] == y[1:4]
        assert x[4].keys() == y[4].keys()
        for key in x[4]:
            np.testing.assert_array_equal(x[4][key], y[4][key])


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_reset_does_not_alias_state(env_id: str) -> None:
    env = gym.make(env_id).unwrapped
    obs0, _ = env.reset(seed=3)
    obs0_copy = obs0.copy()
    env.step(env.action_space.sample())
    obs0[:] = 1e9  # mutating a returned observation must not reach the env
    again, _ = env.reset(seed=3)
    np.testing.assert_array_equal(again, obs0_copy)


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_pickle_round_trip_continues_identically(env_id: str) -> None:
    env = gym.make(env_id).unwrapped
    rng = np.random.default_rng(1)
    env.reset(seed=1)
    for _ in range(5):
        env.step(rng.uniform(env.action_space.low, env.action_space.high))
    clone = pickle.loads(pickle.dumps(env))
    for _ in range(5):
        action = rng.uniform(env.action_space.low, env.action_space.high)
        first, second = env.step(action), clone.step(action)
        np.testing.assert_array_equal(first[0], second[0])
        assert first[1] == second[1]
    fresh = pickle.loads(pickle.dumps(gym.make(env_id).unwrapped))
    with pytest.raises(gym.error.ResetNeeded):
        fresh.step(fresh.action_space.sample())


@pytest.mark.parametrize("env_id", ENV_IDS)
@pytest.mark.parametrize("mode", ["rgb_array", "depth_array"])
def test_headless_render_is_not_blank(env_id: str, mode: str) -> None:
    env = gym.make(env_id, render_mode=mode, width=96, height=72).unwrapped
    env.reset(seed=0)
    image = env.render()
    env.close()
    if mode == "rgb_array":
        assert image.shape == (72, 96, 3) and image.dtype == np.uint8
        assert image.std() > 10  # a scene, not a uniform colour
    else:
        assert image.shape == (72, 96) and np.all(np.isfinite(image))
        assert image.max() > image.min()
    assert env.metadata["render_fps"] == round(1 / env.dt)


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_bad_inputs_raise_clear_errors(env_id: str) -> None:
    env = gym.make(env_id).unwrapped
    with pytest.raises(gym.error.ResetNeeded, match="reset"):
        env.step(env.action_space.sample())
    env.reset(seed=0)
    shape = env.action_space.shape
    with pytest.raises(ValueError, match="finite"):
        env.step(np.full(shape, np.nan))
    with pytest.raises(ValueError, match="finite"):
        env.step(np.full(shape, np.inf))
    with pytest.raises(ValueError, match="shape"):
        env.step(np.zeros(shape[0] + 1))
    with pytest.raises(ValueError, match="real numbers"):
        env.step(["a"] * shape[0])
    _, _, _, _, info = env.step(env.action_space.high * 10)
    assert info["action_clipped"] is True
    _, _, _, _, info = env.step(np.zeros(shape))
    assert info["action_clipped"] is False
    with pytest.raises(ValueError, match="reward_variant"):
        gym.make(env_id, reward_variant="shaped")
    with pytest.raises(ValueError, match="action_mode"):
        gym.make(env_id, action_mode="joint")
    with pytest.raises(ValueError, match="render_mode"):  # never through gym.make: it would
        _entry_class(env_id)(render_mode="human")  # wrap a human renderer (no screen here)
    with pytest.raises(ValueError, match="context"):
        env.reset(options={"context": np.full(len(env.context_low), 1e6)})


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_diverged_simulation_truncates_with_error(env_id: str) -> None:
    env = gym.make(env_id).unwrapped
    env.reset(seed=0)
    env.data.qvel[:] = 1e12  # MuJoCo rejects this state (bad qacc/qvel) and resets the data
    obs, _, terminated, truncated, info = env.step(np.zeros(env.action_space.shape))
    assert truncated and not terminated and "error" in info
    assert np.all(np.isfinite(obs))
    with pytest.raises(gym.error.ResetNeeded):
        env.step(np.zeros(env.action_space.shape))
