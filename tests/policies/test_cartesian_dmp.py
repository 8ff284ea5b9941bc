"""CartesianDMP: behaviour, kernel parity with the NumPy oracle, bad input."""

import numpy as np
import pytest
from oracles import cartesian_reference as ref

from mp_gym.policies import (
    DMP,
    CartesianDMP,
    CouplingTermDualCartesianDistance,
    CouplingTermObstacleAvoidance3D,
    minimum_jerk_pose_trajectory,
)
from mp_gym.policies._pose import quaternion_conjugate, quaternion_exp, quaternion_log
from mp_gym.policies._pose import quaternion_product as qmul

START = np.array([0.1, -0.2, 0.3, 1.0, 0.0, 0.0, 0.0])


def angle_between(Q1, Q2):
    return np.linalg.norm(quaternion_log(qmul(Q1, quaternion_conjugate(Q2))), axis=-1)


def demo(seed=0, execution_time=1.0, dt=0.01):
    rng = np.random.default_rng(seed)
    goal = np.hstack((START[:3] + rng.uniform(-0.3, 0.3, 3),
                      quaternion_exp(rng.uniform(-1.0, 1.0, 3))))
    T, Y = minimum_jerk_pose_trajectory(START, goal, execution_time, dt)
    Y[:, :3] += 0.02 * np.sin(2 * np.pi * T)[:, None]  # not a plain spring-damper shape
    return T, Y


def fitted(seed=0, **kwargs):
    T, Y = demo(seed)
    return CartesianDMP(execution_time=1.0, dt=0.01, **kwargs).imitate(T, Y), T, Y


@pytest.mark.parametrize("seed", range(3))
def test_reproduces_the_demonstration(seed):
    dmp, T, Y = fitted(seed, n_weights_per_dim=20)
    T2, Y2 = dmp.open_loop()
    np.testing.assert_allclose(T2, T, atol=1e-12)
    # 20 basis functions on a smooth 1 s movement: a few mm, a few mrad
    assert np.abs(Y2[:, :3] - Y[:, :3]).max() < 5e-3
    assert angle_between(Y2[:, 3:], Y[:, 3:]).max() < 1e-2


def test_quaternion_stays_unit_and_goal_is_reached():
    dmp, _, Y = fitted(1)
    dmp.dt_ = 0.001
    _, Y2 = dmp.open_loop(run_t=3.0)
    # renormalised after every sub-step: rounding only
    np.testing.assert_allclose(np.linalg.norm(Y2[:, 3:], axis=1), 1.0, atol=1e-12)
    # the spring-damper has converged three time constants after tau
    assert np.abs(Y2[-1, :3] - Y[-1, :3]).max() < 1e-4
    assert angle_between(Y2[-1, 3:], Y[-1, 3:]) < 1e-4


def test_sign_flips_in_the_demo_change_nothing():
    T, Y = demo(2)
    flipped = Y.copy()
    flipped[::3, 3:] *= -1.0
    a = CartesianDMP(execution_time=1.0, dt=0.01).imitate(T, Y)
    b = CartesianDMP(execution_time=1.0, dt=0.01).imitate(T, flipped)
    # the short-way logarithm is sign invariant; only rounding differs
    np.testing.assert_allclose(a.get_weights(), b.get_weights(), atol=1e-8)


@pytest.mark.parametrize("step_function", ["rk4", "euler", "cython"])
def test_stepwise_equals_open_loop(step_function):
    dmp, _, _ = fitted(3)
    _, Y, Yd = dmp.open_loop(step_function=step_function, return_velocities=True)
    dmp.reset()
    y, yd = dmp.start_y, dmp.start_yd
    rows = [y]
    for _ in range(len(Y) - 1):
        y, yd = dmp.step(y, yd, step_function=step_function)
        rows.append(y)
    np.testing.assert_array_equal(np.array(rows), Y)  # same compiled code, same times
    np.testing.assert_array_equal(yd, Yd[-1])


def test_position_is_the_dmp_core():
    dmp, T, Y = fitted(4)
    position = DMP(3, execution_time=1.0, dt=0.01).imitate(T, Y[:, :3])
    np.testing.assert_allclose(dmp.get_weights()[:30], position.get_weights(), atol=1e-12)
    obstacle = CouplingTermObstacleAvoidance3D(Y[50, :3] + 0.01)
    for sf in ("rk4", "euler"):
        _, Yc = dmp.open_loop(coupling_term=obstacle, step_function=sf)
        _, Yp = position.open_loop(coupling_term=obstacle, step_function=sf)
        # same kernel code: identical up to the weights' rounding
        np.testing.assert_allclose(Yc[:, :3], Yp, atol=1e-10)


