"""Episodic PandaReach with the ProMP mean as the primitive."""

from __future__ import annotations

import numpy as np
import pytest

from mp_gym._episodic._promp_pose import PoseProMP
from mp_gym.episodic import EpisodicMPEnv, make_episodic
from mp_gym.policies import minimum_jerk_pose_trajectory

# NumPy vs C target interpolation: round-off only (measured < 1e-12 on the returns)
RETURN_ATOL = 1e-9


@pytest.fixture(scope="module")
def env() -> EpisodicMPEnv:
    return make_episodic("PandaReach", primitive="ProMP", mode="oracle")


def test_pose_promp_theta_zero_goal_and_duration() -> None:
    start = np.array([0.3, 0.0, 0.4, 0.0, 1.0, 0.0, 0.0])
    goal = np.array([0.5, 0.1, 0.3, 0.0, 0.9238795, 0.3826834, 0.0])
    T, Y = minimum_jerk_pose_trajectory(start, goal, 1.0, 0.02)
    promp = PoseProMP(1.0, 0.02, 10).imitate(T, Y)
    space = promp.parameter_space()
    _, Y0 = promp.open_loop(run_t=1.5)
    assert np.abs(Y0[: len(Y), :3] - Y[:, :3]).max() < 5e-3  # 10 basis functions per dim
    theta = np.zeros(space.size)
    theta[space.slices["goal"]] = [0.05, 0, 0, 0, 0, 0.1]
    _, Y1 = space.apply(promp, theta).open_loop(run_t=1.5)
    np.testing.assert_allclose(Y1[0], Y0[0], atol=1e-12)  # the start stays
    np.testing.assert_allclose(Y1[-1, :3] - Y0[-1, :3], [0.05, 0, 0], atol=1e-12)
    theta[:] = 0.0
    theta[-1] = np.log(2.0)
    _, Y2 = space.apply(promp, theta).open_loop(run_t=2.0)
    np.testing.assert_allclose(Y2[::2][: len(Y)], Y0[: len(Y)], atol=1e-9)  # half speed
    _, Y3 = space.apply(promp, np.zeros(space.size)).open_loop(run_t=1.5)
    np.testing.assert_array_equal(Y3, Y0)


def test_theta_zero_succeeds_and_fast_path_equals_closed_loop(env: EpisodicMPEnv) -> None:
    # measured at θ = 0: 10/10 held-out contexts (seeds 5000..5009) in both modes
    zero = np.zeros(env.theta_size)
    for seed in (20, 21, 22):
        context = env.reset(seed=seed)[0]
        fast = env.run_episode(zero, context)
        assert fast[1]["is_success"]
        closed = env.run_episode(zero, context, execution="closed_loop")
        np.testing.assert_allclose(fast[0], closed[0], rtol=0, atol=RETURN_ATOL)


def test_contextual_promp_reaches_the_context_goal() -> None:
    env = make_episodic("PandaReach", primitive="ProMP", mode="contextual")
    context = env.reset(seed=31)[0]
    goal = env.imitated_primitive(context).goal_y
    pos, quat = env.env.goal_pose(context)
    np.testing.assert_allclose(goal[:3], pos, atol=1e-12)
    assert abs(abs(float(goal[3:] @ quat)) - 1.0) < 1e-12
    assert env.run_episode(np.zeros(env.theta_size), context)[1]["is_success"]


def test_bad_theta_names_the_length(env: EpisodicMPEnv) -> None:
    assert env.action_space.shape == (7 * 10 + 6 + 1,)  # 7 pose dims x 10 weights, goal, τ
    with pytest.raises(ValueError, match=r"`theta` must have shape \(77,\)"):
        env.run_episode(np.zeros(67), env.context)
