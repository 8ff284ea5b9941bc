"""PandaReach: context, demonstrator, reward variants, absolute actions, other robots."""

import gymnasium as gym
import numpy as np
import pytest

import mp_gym  # noqa: F401
from mp_gym.envs._scene import ur5e_like
from mp_gym.envs.panda_reach import (
    MIN_MOVE_DURATION,
    PandaReach,
    demonstrate,
    execute,
    move_duration,
    poses_to_actions,
    run_demonstrator,
)


@pytest.fixture(scope="module")
def env() -> PandaReach:
    return PandaReach()


@pytest.mark.parametrize("seed", range(10))
def test_demonstrator_succeeds_on_seeded_contexts(env: PandaReach, seed: int) -> None:
    # Documented rate: 100/100 (python -m mp_gym.envs.demonstrator_success).
    info = run_demonstrator(env, seed)
    assert info["is_success"] and info["success_any"]
    assert info["position_error"] < 1e-3


def test_context_and_goal(env: PandaReach) -> None:
    for seed in range(20):
        obs, info = env.reset(seed=seed)
        c = info["context"]
        assert np.all(c >= env.context_low) and np.all(c <= env.context_high)
        np.testing.assert_array_equal(obs[env.observation_layout["context"]], c)
        goal = obs[env.observation_layout["task"]]
        np.testing.assert_array_equal(goal[:3], c[:3])
        np.testing.assert_allclose(env.data.mocap_pos[0], c[:3])
    np.testing.assert_allclose(np.ptp(np.array([env.context_high, env.context_low])[:, :3], 0),
                               [0.30, 0.40, 0.30])


def test_start_is_home_and_idle_is_not_success(env: PandaReach) -> None:
    obs, _ = env.reset(seed=0, options={"physics": "nominal"})
    layout = env.observation_layout
    np.testing.assert_allclose(obs[layout["q"]], env.arms[0].home_qpos)
    np.testing.assert_allclose(obs[layout["tcp_pos"]], env.home_tcp_pos, atol=1e-12)
    hold = np.zeros(7)
    hold[6] = 1.0
    for _ in range(env.episode_steps):
        _, _, terminated, truncated, info = env.step(hold)
    assert truncated and not terminated and not info["is_success"]


def test_temporal_sparse_pays_terminal_terms_only_at_the_end() -> None:
    env = PandaReach(reward_variant="temporal_sparse")
    env.reset(seed=2)
    _, poses = demonstrate(env, start=env.target_pose(0))
    rewards = []
    for action in poses_to_actions(env, poses):
        _, _, _, truncated, info = env.step(action)
        rewards.append(info["reward_final_reach"])
    assert all(r == 0.0 for r in rewards[:-1]) and rewards[-1] == pytest.approx(10.0)
    assert truncated and info["is_success"]


def test_success_needs_the_hold_time() -> None:
    env = PandaReach(episode_duration=1.6)
    env.reset(seed=1)
    # a 1.5 s move in a 1.6 s episode leaves no 0.5 s hold
    _, poses = demonstrate(env, duration=1.5, start=env.target_pose(0))
    info, _ = execute(env, poses)
    assert info["peak_tcp_speed"] < env.speed_limit and not info["is_success"]


def test_the_demonstrator_plans_its_duration_within_the_speed_limit(env: PandaReach) -> None:
    start, goal = env.home_tcp_pos, env.home_tcp_pos + np.array([0.0, 0.4, 0.0])
    # minimum jerk peaks at 1.875 d / T (Flash & Hogan 1985): 80 % of the limit
    assert move_duration(env, start, goal) == pytest.approx(1.875 * 0.4 / (0.8 * env.speed_limit))
    assert move_duration(env, start, start) == MIN_MOVE_DURATION  # near goals: the floor


