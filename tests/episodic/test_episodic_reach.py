"""Episodic PandaReach with a CartesianDMP: contract, θ = 0, fast path == closed loop, bad input."""

from __future__ import annotations

import pickle

import numpy as np
import pytest

import mp_gym
from mp_gym.episodic import EpisodicFactory, EpisodicMPEnv, make_episodic
from mp_gym.evaluators import SerialEvaluator

# Fast path and closed loop differ only in where the per-physics-step target interpolation
# runs (NumPy vs the controller's C kernel): round-off, amplified by 1500 servo steps, measured
# below 1e-12 on the returns; the brief's bound is 1e-9.
RETURN_ATOL = 1e-9


@pytest.fixture(scope="module")
def env() -> EpisodicMPEnv:
    return make_episodic("mp_gym/PandaReach-v0", mode="oracle")


@pytest.fixture(scope="module")
def contexts(env: EpisodicMPEnv) -> np.ndarray:
    return np.array([env.reset(seed=100 + i)[0] for i in range(4)])


def test_spaces_are_bounded_and_finite(env: EpisodicMPEnv) -> None:
    assert env.action_space.shape == (6 * 10 + 6 + 1,)
    assert np.all(np.isfinite(env.action_space.low)) and np.all(np.isfinite(env.action_space.high))
    assert np.all(env.action_space.low < 0) and np.all(env.action_space.high > 0)
    np.testing.assert_array_equal(env.observation_space.low, env.context_low)
    obs, info = env.reset(seed=3)
    assert env.observation_space.contains(obs)
    np.testing.assert_array_equal(obs, info["context"])


def test_make_episodic_is_exported_lazily() -> None:
    assert mp_gym.make_episodic is make_episodic


def test_step_runs_one_episode(env: EpisodicMPEnv, contexts: np.ndarray) -> None:
    env.reset(options={"context": contexts[0], "return_trajectory": True})
    obs, ret, terminated, truncated, info = env.step(np.zeros(env.theta_size))
    assert terminated and not truncated
    np.testing.assert_array_equal(obs, contexts[0])
    assert np.isfinite(ret) and info["is_success"] and not info["theta_clipped"]
    for key in ("position_error", "angle_error", "tcp_speed", "success_any", "reward_reach"):
        assert key in info
    traj = info["trajectory"]
    n = env.env.episode_steps + 1
    assert traj["T"].shape == (n,)
    assert traj["Y"].shape == traj["tcp"].shape == (n, 1, 7)
    # the executed TCP follows the desired poses (controller tracking ~ 1 mm at 50 Hz samples)
    # once the randomised start offset (joint noise, up to a few cm) is absorbed (0.5 s)
    assert np.abs(traj["tcp"][25:, 0, :3] - traj["Y"][25:, 0, :3]).max() < 5e-3


def test_theta_zero_reproduces_the_imitation(env: EpisodicMPEnv, contexts: np.ndarray) -> None:
    from mp_gym.envs.panda_reach import demonstrate

    for context in contexts[:2]:
        poses = env.pose_trajectory(np.zeros(env.theta_size), context)
        _, Y = env.imitated_primitive(context).open_loop(run_t=float(env._times[-1]))
        np.testing.assert_array_equal(poses[:, 0], Y[: len(poses)])
        _, demo = demonstrate(env.env, context)
        # imitation with 10 weights per dimension: a few mm from the demonstration, and the
        # DMP converges to the demonstrated goal
        assert np.abs(poses[:, 0, :3] - demo[:, :3]).max() < 0.01
        np.testing.assert_allclose(poses[-1, 0, :3], demo[-1, :3], atol=1e-3)


def test_theta_zero_succeeds_on_seeded_contexts(env: EpisodicMPEnv) -> None:
    # measured: 20/20 held-out contexts (seeds 5000..5019, benchmarks/smoke_episodic.py);
    # here 8 others
    zero = np.zeros(env.theta_size)
    successes = [env.run_episode(zero, env.reset(seed=200 + i)[0])[1]["is_success"]
                 for i in range(8)]
    assert all(successes)


