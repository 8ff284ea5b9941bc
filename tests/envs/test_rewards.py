"""Reward terms: shapes, limits and the scalar fast paths against the vectorised ones."""

import math

import numpy as np
import pytest

from mp_gym.envs import rewards


@pytest.mark.parametrize("sigmoid", rewards.SIGMOIDS)
@pytest.mark.parametrize("value_at_margin", [0.1, 0.5, 0.9])
def test_tolerance_shape(sigmoid: str, value_at_margin: float) -> None:
    bounds, margin = (0.0, 0.01), 0.1
    x = np.array([-0.05, 0.0, 0.005, 0.01, 0.06, 0.11, 0.5])
    r = rewards.tolerance(x, bounds, margin, sigmoid, value_at_margin)
    np.testing.assert_array_equal(r[1:4], 1.0)
    assert np.all((r >= 0) & (r <= 1))
    # value at one margin outside the bounds (sigmoid definition; float rounding 1e-12)
    np.testing.assert_allclose(r[5], value_at_margin, atol=1e-12)
    assert r[4] >= r[5] >= r[6]  # monotone outside
    for xi, ri in zip(x, r, strict=True):  # scalar fast path gives the same values
        scalar = rewards.tolerance(float(xi), bounds, margin, sigmoid, value_at_margin)
        assert scalar == pytest.approx(ri, abs=1e-15)


def test_tolerance_indicator_and_errors() -> None:
    np.testing.assert_array_equal(rewards.tolerance([0.5, 2.0], (0, 1)), [1.0, 0.0])
    with pytest.raises(ValueError, match="sigmoid"):
        rewards.tolerance(np.array([2.0]), (0, 1), 1.0, "cubic")
    with pytest.raises(ValueError, match="bounds"):
        rewards.tolerance(np.array([0.0]), (1, 0))
    with pytest.raises(ValueError, match="value_at_margin"):
        rewards.tolerance(np.array([0.0]), (0, 1), 1.0, value_at_margin=1.0)


@pytest.mark.parametrize("seed", range(5))
def test_quat_angle_matches_rotation_angle(seed: int) -> None:
    from scipy.spatial.transform import Rotation

    rng = np.random.default_rng(seed)
    r1, r2 = Rotation.random(2, random_state=rng)
    q1, q2 = r1.as_quat()[[3, 0, 1, 2]], r2.as_quat()[[3, 0, 1, 2]]
    expected = (r1 * r2.inv()).magnitude()
    # arccos near 1 loses precision: 1e-7 rad
    np.testing.assert_allclose(rewards.quat_angle(q1, q2), expected, atol=1e-7)
    np.testing.assert_allclose(rewards.quat_angle(q1, -q2), expected, atol=1e-7)
    assert rewards.quat_angle(q1.tolist(), q2.tolist()) == pytest.approx(expected, abs=1e-7)
    batch = rewards.quat_angle(np.stack([q1, q1]), np.stack([q2, q1]))
    np.testing.assert_allclose(batch, [expected, 0.0], atol=1e-7)


def test_limit_and_rate_penalties() -> None:
    low, high = np.array([-1.0, -1.0]), np.array([1.0, 1.0])
    assert rewards.joint_limit_penalty([0.0, 0.0], low, high, 0.1) == 0.0
    assert rewards.joint_limit_penalty([0.95, -0.97], low, high, 0.1) == pytest.approx(
        0.05**2 + 0.07**2
    )
    batch = rewards.joint_limit_penalty(np.array([[0.0, 0.0], [0.95, 0.0]]), low, high, 0.1)
    np.testing.assert_allclose(batch, [0.0, 0.05**2])
    assert rewards.velocity_limit_penalty([1.0, 0.5], [1.0, 1.0], 0.9) == pytest.approx(0.01)
    assert rewards.action_rate_penalty([1.0, 2.0], [0.0, 0.0]) == 5.0
    assert math.isfinite(float(rewards.velocity_limit_penalty([0.0], [1.0])))


def test_kernel_safety_penalties_match_reference() -> None:
    """The per-step penalties computed in the kernel equal the reference functions."""
    from mp_gym.envs._base import PENALTY_BAND, VELOCITY_FRACTION
    from mp_gym.envs.panda_reach import PandaReach

    env = PandaReach()
    env.reset(seed=0)
    arm = env.arms[0]
    rng = np.random.default_rng(0)
    q = arm.joint_range[:, 1] - rng.uniform(0, 0.15, arm.n_joints)
    qd = arm.velocity_limits * rng.uniform(0.5, 1.2, arm.n_joints)
    env.data.qpos[arm.qpos_adr] = q
    env.data.qvel[arm.dof_adr] = qd
    env._observe()
    low, high = arm.joint_range.T
    expected_limit = rewards.joint_limit_penalty(q, low, high, PENALTY_BAND)
    expected_vel = rewards.velocity_limit_penalty(qd, arm.velocity_limits, VELOCITY_FRACTION)
    # same sums in another order: 1e-14
    np.testing.assert_allclose(env._safety[:2], [expected_limit, expected_vel], rtol=1e-12)
