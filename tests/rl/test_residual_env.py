"""ResidualMPEnv: the step-based residual env around a movement primitive."""

import warnings

import gymnasium as gym
import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

from stable_baselines3.common.env_checker import check_env

from mp_gym._episodic._env import EpisodicMPEnv
from mp_gym._episodic._search import success_objective
from mp_gym._rl._residual import ResidualMPEnv

_SB3_FLOAT64 = "Your action space has dtype float64"
"""The one check_env warning we accept: the action Box is float64 like the inner env's."""


@pytest.fixture(scope="module")
def reach():
    env = ResidualMPEnv("PandaReach")
    yield env
    env.close()


def _episode(env, action, seed=None, context=None):
    """Run a whole episode with a constant action; (return, last info, last obs, rewards)."""
    options = None if context is None else {"context": context}
    env.reset(seed=seed, options=options)
    total, rewards = 0.0, []
    for _ in range(env.episode_steps):
        obs, reward, terminated, truncated, info = env.step(action)
        total += reward  # the sum run_closed_loop forms, in the same order
        rewards.append(reward)
        if terminated or truncated:
            break
    return total, info, obs, rewards


@pytest.mark.parametrize("task", ["PandaReach", "DualPandaPanelRotate"])
def test_check_env(task):
    env = ResidualMPEnv(task)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env)
    other = [str(w.message) for w in caught if _SB3_FLOAT64 not in str(w.message)]
    assert other == []
    assert env.action_space.shape == (6 * env.n_arms,)
    layout = env.observation_layout
    assert layout["phase"].start == env.env.observation_space.shape[0]
    assert layout[f"{env.env._arm_names()[-1]}base_rotvec"].stop == env.observation_space.shape[0]
    env.close()


@pytest.mark.parametrize(("task", "mode", "seed"), [
    ("PandaReach", "contextual", 11),
    ("PandaReach", "oracle", 12),
    ("DualPandaPanelRotate", "contextual", 13),
])
def test_zero_residual_reproduces_primitive(task, mode, seed):
    env = ResidualMPEnv(task, mode=mode)
    _, info0 = env.reset(seed=seed)
    context = info0["context"]
    total, info, _, _ = _episode(env, np.zeros(6 * env.n_arms), seed=seed)
    episodic = EpisodicMPEnv(task, mode=mode, execution="closed_loop")
    expected, expected_info = episodic.run_episode(np.zeros(episodic.theta_size), context)
    # the very same actions reach the same env and the rewards add up in the same order:
    # equal bit for bit (the brief's 1e-12 would also allow a reordered sum)
    assert total == expected
    assert info["is_success"] == expected_info["is_success"]
    for name in episodic.success_tolerances:
        assert info[name] == expected_info[name]
    assert not info["residual_clipped"]
    env.close()
    episodic.close()


def test_observation_layout_tracks_base_setpoints(reach):
    obs, _ = reach.reset(seed=5)
    base = reach.base_actions
    layout = reach.observation_layout
    assert obs[layout["phase"]][0] == 0.0
    np.testing.assert_array_equal(obs[layout["base_pos"]], base[0, :3])
    np.testing.assert_array_equal(obs[layout["base_rotvec"]], base[0, 3:6])
    obs, *_ = reach.step(np.zeros(6))
    assert obs[layout["phase"]][0] == 1 / reach.episode_steps
    np.testing.assert_array_equal(obs[layout["base_pos"]], base[1, :3])
    np.testing.assert_array_equal(obs[: reach.env.observation_space.shape[0]], reach.env._obs)
    base[:] = 0.0  # a copy: the env's base actions are untouched
    assert np.any(reach.base_actions != 0.0)


def test_constant_x_residual_moves_final_tcp(reach):
    context = reach.episodic.reset(seed=21)[0]
    _, _, obs0, _ = _episode(reach, np.zeros(6), context=context)
    push = np.zeros(6)
    push[0] = 1.0
    _, _, obs1, _ = _episode(reach, push, context=context)
    tcp = reach.observation_layout["tcp_pos"]
    shift = obs1[tcp] - obs0[tcp]
    # the controller tracks the set-point to about 0.2 mm; 2 mm leaves room for the dynamics
    np.testing.assert_allclose(shift, [reach.residual_position, 0.0, 0.0], atol=2e-3)


def test_rotation_residual_is_world_frame(reach):
    reach.reset(seed=4)
    base = reach.base_actions[0]
    residual = np.array([0.0, 0.0, 0.0, 0.0, 0.0, 1.0])
    action = reach._apply_residual(base, residual)
    from scipy.spatial.transform import Rotation

    expected = (Rotation.from_rotvec([0.0, 0.0, reach.residual_rotation])
                * Rotation.from_rotvec(base[3:6]))
    # quaternion round trip: round-off only
    np.testing.assert_allclose((Rotation.from_rotvec(action[3:6]) * expected.inv()).magnitude(),
                               0.0, atol=1e-9)
    np.testing.assert_array_equal(action[:3], base[:3])
    assert action[6] == base[6]  # the gripper stays the primitive's


