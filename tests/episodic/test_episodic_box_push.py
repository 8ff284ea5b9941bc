"""Episodic PandaBoxPush: a CartesianDMP imitating the executed state-feedback demonstration."""

from __future__ import annotations

import numpy as np
import pytest

from mp_gym.episodic import EpisodicMPEnv, make_episodic

# NumPy vs C target interpolation: round-off; with box contacts measured < 1e-12 on returns
RETURN_ATOL = 1e-9


@pytest.fixture(scope="module")
def env() -> EpisodicMPEnv:
    return make_episodic("mp_gym/PandaBoxPush-v0", mode="oracle")


def test_layout(env: EpisodicMPEnv) -> None:
    assert env.primitive_name == "CartesianDMP"
    assert env.theta_size == 6 * 60 + 6 + 1
    assert env.task_spec.gripper == -1.0


def test_theta_zero_succeeds_and_fast_path_equals_closed_loop(env: EpisodicMPEnv) -> None:
    # measured at θ = 0 (per-context imitation of the demonstrator's executed push, open loop):
    # 3/6 seeded contexts (seeds 0..5) succeed; two successful ones here
    zero = np.zeros(env.theta_size)
    for seed in (4, 5):
        context = env.reset(seed=seed)[0]
        fast = env.run_episode(zero, context)
        assert fast[1]["is_success"], fast[1]
        closed = env.run_episode(zero, context, execution="closed_loop")
        np.testing.assert_allclose(fast[0], closed[0], rtol=0, atol=RETURN_ATOL)
        assert fast[1]["is_success"] == closed[1]["is_success"]


def test_targets_too_close_to_the_start_are_rejected(env: EpisodicMPEnv) -> None:
    with pytest.raises(ValueError, match=r"rows \[1\] are invalid.*at least 0.3 m"):
        env.evaluate(np.zeros((2, env.theta_size)), [[0.45, 0.4, 0.0, 0.0, 0.0, 0.0],
                                                    [0.45, 0.1, 0.0, 0.0, 0.0, 0.0]])
