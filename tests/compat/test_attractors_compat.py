"""Spring-dampers, state-following DMP and data helpers against movement-primitives 0.9.1.

Deliberate deviations: ``generate_minimum_jerk`` is the closed-form quintic (the old one
re-plans iteratively and reaches the goal one step early; ``replanned_minimum_jerk`` and
``MinimumJerkTrajectory`` give the old planner's samples); the StateFollowingDMP returns
copies from ``step`` (the old one returned its own arrays) and implements ``imitate`` and
``get_weights``.
"""

import numpy as np
import pytest

pytest.importorskip("movement_primitives", minversion="0.9.1")
import movement_primitives.data as old_data
import movement_primitives.dmp as old_dmp
import movement_primitives.minimum_jerk_trajectory as old_mjt
import movement_primitives.spring_damper as old_sd
import pytransform3d.rotations as pr

import mp_gym.compat.movement_primitives.minimum_jerk_trajectory as compat_mjt
import mp_gym.policies as new

pytestmark = pytest.mark.compat


@pytest.mark.parametrize("k", [1.0, 25.0, 100.0])
def test_spring_damper_identical(k):
    a, b = new.SpringDamper(3, k=k), old_sd.SpringDamper(3, k=k)
    for x in (a, b):
        x.configure(start_y=np.zeros(3), goal_y=np.array([1.0, -2.0, 0.5]))
    _, Ya = a.open_loop(run_t=2.0)
    _, Yb = b.open_loop(run_t=2.0)
    np.testing.assert_allclose(Ya, Yb, atol=1e-12)  # identical Euler arithmetic


def test_orientation_spring_damper_identical():
    goal = pr.quaternion_from_axis_angle([1.0, 2.0, 3.0, 2.5])
    a, b = new.SpringDamperOrientation(k=9.0), old_sd.SpringDamperOrientation(k=9.0)
    for x in (a, b):
        x.configure(start_y=np.array([1.0, 0.0, 0.0, 0.0]), goal_y=goal)
    _, Qa = a.open_loop(run_t=2.0)
    _, Qb = b.open_loop(run_t=2.0)
    np.testing.assert_allclose(Qa, Qb, atol=1e-12)


@pytest.mark.parametrize("seed", range(3))
def test_state_following_identical(seed):
    rng = np.random.default_rng(seed)
    V = rng.normal(size=(8, 2))
    a = new.StateFollowingDMP(2, 1.5, n_viapoints=8).set_weights(V.T.ravel())
    b = old_dmp.StateFollowingDMP(2, 1.5, n_viapoints=8)
    b.forcing_term.viapoints[:] = V
    for x in (a, b):
        x.configure(start_y=np.zeros(2), goal_y=np.ones(2))
    _, Ya = a.open_loop()
    _, Yb = b.open_loop()
    np.testing.assert_allclose(Ya, Yb[: len(Ya)], atol=1e-12)


def test_toy_distribution_identical():
    Ta, Ya = new.generate_1d_trajectory_distribution(
        4, 30, random_state=np.random.RandomState(7))
    Tb, Yb = old_data.generate_1d_trajectory_distribution(
        4, 30, random_state=np.random.RandomState(7))
    np.testing.assert_array_equal(Ta, Tb)
    np.testing.assert_allclose(Ya, Yb, rtol=1e-12)


def test_minimum_jerk_close_to_old():
    Xa, _, _ = new.generate_minimum_jerk([0.0], [1.0], 1.0, 0.01)
    Xb, _, _ = old_data.generate_minimum_jerk(np.zeros(1), np.ones(1), 1.0, 0.01)
    assert Xa.shape == Xb.shape
    # the old re-planning reaches the goal one step early: at most one step of progress
    assert np.abs(Xa - Xb).max() < 0.03
    assert Xa[-1, 0] == 1.0


# cases where the old planner's last approach step is not skipped by round-off of
# tau - i * dt (there mp_gym reaches the goal and the old planner stops short of it)
_PLANNER_CASES = [
    ([0.0, 1.0], [1.0, -1.0], 1.0, 0.01),
    ([0.0], [1.0], 0.5, 0.03),
    ([0.5, -0.2, 3.0], [-1.0, 2.0, 3.5], 1.7, 0.02),
]


@pytest.mark.parametrize("start, goal, tau, dt", _PLANNER_CASES)
def test_replanned_minimum_jerk_reproduces_the_old_planner(start, goal, tau, dt):
    new_out = new.replanned_minimum_jerk(start, goal, tau, dt)
    old_out = old_data.generate_minimum_jerk(np.array(start), np.array(goal), tau, dt)
    # the same recursion in a different arrangement: positions and velocities agree to
    # round-off; accelerations divide by the last horizon h = dt, so 1e-9 relative to 1/dt^2
    for a, b, atol in zip(new_out, old_out, (1e-12, 1e-10, 1e-9 / dt**2), strict=True):
        assert a.shape == b.shape
        np.testing.assert_allclose(a, b, atol=atol)


def test_replanned_minimum_jerk_reaches_the_goal_where_the_old_planner_stops_short():
    # 1.0 - 9 * 0.1 < 0.1 by round-off: the old planner skips its last approach step
    X, Xd, _ = new.replanned_minimum_jerk([1.0], [2.0], 1.0, 0.1)
    Xo, _, _ = old_data.generate_minimum_jerk(np.ones(1), 2.0 * np.ones(1), 1.0, 0.1)
    assert abs(Xo[-1, 0] - 2.0) > 1e-2
    np.testing.assert_allclose(X[-1], 2.0, atol=1e-12)
    np.testing.assert_allclose(Xd[-1], 0.0, atol=1e-9)
    np.testing.assert_allclose(X[:-2], Xo[:-2], atol=1e-12)  # the same up to that step


@pytest.mark.parametrize("cls", [new.MinimumJerkTrajectory, compat_mjt.MinimumJerkTrajectory])
@pytest.mark.parametrize("start, goal, tau, dt", _PLANNER_CASES)
def test_minimum_jerk_trajectory_steps_like_the_old_one(cls, start, goal, tau, dt):
    n = len(start)
    a, b = cls(n, tau, dt), old_mjt.MinimumJerkTrajectory(n, tau, dt)
    for x in (a, b):
        x.configure(start_y=np.array(start), goal_y=np.array(goal))
    n_steps = 1 + int(tau / dt)  # the old class indexes past its samples after that
    first = n_steps // 2
    y, yd = np.zeros(n), np.zeros(n)
    # step through in two chunks, then again after reset (the measured state is ignored)
    for chunks in ((first, n_steps - first), (n_steps,)):
        for k in chunks:
            ya, yda = a.n_steps_open_loop(y, yd, k)
            yb, ydb = b.n_steps_open_loop(y, yd, k)
            np.testing.assert_allclose(ya, yb, atol=1e-12)
            np.testing.assert_allclose(yda, ydb, atol=1e-10)
        a.reset()
        b.reset()


def test_minimum_jerk_trajectory_peak_velocity_is_the_old_planners():
    a = new.MinimumJerkTrajectory(1, 1.0, 0.01).configure(start_y=[0.0], goal_y=[1.0])
    _, yd = a.n_steps_open_loop(np.zeros(1), np.zeros(1), 50)
    # the sample at t = 0.49: the exact quintic has 1.8735 there, the one-step-short horizon
    # of the old planner runs ahead of it
    _, Xd, _ = new.generate_minimum_jerk([0.0], [1.0], 1.0, 0.01)
    assert abs(Xd[49, 0] - 1.8735) < 1e-4
    assert 1.89 < yd[0] < 1.91
