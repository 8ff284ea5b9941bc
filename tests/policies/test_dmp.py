"""Behaviour of DMP and DMPWithFinalVelocity: the properties the papers promise."""

import numpy as np
import pytest

from mp_gym.errors import NotImitatedError
from mp_gym.policies import (
    DMP,
    CouplingTermObstacleAvoidance2D,
    CouplingTermPos1DToPos1D,
    DMPWithFinalVelocity,
    canonical_system_alpha,
    phase,
    time_grid,
)


def _demo(n_steps=201, tau=1.0):
    # zero velocity at both ends, so a DMP (which starts and ends at rest) can reproduce it
    T = np.linspace(0.0, tau, n_steps)
    s = T / tau
    Y = np.column_stack([np.sin(np.pi * s) ** 2 * 0.3, 10 * s**3 - 15 * s**4 + 6 * s**5,
                         -0.5 * (10 * s**3 - 15 * s**4 + 6 * s**5)
                         + 0.2 * np.sin(2 * np.pi * s) ** 2])
    return T, Y


def test_phase_law():
    alpha = canonical_system_alpha(0.01, 2.0, 0.0)
    assert phase(0.0, alpha, 2.0, 0.0) == 1.0
    assert phase(2.0, alpha, 2.0, 0.0) == pytest.approx(0.01, rel=1e-14)
    # exponential decay: z(t1 + t2) = z(t1) z(t2) for start 0
    z = phase(np.array([0.3, 0.5, 0.8]), alpha, 2.0, 0.0)
    assert z[2] == pytest.approx(z[0] * z[1], rel=1e-14)


def test_phase_accepts_integer_times_and_keeps_caller_array():
    T = np.arange(5)
    z = phase(T, 4.6, 4, 0)
    np.testing.assert_array_equal(T, np.arange(5))
    assert z.dtype == np.float64


@pytest.mark.parametrize("step_function", ["rk4", "euler"])
def test_zero_weights_converge_to_goal(step_function):
    dmp = DMP(2, execution_time=1.0, dt=0.01).set_weights(np.zeros(20))
    dmp.configure(start_y=[0.0, 1.0], goal_y=[1.0, -1.0])
    _T, Y = dmp.open_loop(run_t=3.0, step_function=step_function)
    # critically damped spring (alpha=25, beta=6.25): after 3 tau the error is ~1e-20 * e^...
    np.testing.assert_allclose(Y[-1], [1.0, -1.0], atol=1e-6)
    assert np.all(np.diff(Y[:, 0]) >= -1e-12)  # critically damped: no overshoot


@pytest.mark.parametrize("n_weights", [20, 50])
def test_reproduces_demonstration(n_weights):
    T, Y = _demo()
    dmp = DMP(3, execution_time=1.0, dt=0.005, n_weights_per_dim=n_weights).imitate(T, Y)
    T2, Y2 = dmp.open_loop()
    np.testing.assert_array_equal(T2, time_grid(1.0, 0.005))
    # function approximation with n RBFs of a smooth demo; measured ~3e-3 (20), ~1e-3 (50)
    assert np.abs(Y2 - Y).max() < (6e-3 if n_weights == 20 else 2e-3)


def test_generalises_to_new_start_and_goal():
    T, Y = _demo()
    dmp = DMP(3, dt=0.005, n_weights_per_dim=30).imitate(T, Y)
    new_goal = Y[-1] + np.array([0.2, -0.1, 0.3])
    new_start = Y[0] - 0.1
    dmp.configure(start_y=new_start, goal_y=new_goal)
    _, Y2 = dmp.open_loop()
    np.testing.assert_allclose(Y2[0], new_start)
    np.testing.assert_allclose(Y2[-1], new_goal, atol=2e-3)  # measured 3.5e-4 at t = tau


def test_rk4_is_more_accurate_than_euler():
    T, Y = _demo()
    fine = DMP(3, dt=0.01, n_weights_per_dim=20, int_dt=1e-5).imitate(T, Y)
    _, reference = fine.open_loop(step_function="euler")
    coarse = DMP(3, dt=0.01, n_weights_per_dim=20, int_dt=0.01).imitate(T, Y)
    _, Y_rk4 = coarse.open_loop(step_function="rk4")
    _, Y_euler = coarse.open_loop(step_function="euler")
    err_rk4 = np.abs(Y_rk4 - reference).max()
    err_euler = np.abs(Y_euler - reference).max()
    assert err_rk4 < err_euler / 50  # RK4 is 4th order, Euler 1st order at the same step


