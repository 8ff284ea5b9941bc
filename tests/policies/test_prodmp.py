"""ProDMP: closed form vs the integrated DMP, imitation, smooth start, distributions."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from mp_gym.errors import NotImitatedError
from mp_gym.policies import ProDMP

T = np.linspace(0.0, 1.0, 101)


def _min_jerk(scale):
    return (10 * T**3 - 15 * T**4 + 6 * T**5)[:, None] * scale


def test_closed_form_matches_integrated_dmp():
    dmp_module = pytest.importorskip("mp_gym.policies._dmp")
    prodmp = ProDMP(2, n_weights_per_dim=20)
    w = np.random.default_rng(0).normal(size=prodmp.n_weights) * 50
    theta = w.reshape(2, 21)
    dmp = dmp_module.DMP(2, execution_time=1.0, dt=0.001, n_weights_per_dim=20, int_dt=0.0001)
    dmp.set_weights(theta[:, :20].ravel())
    dmp.configure(start_y=np.array([0.1, 0.2]), start_yd=np.array([1.0, -1.0]),
                  goal_y=theta[:, 20])
    T_dmp, Y_dmp = dmp.open_loop()
    Y, _ = prodmp.trajectory_from_weights(T_dmp, w, [0.1, 0.2], [1.0, -1.0])
    # same ODE; the DMP integrates numerically (measured 1.8e-8 on values up to 76), the
    # closed form uses Simpson's rule with 2000 steps
    assert_allclose(Y, Y_dmp, atol=1e-6 * np.abs(Y).max())


def test_reproduces_demonstrations_generated_by_the_model():
    prodmp = ProDMP(2, n_weights_per_dim=12)
    rng = np.random.default_rng(1)
    true = rng.normal(size=(4, prodmp.n_weights)) * 20
    Ys = np.stack([prodmp.trajectory_from_weights(T, w, [0.0, 0.5], [0.0, 0.0])[0]
                   for w in true])
    fitted = ProDMP(2, n_weights_per_dim=12).imitate(T, Ys)
    # in-model demos: the fit is exact except for the start velocity, estimated by a
    # second-order finite difference of a start with large accelerations (f(z=1) is the
    # largest forcing); measured 8e-4 relative (trajectories) and 4e-4 (mean)
    for Y in Ys:
        theta, yd_0 = fitted._fit_single(Y, T)
        assert_allclose(fitted.trajectory_from_weights(T, theta, Y[0], yd_0)[0], Y,
                        atol=2e-3 * np.abs(Y).max())
    assert_allclose(fitted.mean_trajectory(T), Ys.mean(axis=0), atol=1e-3 * np.abs(Ys).max())


def test_reproduces_smooth_demonstrations():
    Ys = np.stack([_min_jerk(np.array([a, -a])) for a in (0.8, 1.0, 1.2)])
    prodmp = ProDMP(2, n_weights_per_dim=20).imitate(T, Ys)
    # 20 basis functions on a minimum-jerk profile: measured 8e-4
    assert_allclose(prodmp.mean_trajectory(T), Ys.mean(axis=0), atol=2e-3)
    assert_allclose(prodmp.weight_mean_[[20, 41]], [1.0, -1.0], atol=1e-2)  # the goals
    S = prodmp.sample_trajectories(T, 2000, np.random.default_rng(2))
    # Monte Carlo with 2000 samples: the std of the end point (0.16) to ~2%, plus fit error
    assert_allclose(S.std(axis=0)[-1], Ys.std(axis=0)[-1], rtol=0.1)


def test_starts_smoothly_from_any_state():
    prodmp = ProDMP(1, n_weights_per_dim=8)
    w = np.random.default_rng(3).normal(size=prodmp.n_weights) * 30
    Y, Yd = prodmp.trajectory_from_weights(T, w, [0.3], [-2.0], start_t=0.0)
    assert_allclose(Y[0], [0.3], atol=1e-14)  # boundary condition solved exactly
    assert_allclose(Yd[0], [-2.0], atol=1e-12)
    # replanning at t_b from the state on the trajectory continues the same trajectory
    k = 40
    Y2, Yd2 = prodmp.trajectory_from_weights(T[k:], w, Y[k], Yd[k], start_t=T[k])
    assert_allclose(Y2, Y[k:], atol=1e-12)  # round-off of the 2x2 boundary solve
    assert_allclose(Yd2, Yd[k:], atol=1e-10)
    # replanning from a perturbed state: position and velocity are continuous at t_b
    Y3, Yd3 = prodmp.trajectory_from_weights(T[k:], w, Y[k] + 0.1, Yd[k] - 1.0, start_t=T[k])
    assert_allclose([Y3[0, 0], Yd3[0, 0]], [Y[k, 0] + 0.1, Yd[k, 0] - 1.0], atol=1e-12)


def test_velocities_are_derivatives():
    prodmp = ProDMP(1, n_weights_per_dim=8)
    w = np.random.default_rng(4).normal(size=prodmp.n_weights) * 10
    Tf = np.linspace(0.0, 1.5, 30001)
    Y, Yd = prodmp.trajectory_from_weights(Tf, w, [0.0], [0.5])
    fd = np.gradient(Y[:, 0], Tf)
    # central differences with dt = 5e-5: error ~ dt^2 |y'''| / 6 ~ 1e-6 relative
    assert_allclose(fd[1:-1], Yd[1:-1, 0], atol=1e-4 * np.abs(Yd).max())


def test_variance_is_zero_at_the_given_start():
    Ys = np.stack([_min_jerk(np.array([a])) for a in (0.5, 1.0, 1.5)])
    prodmp = ProDMP(1, n_weights_per_dim=6).imitate(T, Ys)
    var = prodmp.var_trajectory(T)
    assert var[0, 0] < 1e-20 and var[-1, 0] > 1e-3
    var_late = prodmp.var_trajectory(T, start_t=0.5)
    assert var_late[50, 0] < 1e-20


def test_open_loop_and_weights_interface():
    prodmp = ProDMP._example(np.random.default_rng(5))
    T_ol, Y = prodmp.open_loop()
    assert T_ol.shape == (101,) and Y.shape == (101, 2)
    w = prodmp.get_weights()
    w[0] += 1.0
    assert prodmp.set_weights(w) is prodmp  # fluent, like the DMP family's set_weights
    assert np.array_equal(prodmp.get_weights(), w)


def test_errors():
    with pytest.raises(ValueError, match="critical damping"):
        ProDMP(1, alpha_y=25.0, beta_y=5.0)
    with pytest.raises(NotImitatedError):
        ProDMP(1).mean_trajectory(T)
    with pytest.raises(ValueError, match="start_y"):
        ProDMP._example(np.random.default_rng(6)).mean_trajectory(T, start_y=[0.0])
    with pytest.raises(ValueError, match="times >= 0"):
        ProDMP._example(np.random.default_rng(6)).var_trajectory(-T)


def test_condition_on_via_point_passes_through_it():
    Ys = np.stack([_min_jerk(np.array([a, 2 * a])) for a in (0.6, 1.0, 1.4)])
    prodmp = ProDMP(2, n_weights_per_dim=8).imitate(T, Ys)
    via = np.array([0.9, 1.5])
    cond = prodmp.condition_position(via, t=0.7)
    k = 70  # T[70] == 0.7
    # zero observation noise: exact up to round-off of a 2x2 Cholesky solve
    assert_allclose(cond.mean_trajectory(T)[k], via, atol=1e-9)
    assert np.all(cond.var_trajectory(T)[k] < 1e-12)
    assert np.all(cond.var_trajectory(T)[-1] < prodmp.var_trajectory(T)[-1])
    # the start is unchanged: still exactly the given state
    assert_allclose(cond.mean_trajectory(T)[0], prodmp.start_y_, atol=1e-14)
    # a different start state is honoured by the conditioning
    cond2 = prodmp.condition_position(via, t=0.7, start_y=[0.2, 0.1])
    assert_allclose(cond2.mean_trajectory(T, start_y=[0.2, 0.1])[k], via, atol=1e-9)
    # with observation noise the update is a compromise; the demos make the two dimensions
    # perfectly correlated (y_1 = 2 y_0), so a consistent via-point is reached to ~noise
    cond3 = prodmp.condition_position([0.9, 1.8], y_cov=1e-6, t=0.7)
    assert_allclose(cond3.mean_trajectory(T)[k], [0.9, 1.8], atol=1e-4)
