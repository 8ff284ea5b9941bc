"""Contract tests for every registered episodic mp_gym id (one θ = one episode).

The ids come from Gymnasium's registry (entry point :class:`~mp_gym.episodic.EpisodicMPEnv`),
so a task or primitive added to its :class:`~mp_gym.specs.TaskSpec` is covered without
editing this file.
"""

import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import mp_gym  # noqa: F401  (registers the ids)
from mp_gym.specs import TASKS

EPISODIC_IDS = sorted(env_id for env_id, spec in gym.registry.items()
                      if env_id.startswith("mp_gym/")
                      and spec.entry_point == "mp_gym.episodic:EpisodicMPEnv")
SLOW = {f"mp_gym/PandaBoxPush-{p}-v0"  # 14 s simulated per episode
        for p in ("CartesianDMP", "ProMP", "ProDMP", "ProDMP-Replan")}
PARAMS = [pytest.param(i, marks=pytest.mark.slow) if i in SLOW else i for i in EPISODIC_IDS]


def test_every_task_spec_primitive_is_registered() -> None:
    expected = {spec.episodic_id(p) for spec in TASKS.values() for p in spec.primitives}
    assert expected == set(EPISODIC_IDS)


@pytest.mark.parametrize("env_id", PARAMS)
def test_episodic_contract(env_id: str) -> None:
    env = gym.make(env_id, learn=("goal", "duration")).unwrapped
    assert env.mode == "contextual"  # the one default mode
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=".*symmetric and normalized space.*")
        check_env(env, skip_render_check=True)
    n_arms = env.env.n_arms
    assert env.action_space.shape == (env.theta_size,) == (6 * n_arms + 1,)
    assert np.all(np.isfinite(env.action_space.low)) and np.all(env.action_space.low < 0)
    assert np.all(np.isfinite(env.action_space.high)) and np.all(env.action_space.high > 0)
    np.testing.assert_array_equal(env.observation_space.low, env.context_low)

    # a seeded reset draws the task's own context distribution, twice the same
    obs, info = env.reset(seed=7)
    np.testing.assert_array_equal(obs, info["context"])
    np.testing.assert_array_equal(obs, env.env.sample_context(np.random.default_rng(7)))
    assert env.observation_space.contains(obs)

    # one step per reset (Gymnasium's convention for a finished episode)
    zero = np.zeros(env.theta_size)
    _, ret, terminated, truncated, info = env.step(zero)
    assert terminated and not truncated and np.isfinite(ret) and "is_success" in info
    with pytest.raises(gym.error.ResetNeeded):
        env.step(zero)

    # θ -> poses is pure: the handed-out primitive and later episodes change nothing
    context = env.context
    before = env.pose_trajectory(zero, context)
    primitive = env.imitated_primitive(context)
    _, mine = primitive.open_loop(run_t=float(env._times[-1]))
    theta = 0.5 * env.action_space.high
    env.run_episode(theta, context)
    np.testing.assert_array_equal(env.pose_trajectory(zero, context), before)
    np.testing.assert_array_equal(primitive.open_loop(run_t=float(env._times[-1]))[1], mine)
    primitive.configure(goal_y=primitive.goal_y + np.r_[0.05, [0.0] * (7 * n_arms - 1)])
    np.testing.assert_array_equal(env.pose_trajectory(zero, context), before)

    # the success objective uses the tolerances of the built task
    assert env.success_tolerances == TASKS[env.task].success_tolerances(env.env)
    env.close()


def test_old_mode_name_points_to_the_oracle() -> None:
    with pytest.raises(ValueError, match="renamed 'oracle'"):
        gym.make("mp_gym/PandaReach-CartesianDMP-v0", mode="per_context")


def test_success_objective_follows_an_env_tolerance_option() -> None:
    env = gym.make("mp_gym/PandaReach-CartesianDMP-v0", learn=("goal",),
                   env_kwargs={"position_tolerance": 0.002}).unwrapped
    assert env.success_tolerances["position_error"] == 0.002
    assert env.env.position_tolerance == 0.002
    env.close()


def test_render_mode_rgb_array_renders_the_last_final_frame() -> None:
    env = gym.make("mp_gym/PandaReach-CartesianDMP-v0", learn=("goal",),
                   render_mode="rgb_array", env_kwargs={"width": 64, "height": 48}).unwrapped
    env.reset(seed=1)
    start = env.render()
    assert start.shape == (48, 64, 3) and start.dtype == np.uint8
    env.step(np.zeros(env.theta_size))
    final = env.render()
    assert final.shape == start.shape and np.any(final != start)  # the arm moved
    frames, fps, info = env.render_episode(np.zeros(env.theta_size), every=25)
    # one frame every 25 control steps (and the first): 2.5 s at 50 Hz -> 125 steps
    assert len(frames) >= env.env.episode_steps // 25 and fps == 2.0 and "is_success" in info
    # the same episode closed loop (equal to round-off): the same final picture
    assert np.abs(env.render().astype(int) - final).mean() < 0.5
    env.close()
