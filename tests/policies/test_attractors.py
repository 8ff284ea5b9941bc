"""Spring-dampers, the state-following DMP, minimum-jerk trajectories and the toy data."""

import numpy as np
import pytest

from mp_gym.policies import (
    MinimumJerkTrajectory,
    SpringDamper,
    SpringDamperOrientation,
    StateFollowingDMP,
    generate_1d_trajectory_distribution,
    generate_minimum_jerk,
)


def test_spring_damper_is_the_closed_form_critically_damped_response():
    k = 25.0
    sd = SpringDamper(1, dt=0.01, k=k, int_dt=1e-5)
    sd.configure(start_y=[0.0], goal_y=[1.0])
    T, Y = sd.open_loop(run_t=1.0)
    w = np.sqrt(k)
    exact = 1.0 - (1.0 + w * T) * np.exp(-w * T)  # y'' = k (1 - y) - 2 sqrt(k) y'
    np.testing.assert_allclose(Y[:, 0], exact, atol=1e-4)  # Euler at int_dt = 1e-5: O(h)


def test_spring_damper_step_uses_the_passed_state():
    sd = SpringDamper(2, dt=0.01, k=4.0)
    sd.configure(goal_y=[1.0, 1.0])
    y1, _ = sd.step(np.array([0.5, 0.5]), np.zeros(2))
    y2, _ = sd.step(np.array([0.5, 0.5]), np.zeros(2))
    np.testing.assert_array_equal(y1, y2)  # same input state, same time-invariant dynamics


def test_orientation_spring_damper_converges_and_stays_unit():
    sd = SpringDamperOrientation(dt=0.01, k=25.0)
    goal = np.array([np.cos(1.0), 0.0, 0.0, np.sin(1.0)])  # 2 rad about z
    sd.configure(start_y=[1.0, 0.0, 0.0, 0.0], goal_y=goal)
    _, Q = sd.open_loop(run_t=3.0)
    np.testing.assert_allclose(np.linalg.norm(Q, axis=1), 1.0, atol=1e-12)
    np.testing.assert_allclose(Q[-1], goal, atol=1e-5)


def test_orientation_spring_damper_rejects_non_unit_and_zero_quaternions():
    sd = SpringDamperOrientation()
    for bad in ([0.0, 0.0, 0.0, 0.0], [2.0, 0.0, 0.0, 0.0]):
        with pytest.raises(ValueError, match="unit quaternion"):
            sd.configure(goal_y=bad)


def test_state_following_dmp_imitates_and_exposes_weights():
    T = np.linspace(0.0, 1.0, 101)
    Y = np.column_stack([np.sin(np.pi * T) ** 2, T**2 * (3 - 2 * T)])
    dmp = StateFollowingDMP(2, 1.0, n_viapoints=20)
    np.testing.assert_array_equal(dmp.get_weights(), np.zeros(40))  # zero before imitate
    dmp.imitate(T, Y)
    _, Y2 = dmp.open_loop()
    assert np.abs(Y2 - Y).max() < 0.01  # measured 4e-3 with 20 via-points
    w = dmp.get_weights()
    assert w.shape == (dmp.n_weights,) == (40,)
    np.testing.assert_array_equal(dmp.forcing_term.viapoints.T.ravel(), w)


def test_state_following_stepwise_equals_open_loop():
    rng = np.random.default_rng(1)
    dmp = StateFollowingDMP(3, 1.0, dt=0.01).set_weights(rng.normal(size=30))
    dmp.configure(start_y=np.zeros(3))
    T, Y = dmp.open_loop()
    y, yd = np.zeros(3), np.zeros(3)
    for i in range(1, len(T)):
        y, yd = dmp.step(y, yd)
        np.testing.assert_allclose(y, Y[i], atol=1e-12)  # step times accumulate like T


def test_minimum_jerk_boundary_conditions_and_derivatives():
    X, Xd, Xdd = generate_minimum_jerk([0.0, 1.0], [1.0, -1.0], execution_time=2.0, dt=0.01)
    assert X.shape == (201, 2)
    np.testing.assert_allclose(X[0], [0.0, 1.0])
    np.testing.assert_allclose(X[-1], [1.0, -1.0], atol=1e-12)
    np.testing.assert_allclose(Xd[[0, -1]], 0.0, atol=1e-12)
    np.testing.assert_allclose(Xdd[[0, -1]], 0.0, atol=1e-12)
    # velocities are the derivative of the positions: central differences err by at most
    # dt^2 / 6 * max jerk = 1e-4 / 6 * (60 * 2 / 2 ** 3) = 2.5e-4
    np.testing.assert_allclose(np.gradient(X, 0.01, axis=0)[1:-1], Xd[1:-1], atol=3e-4)


def test_minimum_jerk_trajectory_steps_through_samples_and_holds_goal():
    mj = MinimumJerkTrajectory(1, execution_time=0.1, dt=0.01)
    mj.configure(start_y=[0.0], goal_y=[2.0])
    T, Y = mj.open_loop(run_t=0.2)
    assert len(T) == 21
    ys = [mj.step(np.zeros(1), np.zeros(1))[0][0] for _ in range(21)]
    np.testing.assert_allclose(ys, Y[:, 0])
    assert ys[-1] == 2.0


def test_toy_distribution_is_seeded_and_shaped():
    _T, Y = generate_1d_trajectory_distribution(5, 40, random_state=3)
    _T2, Y2 = generate_1d_trajectory_distribution(5, 40, random_state=3)
    assert Y.shape == (5, 40, 1)
    np.testing.assert_array_equal(Y, Y2)
    assert not np.allclose(Y[0], Y[1])
