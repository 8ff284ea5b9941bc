"""Episodic DualPandaPanelRotate with a coupled DualCartesianDMP."""

from __future__ import annotations

import numpy as np
import pytest

from mp_gym.episodic import EpisodicMPEnv, make_episodic
from mp_gym.policies import CouplingTermDualCartesianPose, relative_pose

# NumPy vs C target interpolation: round-off only (measured < 1e-12 on the returns)
RETURN_ATOL = 1e-9


@pytest.fixture(scope="module")
def env() -> EpisodicMPEnv:
    return make_episodic("mp_gym/DualPandaPanelRotate-v0", mode="oracle")


def test_layout_and_coupling(env: EpisodicMPEnv) -> None:
    assert env.primitive_name == "DualCartesianDMP"
    assert env.theta_size == 12 * env.task_spec.n_weights_per_dim + 12 + 1
    context = np.array([0.30, np.deg2rad(70.0), -1.0])
    _, _, coupling = env.imitations.entry(context)
    assert isinstance(coupling, CouplingTermDualCartesianPose)
    # the desired right-in-left offset spans the grasp distance of the 0.30 m panel
    start = env.adapter.demonstration(env.env, context)[1][0]
    np.testing.assert_allclose(coupling.desired_distance[:3, 3],
                               relative_pose(start[:7], start[7:])[:3], atol=1e-12)


def test_theta_zero_succeeds_and_keeps_the_relative_pose(env: EpisodicMPEnv) -> None:
    # measured: 6/6 seeded contexts here (train widths), peak internal force < 2 N
    zero = np.zeros(env.theta_size)
    for seed in range(6):
        context = env.reset(seed=300 + seed)[0]
        _, info = env.run_episode(zero, context, return_trajectory=True)
        assert info["is_success"], (context, info)
        Y = info["trajectory"]["Y"]
        rel = relative_pose(Y[:, 0], Y[:, 1])
        assert np.abs(rel[:, :3] - rel[0, :3]).max() < 2e-3  # coupled hands: within 2 mm


def test_fast_path_equals_closed_loop(env: EpisodicMPEnv) -> None:
    rng = np.random.default_rng(5)
    context = env.reset(seed=9)[0]
    for theta in (np.zeros(env.theta_size),
                  0.2 * rng.uniform(env.action_space.low, env.action_space.high)):
        fast = env.run_episode(theta, context, execution="fast")
        closed = env.run_episode(theta, context, execution="closed_loop")
        np.testing.assert_allclose(fast[0], closed[0], rtol=0, atol=RETURN_ATOL)
        assert fast[1]["is_success"] == closed[1]["is_success"]
        for key in ("angle_error", "position_error", "peak_internal_force"):
            np.testing.assert_allclose(fast[1][key], closed[1][key], rtol=0, atol=1e-9)


def test_contextual_mode_generalises_to_test_widths() -> None:
    # one imitation per direction at (0.40 m, 75°, ±1); start, goal and coupling follow the
    # context. A single ccw imitation failed every cw context (its forcing term turns ccw:
    # angle error ~30°); with the cw reference both directions reach the goal at the test
    # widths. The internal wrench limits (40 N, 2.5 N·m) fail some of them: the refinement's job.
    env = make_episodic("DualPandaPanelRotate", mode="contextual", learn=("goal",))
    zero = np.zeros(env.theta_size)
    task = env.env
    for width, angle, direction in ((0.35, 65.0, 1.0), (0.45, 85.0, 1.0), (0.35, 70.0, -1.0),
                                    (0.45, 62.0, -1.0)):
        context = np.array([width, np.deg2rad(angle), direction])
        _, info = env.run_episode(zero, context)
        assert info["angle_error"] < np.deg2rad(3.0) and info["position_error"] < 0.02, info
        assert info["grasp_closed"] and not info["grasp_failed"]
        gentle = (info["peak_internal_force"] <= task.force_limit
                  and info["peak_internal_torque"] <= task.torque_limit)
        assert info["is_success"] == gentle, info
        goal = env.imitated_primitive(context).goal_y
        np.testing.assert_allclose(goal, env.adapter.goal(env.env, context), atol=1e-12)
    env.close()


def test_contextual_start_follows_the_context_on_a_cache_hit() -> None:
    # the shared primitive is reconfigured per context: a context seen before (cache hit)
    # after another width must run from its own start, so its episode repeats exactly
    env = make_episodic("DualPandaPanelRotate", mode="contextual", learn=("goal",))
    zero = np.zeros(env.theta_size)
    a = np.array([0.30, np.deg2rad(70.0), 1.0])
    b = np.array([0.50, np.deg2rad(80.0), 1.0])
    first, _ = env.run_episode(zero, a)
    env.run_episode(zero, b)
    again, info = env.run_episode(zero, a)
    assert again == first and info["is_success"]  # deterministic: exact equality
    env.close()
