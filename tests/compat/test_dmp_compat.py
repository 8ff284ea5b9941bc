"""Differential tests against movement-primitives 0.9.1 (the library mp_gym replaces).

Every deliberate deviation is asserted here and listed in docs/compatibility.md:
1. RK4 evaluates the forcing term at the stage times t0, t0 + h/2, t1; the old library uses
   t1, t1 + h/2, t1 + h (one step late). mp_gym is closer to the exact solution.
2. Imitation solves the least-squares problem directly instead of through a pseudo-inverse
   of the normal equations (better conditioned); trajectories agree to round-off of the
   regression. DMPWithFinalVelocity uses central differences (the old one forward ones).
3. DMPWithFinalVelocity keeps the moving goal until t = tau within round-off of the
   accumulated step times (the old one drops it on the last step, a velocity jump).
"""

import math

import numpy as np
import pytest

mp = pytest.importorskip("movement_primitives", minversion="0.9.1")
from movement_primitives import dmp as old  # noqa: E402

import mp_gym.policies as new  # noqa: E402

pytestmark = pytest.mark.compat


def _demo(n_dims=3, n_steps=101):
    T = np.linspace(0.0, 1.0, n_steps)
    s = 10 * T**3 - 15 * T**4 + 6 * T**5
    Y = np.column_stack([np.sin(np.pi * T * (d + 1)) ** 2 * 0.2 + s * (d - 1)
                         for d in range(n_dims)])
    return T, Y


def _pair(cls_name="DMP", n_dims=3, **kwargs):
    T, Y = _demo(n_dims)
    o = getattr(old, cls_name)(n_dims, **kwargs)
    o.imitate(T, Y)
    n = getattr(new, cls_name)(n_dims, **kwargs).imitate(T, Y)
    return o, n, T, Y


def test_canonical_system_and_basis_identical():
    assert new.canonical_system_alpha(0.01, 2.0, 0.5) == old.canonical_system_alpha(0.01, 2.0, 0.5)
    T = np.linspace(0, 2, 17)
    np.testing.assert_allclose(new.phase(T, 4.6, 2.0, 0.0), old.phase(T, 4.6, 2.0, 0.0),
                               rtol=1e-15)
    from movement_primitives.dmp._forcing_term import ForcingTerm

    fo = ForcingTerm(3, 12, 1.0, 0.0, 0.8, 4.6)
    fn = new.ForcingTerm(3, 12, 1.0, 0.0, 0.8, 4.6)
    np.testing.assert_allclose(fn.centers, fo.centers, rtol=1e-14)
    np.testing.assert_allclose(fn.widths, fo.widths, rtol=1e-12)
    np.testing.assert_allclose(fn.design_matrix(T), fo.design_matrix(T), rtol=1e-12)


@pytest.mark.parametrize("smooth_scaling", [False, True])
def test_euler_rollout_identical_for_the_same_weights(smooth_scaling):
    o, n, _, _ = _pair(smooth_scaling=smooth_scaling, n_weights_per_dim=15)
    n.set_weights(o.get_weights())
    for goal in (o.goal_y, o.goal_y + np.array([0.3, -0.2, 0.1])):
        o.configure(goal_y=goal.copy())
        n.configure(goal_y=goal)
        To, Yo = o.open_loop(step_function="euler")
        Tn, Yn = n.open_loop(step_function="euler")
        np.testing.assert_allclose(Tn, To, atol=1e-12)
        np.testing.assert_allclose(Yn, Yo, atol=1e-10)  # same Euler arithmetic, round-off only


def test_stepwise_euler_identical_with_p_gain():
    o, n, _, _ = _pair(p_gain=0.2)
    n.set_weights(o.get_weights())
    rng = np.random.default_rng(3)
    y_o = o.start_y.copy()
    yd = np.zeros(3)
    for _ in range(50):
        measured = y_o + rng.normal(scale=1e-3, size=3)
        y_o, _ = o.step(measured, yd, step_function="euler")
        y_n, _ = n.step(measured, yd, step_function="euler")
        np.testing.assert_allclose(y_n, y_o, atol=1e-10)


def test_rk4_deviation_is_the_old_one_step_phase_shift():
    o, n, _, _ = _pair()
    n.set_weights(o.get_weights())
    _, Y_old = o.open_loop(step_function="rk4")
    _, Y_new = n.open_loop(step_function="rk4")
    fine = new.DMP(3, int_dt=1e-5).set_weights(o.get_weights())
    fine.configure(start_y=o.start_y, goal_y=o.goal_y)
    _, Y_exact = fine.open_loop(step_function="euler")
    err_new = np.abs(Y_new - Y_exact).max()
    err_old = np.abs(Y_old - Y_exact).max()
    assert err_new < 1e-4  # Euler at int_dt=1e-5 is itself only accurate to ~1e-5
    assert err_old > 10 * err_new


