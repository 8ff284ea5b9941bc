"""Replanning in the episodic env: every segment starts at the measured TCP state, the
registered -Replan ids, and bad input."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import mp_gym  # noqa: F401  (registers the ids)
from mp_gym._episodic._dual_pose import absolute_relative, absolute_twist
from mp_gym.episodic import make_episodic
from mp_gym.policies._rotations import quaternion_angle


@pytest.fixture(scope="module")
def reach() -> object:
    env = make_episodic("PandaReach", "ProDMP-Replan")
    yield env
    env.close()


def test_every_segment_starts_at_the_measured_pose_and_twist(reach) -> None:
    assert reach.replan_every == 25 and reach.primitive_name == "ProDMP"
    context = reach.reset(seed=4)[0]
    _, info = reach.run_episode(np.zeros(reach.theta_size), context, return_trajectory=True)
    assert info["is_success"]
    replans = info["trajectory"]["replans"]
    np.testing.assert_array_equal(replans["step"], np.arange(25, reach.env.episode_steps, 25))
    measured = replans["measured"]
    # the ProDMP's boundary conditions: exact up to the chart round trip (Log/Exp, J_l J_l^-1)
    np.testing.assert_allclose(replans["start_pose"][..., :3], measured[..., :3], atol=1e-12)
    assert quaternion_angle(replans["start_pose"][..., 3:], measured[..., 3:7]).max() < 1e-7
    np.testing.assert_allclose(replans["start_twist"], measured[..., 7:13], atol=1e-10)
    # the measured state after step k is the one the episode reached: the same TCP as the
    # recorded trajectory's row k
    tcp = info["trajectory"]["tcp"]
    np.testing.assert_array_equal(measured[..., :3], tcp[replans["step"]][..., :3])
    # the reference sent: row k + 1 of each segment continues from the measured start (the
    # first step of a segment moves the target by about one step of the planned speed)
    Y = info["trajectory"]["Y"]
    steps = replans["step"]
    step = np.linalg.norm(Y[steps + 1, 0, :3] - replans["start_pose"][:, 0, :3], axis=-1)
    speed = np.linalg.norm(replans["start_twist"][:, 0, :3], axis=-1)
    assert np.all(step <= 2.0 * reach.env.dt * speed + 2e-3)


def test_replanning_once_per_episode_is_the_open_loop() -> None:
    open_loop = make_episodic("PandaReach", "ProDMP")
    once = make_episodic("PandaReach", "ProDMP", replan_every=open_loop.env.episode_steps)
    context = open_loop.reset(seed=9)[0]
    theta = 0.3 * open_loop.action_space.high
    assert once.run_episode(theta, context)[0] == open_loop.run_episode(theta, context)[0]
    # and replanning changes the episode (the controller lags the reference)
    every = make_episodic("PandaReach", "ProDMP", replan_every=5)
    assert every.run_episode(theta, context)[0] != open_loop.run_episode(theta, context)[0]


def test_closed_loop_replanning_equals_the_batch_path(reach) -> None:
    context = reach.reset(seed=12)[0]
    zero = np.zeros(reach.theta_size)
    fast = reach.run_episode(zero, context)
    slow = reach.run_episode(zero, context, execution="closed_loop")
    assert fast[0] == pytest.approx(slow[0], abs=1e-9)  # NumPy vs C interpolation round-off


def test_dual_replanning_starts_the_absolute_frame_at_the_measured_state() -> None:
    env = make_episodic("DualPandaPanelRotate", "DualProDMP-Replan")
    context = env.reset(seed=6)[0]  # a training seed its imitation solves (6, 8, 9 of 0..9)
    _, info = env.run_episode(np.zeros(env.theta_size), context, return_trajectory=True)
    assert info["is_success"]
    replans = info["trajectory"]["replans"]
    for measured, start, twist in zip(replans["measured"], replans["start_pose"],
                                      replans["start_twist"], strict=True):
        absolute = absolute_relative(np.concatenate([measured[0, :7], measured[1, :7]]))[0]
        planned = absolute_relative(start.reshape(14))[0]
        np.testing.assert_allclose(planned[:3], absolute[:3], atol=1e-12)
        assert quaternion_angle(planned[3:], absolute[3:]) < 1e-7
        np.testing.assert_allclose(twist[0], absolute_twist(measured), atol=1e-10)
        # each hand: the held relative pose against the measured one (the grasp's tracking
        # error; measured below 2 mm on this context)
        assert np.linalg.norm(start[:, :3] - measured[:, :3], axis=-1).max() < 5e-3
    env.close()


@pytest.mark.parametrize("env_id", ["mp_gym/PandaReach-ProDMP-Replan-v0",
                                    "mp_gym/DualPandaPanelRotate-DualProDMP-Replan-v0",
                                    "mp_gym/PandaBoxPush-ProDMP-Replan-v0"])
def test_replanning_ids_are_registered(env_id: str) -> None:
    assert gym.spec(env_id).kwargs["primitive"].endswith("-Replan")


@pytest.mark.parametrize("k", [0, -3, 7, 101])
def test_replan_every_must_divide_the_episode(k: int) -> None:
    with pytest.raises(ValueError, match=r"100 control steps \(2 s\)"):
        make_episodic("PandaReach", "ProDMP", replan_every=k)


@pytest.mark.parametrize("k", [2.5, "5", True])
def test_replan_every_must_be_a_whole_number(k: object) -> None:
    with pytest.raises(ValueError, match="whole number of control steps"):
        make_episodic("PandaReach", "ProDMP", replan_every=k)


@pytest.mark.parametrize(("primitive", "reason"), [
    ("ProMP", "cannot start from a measured velocity"),
    ("CartesianDMP", "not implemented"),
])
def test_a_primitive_that_cannot_replan_says_so(primitive: str, reason: str) -> None:
    with pytest.raises(ValueError, match=reason):
        make_episodic("PandaReach", primitive, replan_every=25)


def test_the_episodic_rl_view_takes_a_replanning_id(reach) -> None:
    # PPO's episodic path: one step = one episode with its replans, action = the shared θ
    import warnings

    from gymnasium.utils.env_checker import check_env

    from mp_gym._rl._episodic_rl import EpisodicRLEnv

    env = EpisodicRLEnv(make_episodic("PandaReach", "ProDMP-Replan"))
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=".*symmetric and normalized space.*")
        check_env(env, skip_render_check=True)
    env.reset(seed=4)  # a seed the imitation solves under the speed limit
    _, _, terminated, _, info = env.step(np.zeros(env.action_space.shape))
    assert terminated and info["is_success"]
    context = env.unwrapped.context
    assert info["theta"].shape == (reach.theta_size,)
    assert reach.run_episode(info["theta"], context)[1]["is_success"]