def test_temporal_scaling_keeps_shape():
    T, Y = _demo()
    dmp = DMP(3, dt=0.005, n_weights_per_dim=30).imitate(T, Y)
    _, Y1 = dmp.open_loop()
    weights = dmp.get_weights()
    dmp.execution_time_ = 2.0
    np.testing.assert_array_equal(dmp.get_weights(), weights)
    T2, Y2 = dmp.open_loop()
    assert T2[-1] == pytest.approx(2.0)
    # the same path at half speed: sample every second point; integration error only
    np.testing.assert_allclose(Y2[::2], Y1, atol=2e-3)


@pytest.mark.parametrize("cls", [DMP, DMPWithFinalVelocity])
@pytest.mark.parametrize("step_function", ["rk4", "euler"])
def test_stepwise_equals_open_loop(cls, step_function):
    T, Y = _demo()
    dmp = cls(3, dt=0.01, n_weights_per_dim=15).imitate(T, Y)
    T_open, Y_open = dmp.open_loop(step_function=step_function)
    dmp.reset()
    y, yd = dmp.start_y.copy(), dmp.start_yd.copy()
    Y_step = [y]
    for _ in range(len(T_open) - 1):
        y, yd = dmp.step(y, yd, step_function=step_function)
        Y_step.append(y)
    np.testing.assert_array_equal(np.array(Y_step), Y_open)  # same arithmetic, bit for bit
    assert dmp.t == T_open[-1]


@pytest.mark.parametrize(("execution_time", "dt", "expected"),
                         [(1.0, 0.01, 101), (1.0, 0.3, 5), (0.5, 0.1, 6), (0.999, 0.001, 1000)])
def test_sample_counts(execution_time, dt, expected):
    dmp = DMP(1, execution_time=execution_time, dt=dt).set_weights(np.zeros(10))
    T, Y = dmp.open_loop()
    assert len(T) == len(Y) == expected
    assert T[-1] == pytest.approx(execution_time, abs=1e-12)


def test_final_velocity_is_reached():
    T = np.linspace(0.0, 1.0, 201)
    Y = np.column_stack([T**2, np.sin(T)])  # final velocity (2, cos 1)
    dmp = DMPWithFinalVelocity(2, dt=0.001, n_weights_per_dim=30).imitate(T, Y)
    np.testing.assert_allclose(dmp.goal_yd, [2.0, np.cos(1.0)], atol=1e-2)  # one-sided diff
    _, Y2, Yd2 = dmp.open_loop(return_velocities=True)
    np.testing.assert_allclose(Y2[-1], Y[-1], atol=5e-3)
    np.testing.assert_allclose(Yd2[-1], dmp.goal_yd, atol=5e-3)  # forcing-term fit error at the end


def test_smooth_scaling_removes_the_jump_after_a_goal_change():
    T, Y = _demo()
    peaks = {}
    for smooth in (False, True):
        dmp = DMP(3, dt=0.001, n_weights_per_dim=30, smooth_scaling=smooth).imitate(T, Y)
        dmp.configure(goal_y=Y[-1] + 0.5)
        _, _, Yd = dmp.open_loop(return_velocities=True)
        peaks[smooth] = np.abs(np.diff(Yd, axis=0) / 0.001).max()
    assert peaks[True] < 0.5 * peaks[False]


def test_obstacle_avoidance_keeps_distance():
    dmp = DMP(2, execution_time=1.0, dt=0.01, n_weights_per_dim=10).set_weights(np.zeros(20))
    dmp.configure(start_y=[0.0, 0.0], goal_y=[1.0, 1.0])
    obstacle = np.array([0.5, 0.45])
    _, Y_free = dmp.open_loop()
    _, Y_avoid = dmp.open_loop(coupling_term=CouplingTermObstacleAvoidance2D(obstacle))
    d_free = np.linalg.norm(Y_free - obstacle, axis=1).min()
    d_avoid = np.linalg.norm(Y_avoid - obstacle, axis=1).min()
    assert d_avoid > 2 * d_free
    np.testing.assert_allclose(Y_avoid[-1], [1.0, 1.0], atol=0.05)


def test_coupling_offset_between_two_dimensions():
    dmp = DMP(2, execution_time=1.0, dt=0.01).set_weights(np.zeros(20))
    dmp.configure(start_y=[0.0, 0.0], goal_y=[1.0, 1.0])
    coupling = CouplingTermPos1DToPos1D(desired_distance=0.5, lf=(0.0, 1.0), k=1.0, c1=30.0,
                                        c2=100.0)
    _, Y = dmp.open_loop(run_t=2.0, coupling_term=coupling)
    # leader (dim 0) unaffected, follower keeps y1 - y0 close to 0.5 against its own goal
    np.testing.assert_allclose(Y[-1, 0], 1.0, atol=1e-3)
    assert abs((Y[-1, 1] - Y[-1, 0]) - 0.5) < 0.1