@pytest.mark.parametrize("mode", ["oracle", "contextual"])
@pytest.mark.parametrize("reward_variant", ["dense", "temporal_sparse"])
def test_fast_path_equals_closed_loop(mode: str, reward_variant: str) -> None:
    env = make_episodic("PandaReach", mode=mode, reward_variant=reward_variant)
    rng = np.random.default_rng(7)
    context = env.reset(seed=11)[0]
    thetas = [np.zeros(env.theta_size), 0.3 * rng.uniform(env.action_space.low,
                                                          env.action_space.high)]
    for theta in thetas:
        fast = env.run_episode(theta, context, execution="fast")
        closed = env.run_episode(theta, context, execution="closed_loop")
        np.testing.assert_allclose(fast[0], closed[0], rtol=0, atol=RETURN_ATOL)
        assert fast[1]["is_success"] == closed[1]["is_success"]
        assert fast[1]["success_any"] == closed[1]["success_any"]
        for key in ("position_error", "angle_error", "tcp_speed"):
            np.testing.assert_allclose(fast[1][key], closed[1][key], rtol=0, atol=1e-9)
    env.close()


def test_contextual_mode_sets_the_goal_from_the_context(contexts: np.ndarray) -> None:
    env = make_episodic("PandaReach", mode="contextual", learn=("goal",))
    for context in contexts[:2]:
        goal = env.imitated_primitive(context).goal_y
        pos, quat = env.env.goal_pose(context)
        np.testing.assert_allclose(goal, np.concatenate([pos, quat]), atol=1e-12)
        info = env.run_episode(np.zeros(env.theta_size), context)[1]
        # it reaches the goal; far goals fail only by the speed limit (the reference demo's
        # duration is too short for them: the refinement's job)
        assert info["position_error"] < env.env.position_tolerance
        assert info["is_success"] == (info["peak_tcp_speed"] <= env.env.speed_limit)


def test_evaluate_equals_run_episode_and_is_deterministic(env: EpisodicMPEnv,
                                                          contexts: np.ndarray) -> None:
    rng = np.random.default_rng(3)
    thetas = 0.2 * rng.uniform(env.action_space.low, env.action_space.high, (3, env.theta_size))
    returns, infos = env.evaluate(thetas, contexts[:3])
    again, _ = env.evaluate(thetas, contexts[:3], seeds=[5, 6, 7])
    np.testing.assert_array_equal(returns, again)
    for i in range(3):
        assert env.run_episode(thetas[i], contexts[i])[0] == returns[i]
        assert infos[i]["is_success"] in (True, False)


def test_factory_drives_the_serial_evaluator(contexts: np.ndarray) -> None:
    factory = EpisodicFactory("mp_gym/PandaReach-v0", kwargs={"learn": ("goal", "duration")})
    clone = pickle.loads(pickle.dumps(factory))
    assert clone == factory and factory.theta_size == 7
    thetas = np.zeros((2, 7))
    thetas[1, -1] = 0.1
    with SerialEvaluator(factory, theta_size=7, context_check=factory.check_contexts) as ev:
        first = ev.evaluate(thetas, contexts[:2], seeds=[0, 1])
    with SerialEvaluator(clone, theta_size=7, batch_size=2) as ev:  # through run_batch
        second = ev.evaluate(thetas, contexts[:2], seeds=[0, 1])
    np.testing.assert_array_equal(first.returns, second.returns)
    speed_limit = factory.probe().env.speed_limit
    for info in first.infos:  # at the goal; a failure only by the speed limit
        assert info["position_error"] < 0.005
        assert info["is_success"] == (info["peak_tcp_speed"] <= speed_limit)