def test_same_seed_same_context_as_episodic():
    env = ResidualMPEnv("PandaReach")
    episodic = EpisodicMPEnv("PandaReach", mode="contextual", execution="closed_loop")
    for seed in (0, 1, 99):
        _, info = env.reset(seed=seed)
        context, _ = episodic.reset(seed=seed)
        np.testing.assert_array_equal(info["context"], context)
        np.testing.assert_array_equal(env.context, context)
    fixed = context.copy()
    _, info = env.reset(options={"context": fixed})
    np.testing.assert_array_equal(info["context"], fixed)
    env.close()
    episodic.close()


def test_bad_actions(reach):
    reach.reset(seed=2)
    with pytest.raises(ValueError, match=r"`action` must have shape \(6,\).*got \(7,\)"):
        reach.step(np.zeros(7))
    with pytest.raises(ValueError, match="finite"):
        reach.step(np.array([np.nan, 0, 0, 0, 0, 0]))
    _, _, _, _, info = reach.step(np.zeros(6))
    assert not info["residual_clipped"]
    _, _, _, _, info = reach.step(np.array([2.0, 0, 0, 0, 0, 0]))
    assert info["residual_clipped"]


def test_clipped_action_equals_bound(reach):
    context = reach.episodic.reset(seed=8)[0]
    big = np.array([2.0, -3.0, 0.0, 0.0, 5.0, 0.0])
    r_big = _episode(reach, big, context=context)[0]
    r_one = _episode(reach, np.clip(big, -1, 1), context=context)[0]
    assert r_big == r_one


def test_step_after_episode_end_raises(reach):
    reach.reset(seed=1)
    for _ in range(reach.episode_steps):
        reach.step(np.zeros(6))
    with pytest.raises(gym.error.ResetNeeded, match="reset"):
        reach.step(np.zeros(6))
    fresh = ResidualMPEnv("PandaReach")
    with pytest.raises(gym.error.ResetNeeded, match="before step"):
        fresh.step(np.zeros(6))
    fresh.close()


@pytest.mark.parametrize(("kwargs", "message"), [
    ({"residual_position": 0.0}, r"`residual_position` must be > 0; got 0.0"),
    ({"residual_position": -0.01}, r"`residual_position` must be > 0"),
    ({"residual_position": float("nan")}, r"`residual_position` must be finite"),
    ({"residual_rotation": float("inf")}, r"`residual_rotation` must be finite"),
    ({"residual_rotation": 0}, r"`residual_rotation` must be > 0"),
    ({"objective": "foo"}, r"`objective` must be one of 'return', 'success'; got 'foo'"),
    ({"residual_cost": -1.0}, r"`residual_cost` must be >= 0"),
    ({"residual_cost": float("inf")}, r"`residual_cost` must be finite"),
])
def test_bad_constructor_arguments(kwargs, message):
    with pytest.raises(ValueError, match=message):
        ResidualMPEnv("PandaReach", **kwargs)


def test_success_objective_added_on_last_step():
    ret_env = ResidualMPEnv("PandaReach", objective="return")
    suc_env = ResidualMPEnv("PandaReach", objective="success")
    context = ret_env.episodic.reset(seed=31)[0]
    action = np.full(6, 0.3)
    _, info_r, _, rewards_r = _episode(ret_env, action, context=context)
    _, info_s, _, rewards_s = _episode(suc_env, action, context=context)
    assert rewards_s[:-1] == rewards_r[:-1]
    bonus = success_objective(info_r, suc_env.episodic.success_tolerances)
    assert rewards_s[-1] == rewards_r[-1] + bonus
    assert info_s["success_objective"] == bonus
    assert "success_objective" not in info_r
    ret_env.close()
    suc_env.close()


def test_residual_cost_is_the_mean_square_residual_per_step():
    free = ResidualMPEnv("PandaReach")
    costly = ResidualMPEnv("PandaReach", residual_cost=0.5)
    context = free.episodic.reset(seed=32)[0]
    action = np.array([0.3, -0.2, 0.1, 0.0, 0.4, -1.0])
    _, _, _, rewards_free = _episode(free, action, context=context)
    _, info, _, rewards_costly = _episode(costly, action, context=context)
    penalty = -0.5 * float(np.mean(action**2))
    # same physics, so the difference is the penalty alone (to round-off of the sum)
    np.testing.assert_allclose(np.subtract(rewards_costly, rewards_free), penalty, rtol=1e-12)
    assert info["reward_residual"] == penalty
    _, _, _, rewards_zero = _episode(costly, np.zeros(6), context=context)
    _, _, _, rewards_zero_free = _episode(free, np.zeros(6), context=context)
    assert rewards_zero == rewards_zero_free  # no residual, no cost
    free.close()
    costly.close()


def test_render_mode_reaches_inner_env():
    env = ResidualMPEnv("PandaReach", render_mode="rgb_array",
                        env_kwargs={"width": 64, "height": 48})
    assert env.env.render_mode == "rgb_array"
    env.reset(seed=0)
    image = env.render()
    assert image.shape == (48, 64, 3)
    assert image.dtype == np.uint8
    env.close()