def test_a_move_faster_than_the_speed_limit_fails_at_the_goal(env: PandaReach) -> None:
    env.reset(seed=2, options={"context": [0.70, 0.20, 0.15, 0.0]})  # a far goal (0.44 m)
    _, poses = demonstrate(env, duration=0.8, start=env.target_pose(0))  # peak ~1.0 m/s
    info, _ = execute(env, poses)
    assert info["position_error"] < env.position_tolerance  # it does reach the goal ...
    assert info["peak_tcp_speed"] > env.speed_limit  # ... too fast on the way
    assert not info["is_success"] and info["reward_overspeed"] == 0.0  # at rest at the end
    env.reset(seed=2, options={"context": [0.70, 0.20, 0.15, 0.0]})
    info, _ = execute(env, demonstrate(env, start=env.target_pose(0))[1])
    assert info["is_success"] and info["peak_tcp_speed"] <= env.speed_limit


def test_absolute_actions_reach_the_goal() -> None:
    env = gym.make("mp_gym/PandaReach-v0", action_mode="absolute").unwrapped
    env.reset(seed=4)
    _, poses = demonstrate(env, start=env.target_pose(0))
    info, _ = execute(env, poses)
    assert info["is_success"]


def test_bring_your_own_robot_runs_the_task() -> None:
    env = PandaReach(robot=ur5e_like())
    obs, _ = env.reset(seed=0)
    assert env.action_space.shape == (6,)  # no gripper entry
    assert obs.shape == env.observation_space.shape
    info = run_demonstrator(env, 0)
    assert info["is_success"]  # measured 20/20 seeds


def test_invalid_constructor_arguments() -> None:
    with pytest.raises(ValueError, match="position_tolerance"):
        PandaReach(position_tolerance=-0.01)
    with pytest.raises(ValueError, match="episode_duration"):
        PandaReach(episode_duration=0.0)
    with pytest.raises(ValueError, match="speed_limit"):
        PandaReach(speed_limit=0.0)
    with pytest.raises(ValueError, match="camera"):
        PandaReach(camera="nowhere")


def test_observed_quaternion_is_continuous_through_large_yaws(env: PandaReach) -> None:
    """The home TCP quaternion has w = 0; signing by the home hemisphere avoids flips."""
    env.reset(seed=0, options={"context": [0.55, 0.0, 0.4, env.context_high[3]]})
    action = np.zeros(7)
    action[5] = env.max_delta_rot  # keep yawing: 0.1 rad per step, 1.5 rad in total
    layout = env.observation_layout["tcp_quat"]
    previous = None
    for _ in range(15):
        obs, *_ = env.step(action)
        quat = obs[layout]
        if previous is not None:
            assert np.dot(quat, previous) > 0.9
        previous = quat


def test_collision_with_the_table_is_penalised() -> None:
    env = PandaReach()
    env._ws_lo[:, 2] = -0.2  # let the target go below the table top (kernel shares the array)
    env.reset(seed=0)
    down = np.zeros(7)
    down[2] = -env.max_delta_pos
    down[6] = 1.0
    penalties = []
    for _ in range(40):
        _, _, _, _, info = env.step(down)
        penalties.append(info["reward_collision"])
    assert min(penalties) < 0.0 and penalties[0] == 0.0


def test_start_noise_is_seeded_bounded_and_fixable(env: PandaReach) -> None:
    home = np.asarray(env.arms[0].home_qpos)
    obs_a, info_a = env.reset(seed=4)
    obs_b, _ = env.reset(seed=4)
    q = obs_a[env.observation_layout["q"]]
    np.testing.assert_array_equal(obs_a, obs_b)
    sigma = info_a["physics"]["joint_noise"]
    assert 0.0 <= sigma <= 0.02 and 0.0 < np.abs(q - home).max() <= 2 * sigma + 1e-12
    # the demonstrator starts from the perturbed pose and still succeeds
    info = run_demonstrator(env, 4)
    assert info["is_success"]
    obs, _ = env.reset(seed=4, options={"physics": {"joint_noise": 0.0}})
    np.testing.assert_allclose(obs[env.observation_layout["q"]], home)
    with pytest.raises(ValueError, match=r"joint_noise.*\[0.0, 0.02\].*0.5"):
        env.reset(seed=0, options={"physics": {"joint_noise": 0.5}})
    with pytest.raises(ValueError, match="physics"):
        env.reset(seed=0, options={"physics": [0.1]})