def test_imitation_agrees_with_old_trajectories():
    o, n, _T, _Y = _pair(n_weights_per_dim=20)
    _, Yo = o.open_loop(step_function="euler")
    _, Yn = n.open_loop(step_function="euler")
    np.testing.assert_allclose(Yn, Yo, atol=1e-6)  # deviation 2: regression round-off only


def test_final_velocity_rollout_identical_for_the_same_weights():
    o, n, _, _ = _pair("DMPWithFinalVelocity", n_weights_per_dim=10)
    n.set_weights(o.get_weights())
    n.configure(start_yd=o.start_yd, start_ydd=o.start_ydd, goal_yd=o.goal_yd,
                goal_ydd=o.goal_ydd)
    _, Yo = o.open_loop()
    _, Yn = n.open_loop()
    # deviation 3 changes only the last sample
    np.testing.assert_allclose(Yn[:-1], Yo[:-1], atol=1e-10)


@pytest.mark.parametrize("seed", range(10))
def test_coupling_terms_identical(seed):
    rng = np.random.default_rng(seed)
    o2, y2, yd2 = rng.normal(size=(3, 2))
    o3, y3, yd3 = rng.normal(size=(3, 3))
    cases = [
        (old.CouplingTermObstacleAvoidance2D(o2), new.CouplingTermObstacleAvoidance2D(o2),
         y2, yd2),
        (old.CouplingTermObstacleAvoidance3D(o3), new.CouplingTermObstacleAvoidance3D(o3),
         y3, yd3),
        (old.CouplingTermPos1DToPos1D(0.3, [1.0, 0.5]), new.CouplingTermPos1DToPos1D(0.3, [1, 0.5]),
         y2, yd2),
        (old.CouplingTermPos3DToPos3D(o3, [0.5, 1.0]), new.CouplingTermPos3DToPos3D(o3, [0.5, 1]),
         rng.normal(size=6), rng.normal(size=6)),
    ]
    for o_term, n_term, y, yd in cases:
        for a, b in zip(n_term.coupling(y, yd), o_term.coupling(y.copy(), yd.copy()), strict=True):
            np.testing.assert_allclose(a, np.broadcast_to(b, a.shape), rtol=1e-12, atol=1e-12)


def test_batched_obstacle_acceleration_identical():
    rng = np.random.default_rng(0)
    Y, Yd = rng.normal(size=(2, 4, 5, 2))
    obstacle = rng.normal(size=2)
    np.testing.assert_allclose(
        new.obstacle_avoidance_acceleration_2d(Y, Yd, obstacle),
        old.obstacle_avoidance_acceleration_2d(Y, Yd, obstacle), rtol=1e-12, atol=1e-12)
    y, yd = rng.normal(size=(2, 3))
    np.testing.assert_allclose(
        new.obstacle_avoidance_acceleration_3d(y, yd, np.zeros(3)),
        old.obstacle_avoidance_acceleration_3d(y, yd, np.zeros(3)), rtol=1e-12, atol=1e-12)


def test_obstacle_avoidance_rollout_identical():
    o = old.DMP(2, n_weights_per_dim=10)
    n = new.DMP(2, n_weights_per_dim=10).set_weights(np.zeros(20))
    for d in (o, n):
        d.configure(start_y=np.zeros(2), goal_y=np.ones(2))
    obstacle = np.array([0.45, 0.5])
    _, Yo = o.open_loop(coupling_term=old.CouplingTermObstacleAvoidance2D(obstacle),
                        step_function="euler")
    _, Yn = n.open_loop(coupling_term=new.CouplingTermObstacleAvoidance2D(obstacle),
                        step_function="euler")
    np.testing.assert_allclose(Yn, Yo, atol=1e-9)


def test_step_function_names_and_defaults():
    for name in ("rk4", "euler", "rk4-cython", "euler-cython"):
        assert name in new.DMP_STEP_FUNCTIONS
    with pytest.raises(ValueError, match="'rk4'"):
        new.DMP(1).set_weights(np.zeros(10)).open_loop(step_function="rk5")


def test_constructor_defaults_match():
    import inspect

    for name in ("DMP", "DMPWithFinalVelocity"):
        po = inspect.signature(getattr(old, name)).parameters
        pn = inspect.signature(getattr(new, name)).parameters
        assert list(pn) == list(po)
        for key in po:
            assert pn[key].default == po[key].default or (
                isinstance(po[key].default, float) and math.isclose(pn[key].default,
                                                                    po[key].default))