@pytest.mark.slow
def test_process_pool_and_optimize_are_deterministic(contexts: np.ndarray) -> None:
    from mp_gym.evaluators import ProcessPoolEvaluator
    from mp_gym.optimize import optimize

    factory = EpisodicFactory("mp_gym/PandaReach-v0", kwargs={"learn": ("goal",)})
    thetas = np.random.default_rng(1).uniform(-0.05, 0.05, (4, 6))
    with SerialEvaluator(factory, theta_size=6) as ev:
        serial = ev.evaluate(thetas, contexts[:4])
        runs = [optimize(ev, factory.space, contexts[:1], budget=16, popsize=8, seed=3,
                         progress=False) for _ in range(2)]
    with ProcessPoolEvaluator(factory, n_workers=2, theta_size=6) as ev:
        pooled = ev.evaluate(thetas, contexts[:4])
    np.testing.assert_array_equal(serial.returns, pooled.returns)
    np.testing.assert_array_equal(runs[0].theta, runs[1].theta)
    assert runs[0].n_episodes == 16


# ---------------------------------------------------------------------- bad input
@pytest.mark.parametrize("bad", [np.full(67, np.nan), np.r_[np.zeros(66), np.inf], np.zeros(5)])
def test_bad_theta_raises(env: EpisodicMPEnv, contexts: np.ndarray, bad: np.ndarray) -> None:
    env.reset(options={"context": contexts[0]})
    with pytest.raises(ValueError, match=r"`theta`.*(\(67,\)|finite)"):
        env.step(bad)


def test_wrong_length_names_the_expected_length(env: EpisodicMPEnv) -> None:
    with pytest.raises(ValueError, match=r"`theta` must have shape \(67,\)"):
        env.run_episode(np.zeros(3), env.context)
    with pytest.raises(ValueError, match="`thetas`"):
        env.evaluate(np.zeros((2, 3)), np.tile(env.context, (2, 1)))


def test_out_of_bounds_theta_is_clipped(env: EpisodicMPEnv, contexts: np.ndarray) -> None:
    big = env.action_space.high * 10
    ret, info = env.run_episode(big, contexts[0])
    ret_edge, info_edge = env.run_episode(env.action_space.high, contexts[0])
    assert info["theta_clipped"] and not info_edge["theta_clipped"]
    assert ret == ret_edge


def test_contexts_out_of_range_raise(env: EpisodicMPEnv) -> None:
    outside = env.context_high + 0.1
    with pytest.raises(ValueError, match="context box"):
        env.reset(options={"context": outside})
    with pytest.raises(ValueError, match="context box"):
        env.run_episode(np.zeros(env.theta_size), outside)
    with pytest.raises(ValueError, match=r"rows \[1\]"):
        env.evaluate(np.zeros((2, env.theta_size)), np.vstack([env.context_low, outside]))
    with pytest.raises(ValueError, match="`context`"):
        env.run_episode(np.zeros(env.theta_size), np.zeros(3))


def test_unknown_choices_raise() -> None:
    with pytest.raises(ValueError, match="task"):
        make_episodic("mp_gym/NoSuchTask-v0")
    with pytest.raises(ValueError, match="primitive"):
        make_episodic("PandaReach", primitive="DualProDMP")  # a two-arm primitive
    with pytest.raises(ValueError, match="mode"):
        make_episodic("PandaReach", mode="global")


def test_threaded_evaluate_equals_serial(env: EpisodicMPEnv, contexts: np.ndarray) -> None:
    threaded = make_episodic("PandaReach", mode="oracle", n_threads=2)
    rng = np.random.default_rng(4)
    thetas = 0.1 * rng.uniform(env.action_space.low, env.action_space.high, (4, env.theta_size))
    serial = env.evaluate(thetas, contexts)
    parallel = threaded.evaluate(thetas, contexts)
    np.testing.assert_array_equal(serial.returns, parallel.returns)  # same episodes, exactly
    assert [i["is_success"] for i in serial.infos] == [i["is_success"] for i in parallel.infos]
    threaded.close()


def test_doctests_run() -> None:
    import doctest
    import importlib

    module = importlib.import_module("mp_gym._episodic._factory")
    assert doctest.testmod(module).failed == 0
