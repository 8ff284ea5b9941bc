"""Differential tests of the Cartesian DMPs against movement-primitives 0.9.1.

Deliberate deviations (documented in the class docstrings), asserted here:
1. The position RK4 of CartesianDMP is the DMP core's (see test_dmp_compat.py): compared with
   ``step_function="euler"`` where both libraries integrate identically.
2. The old CartesianDMP's Cython quaternion step drifts from its own Python reference (by
   ~1e-2 on large rotations); mp_gym matches the Python reference.
3. CouplingTermDualCartesianTrajectory: mp_gym's clock is the primitive's time; the old one
   counts calls, so both agree only when ``int_dt == dt``. Outside the demonstrated times
   mp_gym holds the end poses (the old one extrapolates); orientation slerp vs component-wise
   linear interpolation agree to O(dt²).
4. Dual smooth scaling: the old library indexes ``beta_y`` with position indices, so the
   results agree only for scalar gains.
"""

import numpy as np
import pytest

mp = pytest.importorskip("movement_primitives", minversion="0.9.1")
from movement_primitives import dmp as old  # noqa: E402

import mp_gym.policies as new  # noqa: E402
from mp_gym.policies._pose import quaternion_exp  # noqa: E402

pytestmark = pytest.mark.compat


def _pose_demo(seed):
    rng = np.random.default_rng(seed)
    goal = np.hstack((rng.uniform(-0.3, 0.3, 3), quaternion_exp(rng.uniform(-1.2, 1.2, 3))))
    T, Y = new.minimum_jerk_pose_trajectory([0.1, 0, 0.2, 1, 0, 0, 0], goal, 1.0, 0.01)
    Y[:, :3] += 0.03 * np.sin(3 * T)[:, None]
    return T, Y


def _dual_demo():
    goal = np.hstack(([0.55, 0.05, 0.6], quaternion_exp(np.array([0.2, -0.3, 0.8]))))
    return new.panel_rotation_demo(0.5, [0.5, 0.0, 0.4, 1, 0, 0, 0], goal, 1.0, 0.01)


@pytest.mark.parametrize("seed", range(3))
@pytest.mark.parametrize("smooth_scaling", [False, True])
def test_cartesian_dmp_matches(seed, smooth_scaling):
    T, Y = _pose_demo(seed)
    o = old.CartesianDMP(execution_time=1.0, dt=0.01, smooth_scaling=smooth_scaling)
    o.imitate(T, Y)
    n = new.CartesianDMP(execution_time=1.0, dt=0.01, smooth_scaling=smooth_scaling)
    n.imitate(T, Y)
    # least squares solved directly vs through the normal equations: ~1e-10
    np.testing.assert_allclose(n.get_weights(), o.get_weights(), atol=1e-7)
    T_old, Y_old = o.open_loop(step_function="euler", quaternion_step_function="python")
    T_new, Y_new = n.open_loop(step_function="euler", quaternion_step_function="python")
    np.testing.assert_allclose(T_new, T_old, atol=1e-12)
    # identical equations and sub-steps; pytransform3d's arccos log: ~1e-10 per call
    np.testing.assert_allclose(Y_new, Y_old, atol=1e-7)


def test_cartesian_stepwise_matches():
    T, Y = _pose_demo(5)
    o = old.CartesianDMP(execution_time=1.0, dt=0.01)
    o.imitate(T, Y)
    n = new.CartesianDMP(execution_time=1.0, dt=0.01).imitate(T, Y)
    from movement_primitives.dmp._cartesian_dmp import CARTESIAN_DMP_STEP_FUNCTIONS
    from movement_primitives.dmp._dmp import DMP_STEP_FUNCTIONS

    yo, ydo = Y[0].copy(), np.zeros(6)
    yn, ydn = Y[0].copy(), np.zeros(6)
    n.reset()
    for _ in range(50):
        yo, ydo = o.step(yo, ydo, step_function=DMP_STEP_FUNCTIONS["euler"],
                         quaternion_step_function=CARTESIAN_DMP_STEP_FUNCTIONS["python"])
        yn, ydn = n.step(yn, ydn, step_function="euler")
    np.testing.assert_allclose(yn, yo, atol=1e-8)  # see test_cartesian_dmp_matches
    np.testing.assert_allclose(ydn, ydo, atol=1e-7)


def _dual_pair(**kwargs):
    T, Y = _dual_demo()
    o = old.DualCartesianDMP(execution_time=1.0, dt=0.01, **kwargs)
    o.imitate(T, Y)
    n = new.DualCartesianDMP(execution_time=1.0, dt=0.01, **kwargs).imitate(T, Y)
    return o, n, T, Y


