"""Episodic PandaPickPlace and PandaDoorOpen: registered ids, θ = 0, the timed gripper event,
fast path against closed loop, contextual mode, bad input."""

from __future__ import annotations

import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from mp_gym.episodic import make_episodic

IDS = ["mp_gym/PandaPickPlace-CartesianDMP-v0", "mp_gym/PandaPickPlace-ProMP-v0",
       "mp_gym/PandaDoorOpen-CartesianDMP-v0", "mp_gym/PandaDoorOpen-ProMP-v0"]
# NumPy vs C target interpolation: round-off only
RETURN_ATOL = 1e-9


@pytest.mark.parametrize("env_id", IDS)
def test_registered_id_passes_check_env(env_id: str) -> None:
    episodic = gym.make(env_id)
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=".*symmetric and normalized space.*")
        check_env(episodic.unwrapped, skip_render_check=True)
    episodic.close()


@pytest.fixture(scope="module")
def pick() -> object:
    return make_episodic("PandaPickPlace", objective="success")


@pytest.fixture(scope="module")
def door() -> object:
    return make_episodic("PandaDoorOpen", objective="success")


def test_theta_zero_succeeds_and_fast_path_equals_closed_loop(pick, door) -> None:
    # the contextual imitation learned from the demo set at θ = 0: 100/100 held-out contexts
    # on both tasks (benchmarks/results/bench_success_new_tasks.json, docs/envs.md)
    for env, seed in ((pick, 1000), (pick, 1001), (door, 1000)):
        context = env.reset(seed=seed)[0]
        zero = np.zeros(env.theta_size)
        fast = env.run_episode(zero, context)
        slow = env.run_episode(zero, context, execution="closed_loop")
        assert fast[1]["is_success"] and slow[1]["is_success"]
        assert fast[0] == pytest.approx(slow[0], abs=RETURN_ATOL)


def test_the_gripper_event_moves_with_the_duration_scale(pick) -> None:
    context = pick.reset(seed=1002)[0]
    zero = np.zeros(pick.theta_size)
    slower = zero.copy()
    slower[-1] = np.log(1.1)  # the last θ entry: log of the execution-time scale
    g0 = np.asarray(pick._gripper(zero, context))
    g1 = np.asarray(pick._gripper(slower, context))
    first0, first1 = np.flatnonzero(g0 < 0)[0], np.flatnonzero(g1 < 0)[0]
    assert first1 == pytest.approx(1.1 * first0, abs=1.5)  # closes 10 % later, with the motion


@pytest.mark.parametrize("task", ["PandaPickPlace", "PandaDoorOpen"])
def test_contextual_mode_succeeds_at_theta_zero(task: str) -> None:
    env = make_episodic(task, mode="contextual")
    for seed in (1003, 1004):
        context = env.reset(seed=seed)[0]
        assert env.run_episode(np.zeros(env.theta_size), context)[1]["is_success"], context
    env.close()


def test_bad_contexts_and_theta_name_the_field(pick, door) -> None:
    with pytest.raises(ValueError, match="table goal"):
        pick.check_context([0.5, 0.0, 0.0, 0.51, 0.0, 0.025])
    with pytest.raises(ValueError, match="side"):
        door.check_context([0.6, 0.0, 0.0, 0.3])
    with pytest.raises(ValueError, match="context"):
        door.check_context([0.6, 0.0, 1.0, 0.5])
    with pytest.raises(ValueError, match="theta"):
        pick.run_episode(np.full(pick.theta_size, np.nan), pick.reset(seed=0)[0])
    with pytest.raises(ValueError, match="theta"):
        door.run_episode(np.zeros(3), door.reset(seed=0)[0])
