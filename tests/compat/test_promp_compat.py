"""Differential tests of ProMP against movement-primitives 0.9.1."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from mp_gym.policies import ProMP, via_points

mp_promp = pytest.importorskip("movement_primitives.promp")

pytestmark = pytest.mark.compat


def _demos(seed, n_demos, n_steps, n_dims):
    rng = np.random.default_rng(seed)
    T = np.linspace(0.0, 1.0, n_steps)
    amp = rng.uniform(0.5, 1.5, (n_demos, 1, n_dims))
    noise = 0.02 * rng.standard_normal((n_demos, n_steps, n_dims)).cumsum(axis=1)
    return T, amp * np.sin(np.pi * T)[None, :, None] + noise


def _random_distribution(seed, n):
    rng = np.random.default_rng(seed)
    A = rng.standard_normal((n, n))
    return rng.standard_normal(n), A @ A.T / n


@pytest.mark.parametrize(("n_dims", "n_weights"), [(1, 10), (2, 8), (3, 15)])
def test_imitate_matches(n_dims, n_weights):
    T, Ys = _demos(n_dims, 12, 41, n_dims)
    ours = ProMP(n_dims, n_weights).imitate(T, Ys)
    old = mp_promp.ProMP(n_dims, n_weights)
    old.imitate(np.tile(T, (len(Ys), 1)), Ys)
    # same EM updates; Cholesky instead of pinv changes round-off only. Measured 1e-14
    # relative; 1e-9 leaves room for conditioning of the posterior precision.
    scale = np.abs(old.weight_cov).max()
    assert_allclose(ours.weight_mean, old.weight_mean, rtol=0, atol=1e-9)
    assert_allclose(ours.weight_cov, old.weight_cov, rtol=0, atol=1e-9 * scale)


@pytest.mark.parametrize("seed", range(3))
def test_moments_match(seed):
    n_dims, M = 2, 6
    mean, cov = _random_distribution(seed, n_dims * M)
    ours = ProMP(n_dims, M).from_weight_distribution(mean, cov)
    old = mp_promp.ProMP(n_dims, M).from_weight_distribution(mean.copy(), cov.copy())
    T = np.linspace(0.0, 1.0, 17)  # max(T) == 1: velocities agree (ours are d/dt)
    for name in ("mean_trajectory", "var_trajectory", "cov_trajectory", "mean_velocities",
                 "var_velocities", "cov_velocities"):
        expected = getattr(old, name)(T.copy())
        # same formulas in a different summation order: round-off only
        assert_allclose(getattr(ours, name)(T), expected, rtol=1e-12, atol=1e-12, err_msg=name)
    w = ours.weights(T, ours.mean_trajectory(T))
    assert_allclose(w, old.weights(T.copy(), old.mean_trajectory(T.copy())), atol=1e-8)
    assert_allclose(ours.trajectory_from_weights(T, mean),
                    old.trajectory_from_weights(T.copy(), mean), rtol=1e-12, atol=1e-13)


def test_velocities_scale_with_duration():
    mean, cov = _random_distribution(5, 8)
    ours = ProMP(1, 8).from_weight_distribution(mean, cov)
    old = mp_promp.ProMP(1, 8).from_weight_distribution(mean, cov)
    T = np.linspace(0.0, 2.0, 11)
    # deliberate difference: d/dt instead of d/ds, a factor max(T)
    assert_allclose(ours.mean_velocities(T) * 2.0, old.mean_velocities(T.copy()), rtol=1e-12)


def test_sampling_matches_with_the_same_random_state():
    mean, cov = _random_distribution(6, 10)
    ours = ProMP(2, 5).from_weight_distribution(mean, cov)
    old = mp_promp.ProMP(2, 5).from_weight_distribution(mean, cov)
    T = np.linspace(0.0, 1.0, 9)
    a = ours.sample_trajectories(T, 4, np.random.RandomState(3))
    b = old.sample_trajectories(T.copy(), 4, np.random.RandomState(3))
    assert_allclose(a, b, rtol=1e-12, atol=1e-12)  # same draws, round-off of the products


@pytest.mark.parametrize(("t", "noise"), [(0.0, None), (0.37, None), (1.0, 0.05)])
def test_condition_position_matches(t, noise):
    n_dims, M = 3, 7
    mean, cov = _random_distribution(7, n_dims * M)
    ours = ProMP(n_dims, M).from_weight_distribution(mean, cov)
    old = mp_promp.ProMP(n_dims, M).from_weight_distribution(mean, cov)
    y = np.array([0.2, -0.1, 0.4])
    y_cov = None if noise is None else noise * np.eye(n_dims)
    a = ours.condition_position(y, y_cov, t=t, t_max=1.0)
    b = old.condition_position(y, y_cov, t=t, t_max=1.0)
    # Cholesky instead of inv: round-off of a well conditioned 3x3 system
    assert_allclose(a.weight_mean, b.weight_mean, rtol=0, atol=1e-11)
    assert_allclose(a.weight_cov, b.weight_cov, rtol=0, atol=1e-11)


def test_via_points_matches_in_one_dimension():
    mean, cov = _random_distribution(8, 9)
    ours = ProMP(1, 9).from_weight_distribution(mean, cov)
    old = mp_promp.ProMP(1, 9).from_weight_distribution(mean, cov)
    ts, ys, vs = np.array([0.2, 0.6]), np.array([0.5, -0.5]), np.array([1e-3, 2e-3])
    a = via_points(ours, ts, ys, vs)
    b = mp_promp.via_points(old, ts, ys, vs)
    assert_allclose(a.weight_mean, b.weight_mean, atol=1e-10)  # round-off of two updates
    assert_allclose(a.weight_cov, b.weight_cov, atol=1e-10)


def test_imitate_with_demos_of_different_lengths_matches():
    rng = np.random.default_rng(9)
    Ts = [np.linspace(0.0, 1.0, n) for n in (31, 41, 31, 51)]
    Ys = [np.sin(np.pi * T)[:, None] * rng.uniform(0.5, 1.5, (1, 2))
          + 0.01 * rng.standard_normal((len(T), 2)) for T in Ts]
    ours = ProMP(2, 6).imitate(Ts, Ys)
    old = mp_promp.ProMP(2, 6)
    old.imitate([T.copy() for T in Ts], Ys)
    # grouped E-step (one posterior per grid) vs one per demo: round-off only
    assert_allclose(ours.weight_mean, old.weight_mean, atol=1e-9)
    assert_allclose(ours.weight_cov, old.weight_cov, atol=1e-9 * np.abs(old.weight_cov).max())


def test_weight_attributes_are_assignable():
    ours = ProMP(1, 3)
    ours.weight_mean = np.ones(3)
    ours.weight_cov = 2.0 * np.eye(3)
    assert_allclose(ours.mean_trajectory(np.linspace(0, 1, 4)), 1.0, atol=1e-15)