@pytest.mark.parametrize("seed", range(6))
@pytest.mark.parametrize("smooth_scaling", [False, True])
def test_orientation_matches_the_numpy_reference(seed, smooth_scaling):
    rng = np.random.default_rng(seed)
    dmp = CartesianDMP(execution_time=0.7, dt=0.01, int_dt=0.003, n_weights_per_dim=6,
                       smooth_scaling=smooth_scaling, alpha_y=rng.uniform(10, 30, 6),
                       beta_y=rng.uniform(3, 8, 6))
    dmp.set_weights(rng.normal(size=36) * 50)
    start = np.hstack((rng.normal(size=3), quaternion_exp(rng.normal(size=3))))
    goal = np.hstack((rng.normal(size=3), quaternion_exp(rng.normal(size=3))))
    dmp.configure(start_y=start, goal_y=goal)
    T, Y, Yd = dmp.open_loop(run_t=0.5, step_function="euler", return_velocities=True)
    p = ref.Params(1, dmp.forcing_term.weights_, dmp.start_y, dmp.goal_y, 0.7, dmp.alpha_y,
                   dmp.beta_y, smooth_scaling)
    y, yd = dmp.start_y, np.zeros(6)
    for i in range(1, len(T)):
        y, yd = ref.euler_step(p, T[i - 1], T[i], 0.003, y, yd)
        # 50 steps of 4 sub-steps; pytransform3d's arccos log costs ~1e-10 per call
        np.testing.assert_allclose(Y[i], y, atol=1e-8)
        np.testing.assert_allclose(Yd[i], yd, atol=1e-7)


def test_temporal_scaling_keeps_the_weights():
    dmp, _, _ = fitted(5)
    _, Y1 = dmp.open_loop()
    weights = dmp.get_weights()
    dmp.execution_time_ = 2.0
    _, Y2 = dmp.open_loop()
    np.testing.assert_array_equal(dmp.get_weights(), weights)
    assert Y2.shape == (201, 7)
    # the same path at half speed; Euler/RK4 discretisation differs: ~1e-3
    np.testing.assert_allclose(Y2[::2, :3], Y1[:, :3], atol=2e-3)
    assert angle_between(Y2[::2, 3:], Y1[:, 3:]).max() < 5e-3


def test_smooth_scaling_reduces_the_peak_acceleration_after_a_goal_change():
    peaks = []
    for smooth in (False, True):
        dmp, _, Y = fitted(6, smooth_scaling=smooth)
        goal = Y[-1].copy()
        goal[:3] += 0.3
        goal[3:] = qmul(quaternion_exp(np.array([0.0, 0.0, 0.5])), goal[3:])
        dmp.configure(goal_y=goal)
        _, _, Yd = dmp.open_loop(return_velocities=True)
        peaks.append(np.abs(np.diff(Yd, axis=0) / 0.01).max(axis=0))
    assert np.all(peaks[1] < peaks[0])


def test_batch_open_loop_equals_individual_rollouts():
    dmp, _, Y = fitted(7)
    rng = np.random.default_rng(7)
    W = dmp.get_weights() + rng.normal(size=(4, dmp.n_weights))
    goals = np.tile(Y[-1], (4, 1))
    goals[:, :3] += rng.normal(size=(4, 3)) * 0.1
    taus = np.array([0.8, 1.0, 1.1, 1.0])
    _, Yb = dmp.open_loop_batch(W, goals, taus, run_t=1.0, n_threads=2)
    for i in range(4):
        dmp.set_weights(W[i])
        dmp.configure(goal_y=goals[i])
        dmp.execution_time_ = taus[i]
        _, Yi = dmp.open_loop(run_t=1.0)
        np.testing.assert_array_equal(Yb[i], Yi)


def test_weights_api():
    dmp = CartesianDMP(n_weights_per_dim=7)
    assert dmp.n_weights == 42
    np.testing.assert_array_equal(dmp.get_weights(), np.zeros(42))  # zero before imitate
    _, Y = dmp.open_loop()  # a spring-damper: stays at start == goal
    np.testing.assert_allclose(Y, np.tile(dmp.start_y, (len(Y), 1)), atol=1e-12)
    dmp.set_weights(np.arange(42.0))
    np.testing.assert_array_equal(dmp.get_weights(), np.arange(42.0))
    # compatibility views of the old library's two forcing terms
    np.testing.assert_array_equal(dmp.forcing_term_rot.weights_.ravel(), np.arange(21.0, 42.0))
    dmp.forcing_term_pos.weights_[0, 0] = -1.0
    assert dmp.get_weights()[0] == -1.0


@pytest.mark.parametrize(
    ("call", "match"),
    [
        (lambda d: d.configure(goal_y=np.zeros(7)), r"goal_y\[3:7\].*zero quaternion"),
        (lambda d: d.configure(start_y=[0, 0, 0, 2.0, 0, 0, 0]), r"start_y\[3:7\].*unit"),
        (lambda d: d.configure(goal_y=np.r_[np.nan, 0, 0, 1, 0, 0, 0]), "goal_y.*finite"),
        (lambda d: d.step(np.zeros(14), np.zeros(12)), r"last_y.*\(7,\)"),
        (lambda d: d.step(np.r_[0, 0, 0, 0.0, 0, 0, 0], np.zeros(6)), r"last_y\[3:7\]"),
        (lambda d: d.step(START, np.zeros(6), step_function="rk5"), "'rk4', 'euler'.*'python'"),
        (lambda d: d.open_loop(quaternion_step_function="fast"), "quaternion_step_function"),
        (lambda d: d.imitate(np.linspace(0, 1, 5), np.zeros((5, 7))), r"Y\[:, 3:7\]"),
        (lambda d: d.open_loop(coupling_term=CouplingTermDualCartesianDistance(0.1, (1, 1))),
         "3-D position"),
        (lambda d: d.open_loop_batch(np.zeros((2, 5))), r"weights.*\(n, 60\)"),
    ],
)
def test_bad_input_raises_value_errors(call, match):
    dmp = CartesianDMP().set_weights(np.zeros(60))
    dmp.configure(start_y=START, goal_y=START)
    with pytest.raises(ValueError, match=match):
        call(dmp)
