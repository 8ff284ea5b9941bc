"""EpisodicRLEnv: SB3's env checker, the fixed affine maps, θ = 0 at the zero action."""

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

from stable_baselines3.common.env_checker import check_env

from mp_gym.episodic import make_episodic
from mp_gym.rl import EpisodicRLEnv


@pytest.fixture(scope="module")
def reach():
    env = EpisodicRLEnv(make_episodic("mp_gym/PandaReach-v0", mode="contextual",
                                      objective="success"))
    yield env
    env.close()


@pytest.mark.parametrize("task", ["mp_gym/PandaReach-v0", "mp_gym/DualPandaPanelRotate-v0"])
def test_sb3_check_env_passes_on_the_episodic_envs(task):
    import warnings

    episodic = make_episodic(task, mode="contextual", objective="success")
    with warnings.catch_warnings():
        warnings.filterwarnings("error")  # first: later filters take precedence
        # SB3 recommends float32 actions; θ is float64 by design (exact θ = 0)
        warnings.filterwarnings("ignore", message=".*float32.*")
        # ... and a [-1, 1] Box; ours is θ's (symmetric) bounds in search units by design:
        # unit Gaussian noise = CMA-ES's first generation (PPO's Gaussian is not squashed)
        warnings.filterwarnings("ignore", message=".*symmetric and normalized Box.*")
        check_env(EpisodicRLEnv(episodic))
        check_env(make_episodic(task, mode="contextual"))  # the raw episodic env too
    episodic.close()


def test_observation_maps_the_context_box_to_unit_interval(reach):
    base = reach.unwrapped
    low, high = base.context_low, base.context_high
    np.testing.assert_allclose(reach.observe(low), np.where(high > low, -1.0, 0.0))
    np.testing.assert_allclose(reach.observe(high), np.where(high > low, 1.0, 0.0))
    np.testing.assert_allclose(reach.observe(0.5 * (low + high)), 0.0, atol=1e-15)
    obs, info = reach.reset(seed=3)
    np.testing.assert_allclose(obs, reach.observe(info["context"]))
    assert reach.observation_space.contains(obs)


def test_action_is_theta_in_cma_es_search_units(reach):
    base = reach.unwrapped
    np.testing.assert_array_equal(reach.scale, base.search_stdevs)
    np.testing.assert_allclose(reach.action_space.high * reach.scale, base.action_space.high)
    np.testing.assert_allclose(reach.action_space.low * reach.scale, base.action_space.low)
    rng = np.random.default_rng(0)
    action = rng.standard_normal(reach.action_space.shape)
    np.testing.assert_allclose(reach.theta(action), action * reach.scale)
    # out of the Box: clipped like the episodic env clips θ
    big = reach.action_space.high * 2.0
    np.testing.assert_allclose(reach.theta(big), base.action_space.high)


def test_zero_action_is_the_imitation(reach):
    base = reach.unwrapped
    _, info = reach.reset(seed=11)
    _, reward, terminated, truncated, step_info = reach.step(np.zeros(reach.action_space.shape))
    expected, expected_info = base.run_episode(np.zeros(base.theta_size), info["context"])
    assert (terminated, truncated) == (True, False)
    assert reward == expected  # same arithmetic: bit for bit
    assert step_info["is_success"] == expected_info["is_success"]
    np.testing.assert_array_equal(step_info["theta"], 0.0)


def test_bad_actions_raise(reach):
    reach.reset(seed=0)
    with pytest.raises(ValueError, match="action"):
        reach.step(np.zeros(reach.action_space.shape[0] + 1))
    bad = np.zeros(reach.action_space.shape)
    bad[0] = np.nan
    with pytest.raises(ValueError, match=r"finite|NaN|nan"):
        reach.step(bad)