def _couplings(T, Y):
    desired = new.poses_to_transforms(new.relative_pose(Y[0, :7], Y[0, 7:]))
    desired[:3, 3] += [0.02, -0.05, 0.0]
    return [
        (None, None),
        (old.CouplingTermDualCartesianDistance(0.45, (1.0, 0.5), c1=5.0),
         new.CouplingTermDualCartesianDistance(0.45, (1.0, 0.5), c1=5.0)),
        (old.CouplingTermDualCartesianPose(desired, (0.5, 1.0), c1=5.0, c2=50.0),
         new.CouplingTermDualCartesianPose(desired, (0.5, 1.0), c1=5.0, c2=50.0)),
        (old.CouplingTermDualCartesianPose(desired, (1.0, 1.0), couple_orientation=False),
         new.CouplingTermDualCartesianPose(desired, (1.0, 1.0), couple_orientation=False)),
    ]


@pytest.mark.parametrize("index", range(4))
@pytest.mark.parametrize("step_function", ["python", "cython"])
def test_dual_dmp_matches(index, step_function):
    o, n, T, Y = _dual_pair()
    np.testing.assert_allclose(n.get_weights(), o.get_weights(), atol=1e-7)
    c_old, c_new = _couplings(T, Y)[index]
    T_old, Y_old = o.open_loop(coupling_term=c_old, step_function=step_function)
    T_new, Y_new = n.open_loop(coupling_term=c_new, step_function=step_function)
    np.testing.assert_allclose(T_new, T_old, atol=1e-12)
    # identical Euler scheme; the old Cython step differs from its Python one by ~1e-13
    np.testing.assert_allclose(Y_new, Y_old, atol=1e-7)


def test_dual_couplings_evaluate_identically():
    T, Y = _dual_demo()
    rng = np.random.default_rng(0)
    for c_old, c_new in _couplings(T, Y)[1:]:
        for _ in range(20):
            y = Y[rng.integers(len(Y))].copy()
            y[[0, 1, 2, 7, 8, 9]] += rng.normal(size=6) * 0.05
            yd = rng.normal(size=12)
            for a, b in zip(c_new.coupling(y, yd), c_old.coupling(y, yd), strict=True):
                np.testing.assert_allclose(a, b, atol=1e-9)  # arccos log of pytransform3d


def test_trajectory_coupling_matches_when_int_dt_equals_dt():
    o, n, T, Y = _dual_pair(int_dt=0.01)
    offset = np.array([0.01, 0.0, -0.02, 0.0, 0.0, 0.0, 0.0])
    c_old = old.CouplingTermDualCartesianTrajectory(offset, (1.0, 1.0), 0.01, c1=5.0,
                                                    verbose=0)
    c_old.imitate(T, Y)
    c_new = new.CouplingTermDualCartesianTrajectory(offset, (1.0, 1.0), 0.01, c1=5.0,
                                                    verbose=0).imitate(T, Y)
    _, Y_old = o.open_loop(coupling_term=c_old, step_function="python")
    _, Y_new = n.open_loop(coupling_term=c_new, step_function="python")
    # slerp vs linear interpolation of quaternion components between 10 ms samples: O(dt²)
    np.testing.assert_allclose(Y_new, Y_old, atol=1e-6)


def test_trajectory_clock_deviation_when_int_dt_is_smaller():
    _, n, T, Y = _dual_pair(int_dt=0.001)
    c_new = new.CouplingTermDualCartesianTrajectory(np.zeros(7), (1.0, 1.0), 0.01,
                                                    verbose=0).imitate(T, Y)
    n.open_loop(coupling_term=c_new)
    assert c_new.t == pytest.approx(1.0)  # the old clock would read 10.0 (1000 calls)


def test_dual_smooth_scaling_agrees_only_for_scalar_gains():
    T, Y = _dual_demo()
    goal = Y[-1].copy()
    goal[[0, 7]] += 0.1
    results = []
    for beta in (6.25, np.linspace(4.0, 8.0, 12)):
        o = old.DualCartesianDMP(execution_time=1.0, dt=0.01, smooth_scaling=True, beta_y=beta)
        o.imitate(T, Y)
        o.configure(goal_y=goal)
        n = new.DualCartesianDMP(execution_time=1.0, dt=0.01, smooth_scaling=True,
                                 beta_y=beta).imitate(T, Y)
        n.configure(goal_y=goal)
        results.append(np.abs(n.open_loop()[1] - o.open_loop(step_function="python")[1]).max())
    assert results[0] < 1e-7  # same equations (see test_dual_dmp_matches)
    assert results[1] > 1e-4  # the old library's beta_y[position indices] on the velocity
