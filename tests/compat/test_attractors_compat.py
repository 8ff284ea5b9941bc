"""Spring-dampers, state-following DMP and data helpers against movement-primitives 0.9.1.

Deliberate deviations: ``generate_minimum_jerk`` is the closed-form quintic (the old one
re-plans iteratively and reaches the goal one step early); the StateFollowingDMP returns
copies from ``step`` (the old one returned its own arrays) and implements ``imitate`` and
``get_weights``.
"""

import numpy as np
import pytest

pytest.importorskip("movement_primitives", minversion="0.9.1")
import movement_primitives.data as old_data
import movement_primitives.dmp as old_dmp
import movement_primitives.spring_damper as old_sd
import pytransform3d.rotations as pr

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