def test_p_gain_pushes_reference_ahead_of_a_lagging_robot():
    dmp = DMP(1, dt=0.01, p_gain=0.0).set_weights(np.zeros(10))
    dmp.configure(start_y=[0.0], goal_y=[1.0])
    gained = DMP(1, dt=0.01, p_gain=0.5).set_weights(np.zeros(10))
    gained.configure(start_y=[0.0], goal_y=[1.0])
    stuck = np.zeros(1)  # the robot does not move
    for _ in range(20):
        y_free, _ = dmp.step(stuck, stuck)
        y_gain, _ = gained.step(stuck, stuck)
    # the tracking term k_p (y - y_measured) / dt pushes the reference ahead of the lagging
    # robot (movement_primitives convention), so the gained reference is further along
    assert y_gain[0] > y_free[0]


def test_imitate_returns_self_and_never_touches_inputs():
    T, Y = _demo()
    T_copy, Y_copy = T.copy(), Y.copy()
    dmp = DMP(3)
    assert dmp.imitate(T, Y) is dmp
    np.testing.assert_array_equal(T, T_copy)
    np.testing.assert_array_equal(Y, Y_copy)
    goal = np.ones(3)
    dmp.configure(goal_y=goal)
    goal[0] = 5.0
    assert dmp.goal_y[0] == 1.0  # copied, not aliased


def test_integer_times():
    T = np.arange(0, 101)
    Y = (np.linspace(0, 1, 101) ** 2)[:, None]
    dmp = DMP(1, execution_time=100.0, dt=1.0).imitate(T, Y)
    assert np.isfinite(dmp.get_weights()).all()


def test_weights_round_trip():
    T, Y = _demo()
    dmp = DMP(3).imitate(T, Y)
    w = dmp.get_weights()
    assert w.shape == (dmp.n_weights,) == (30,)
    w[0] += 1.0  # a copy
    assert dmp.get_weights()[0] != w[0]
    dmp.set_weights(w)
    np.testing.assert_array_equal(dmp.get_weights(), w)


def test_new_dmp_is_a_spring_damper_towards_its_goal():
    # zero weights before imitate (movement_primitives' default): the transformation system
    # alone, tau^2 ydd = alpha (beta (g - y) - tau yd), critically damped for beta = alpha / 4
    dmp = DMP(2, execution_time=1.0, dt=0.001).configure(start_y=[0.0, 1.0], goal_y=[1.0, -1.0])
    np.testing.assert_array_equal(dmp.get_weights(), np.zeros(dmp.n_weights))
    T, Y = dmp.open_loop(run_t=2.0)
    # closed form of the critically damped system y(t) = g + (y0 - g)(1 + w t) e^{-w t}, w = 12.5
    w = 12.5
    exact = np.array([1.0, -1.0]) + np.array([-1.0, 2.0]) * ((1 + w * T) * np.exp(-w * T))[:, None]
    assert np.abs(Y - exact).max() < 1e-5  # RK4 at dt = 1 ms: measured 2e-8
    y, yd = dmp.reset().step(np.zeros(2), np.zeros(2))
    assert np.all(np.isfinite(y))
    assert issubclass(NotImitatedError, ValueError)


def test_set_weights_mid_rollout_is_seen_by_the_next_step():
    # the RK4 start-of-step cache must be dropped by set_weights
    rng = np.random.default_rng(5)
    a = DMP(2, dt=0.01).set_weights(rng.normal(size=20) * 50)
    b = DMP(2, dt=0.01).set_weights(a.get_weights())
    for d in (a, b):
        d.configure(start_y=[0.0, 0.0], goal_y=[1.0, 1.0])
    y = np.zeros(2)
    for _ in range(10):
        ya, _ = a.step(y, y)
        _yb, _ = b.step(y, y)
    new_weights = rng.normal(size=20) * 50
    a.set_weights(new_weights)
    ya, _ = a.step(y, y)
    # b evaluates every stage afresh: a fresh primitive at the same state and time
    fresh = DMP(2, dt=0.01).set_weights(new_weights)
    fresh.configure(start_y=[0.0, 0.0], goal_y=[1.0, 1.0])
    fresh.reset()
    fresh._kernel.current_y[...] = b._kernel.current_y
    fresh._kernel.current_yd[...] = b._kernel.current_yd
    fresh.t = b.t
    yf, _ = fresh.step(y, y)
    np.testing.assert_array_equal(ya, yf)
