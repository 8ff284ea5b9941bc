"""ProMP: EM imitation, conditioning, moments, sampling, via-points and blending."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from mp_gym.errors import NotImitatedError
from mp_gym.policies import ProMP, blend_promps, via_points


def _demos(rng, n_demos=30, n_steps=101, n_dims=2):
    """Smooth demonstrations: scaled sines plus a random offset per demo."""
    T = np.linspace(0.0, 1.0, n_steps)
    amp = rng.uniform(0.8, 1.2, (n_demos, 1, n_dims))
    offset = rng.normal(0.0, 0.1, (n_demos, 1, n_dims))
    Ys = amp * np.sin(np.pi * T)[None, :, None] + offset
    return T, Ys


@pytest.fixture
def fitted():
    rng = np.random.default_rng(0)
    T, Ys = _demos(rng)
    return ProMP(n_dims=2, n_weights_per_dim=20).imitate(T, Ys), T, Ys


def test_em_matches_sample_mean_and_std(fitted):
    promp, T, Ys = fitted
    # The basis cannot represent the demos exactly (narrow RBFs on a dense grid): compare with
    # the best the basis can do, the per-demo least-squares fits, and bound the EM-vs-LS gap by
    # the difference of their weightings (H-filtered vs plain residual): measured 5.6e-3 at the
    # first and last steps, 1e-4 inside.
    fits = np.stack([promp.trajectory_from_weights(T, promp.weights(T, Y)) for Y in Ys])
    assert_allclose(promp.mean_trajectory(T), fits.mean(axis=0), atol=8e-3)
    assert_allclose(promp.mean_trajectory(T)[5:-5], fits.mean(axis=0)[5:-5], atol=1e-3)
    assert_allclose(np.sqrt(promp.var_trajectory(T)), fits.std(axis=0), atol=1e-3)
    # and to the demonstrations themselves within the basis fit error (~8e-3 at the ends)
    assert_allclose(promp.mean_trajectory(T), Ys.mean(axis=0), atol=1.2e-2)
    assert_allclose(np.sqrt(promp.var_trajectory(T)), Ys.std(axis=0), atol=1e-3)
    samples = promp.sample_trajectories(T, 4000, np.random.default_rng(1))
    # Monte Carlo with 4000 samples: std error of the mean ~ 0.15 / sqrt(4000) ~ 2.4e-3
    assert_allclose(samples.mean(axis=0), Ys.mean(axis=0), atol=1.5e-2)
    assert_allclose(samples.std(axis=0), Ys.std(axis=0), atol=1.5e-2)


def test_imitate_returns_self_and_accepts_per_demo_times_and_lists():
    rng = np.random.default_rng(2)
    T, Ys = _demos(rng, n_demos=6)
    a = ProMP(2, 8)
    assert a.imitate(T, Ys) is a
    b = ProMP(2, 8).imitate(np.tile(T, (6, 1)), list(Ys))
    assert_allclose(a.weight_mean, b.weight_mean, rtol=0, atol=1e-12)  # same math, same order
    # demonstrations of different lengths use one posterior per time grid
    T2 = np.linspace(0.0, 1.0, 61)
    Ys2 = [Ys[0], np.sin(np.pi * T2)[:, None] * np.ones((1, 2))]
    c = ProMP(2, 8).imitate([T, T2], Ys2)
    assert np.all(np.isfinite(c.weight_cov))


def test_inputs_are_not_mutated_and_integer_times_work():
    rng = np.random.default_rng(3)
    _T, Ys = _demos(rng, n_demos=5, n_steps=11)
    T_int = np.arange(11)
    Ys_copy, T_copy = Ys.copy(), T_int.copy()
    promp = ProMP(2, 5).imitate(T_int, Ys)
    assert np.array_equal(Ys, Ys_copy) and np.array_equal(T_int, T_copy)
    assert T_int.dtype.kind == "i"
    # integer times equal the same times as floats: normalised by max(T) either way
    ref = ProMP(2, 5).imitate(T_int.astype(float), Ys)
    assert np.array_equal(promp.mean_trajectory(T_int), ref.mean_trajectory(T_int * 1.0))
    mean, cov = promp.weight_mean.copy(), promp.weight_cov.copy()
    promp.condition_position(np.zeros(2), t=3, t_max=10)
    assert np.array_equal(mean, promp.weight_mean) and np.array_equal(cov, promp.weight_cov)


def test_zero_covariance_conditioning_is_exact(fitted):
    promp, _T, _ = fitted
    y = np.array([0.3, -0.2])
    cond = promp.condition_position(y, t=0.5, t_max=1.0)
    T_q = np.array([0.0, 0.5, 1.0])
    # Gaussian update with zero noise: exact up to round-off of a 2x2 solve
    assert_allclose(cond.mean_trajectory(T_q)[1], y, atol=1e-10)
    assert_allclose(cond.var_trajectory(T_q)[1], 0.0, atol=1e-12)
    assert cond is not promp


def test_conditioning_with_noise_shrinks_variance(fitted):
    promp, _T, _ = fitted
    cond = promp.condition_position([0.3, -0.2], y_cov=0.01 * np.eye(2), t=0.5)
    before = promp.var_trajectory(np.array([0.5, 1.0]))[0]
    after = cond.var_trajectory(np.array([0.5, 1.0]))[0]
    assert np.all(after < before)
    # scalar y_cov equals y_cov * I
    again = promp.condition_position([0.3, -0.2], y_cov=0.01, t=0.5)
    assert_allclose(again.weight_mean, cond.weight_mean, atol=1e-14)  # same computation


def test_repeated_conditioning_at_same_phase_stays_finite(fitted):
    promp, _, _ = fitted
    once = promp.condition_position([0.1, 0.1], t=0.5)
    twice = once.condition_position([0.1, 0.1], t=0.5)  # singular innovation covariance
    assert np.all(np.isfinite(twice.weight_cov))
    assert_allclose(twice.mean_trajectory(np.array([0.5, 1.0]))[0], [0.1, 0.1], atol=1e-8)


def test_via_points_pass_through_all_points(fitted):
    promp, _T, _ = fitted
    ts = np.array([0.0, 0.4, 1.0])
    ys = np.array([[0.0, 0.1], [0.8, 1.0], [0.05, 0.0]])
    cond = via_points(promp, ts, ys)
    # exact conditioning up to accumulated round-off of three updates
    assert_allclose(cond.mean_trajectory(np.array([0.0, 0.4, 1.0])), ys, atol=1e-8)
    noisy = via_points(promp, ts, ys, np.full((3, 2), 1e-4))
    assert np.all(noisy.var_trajectory(np.array([0.4, 1.0]))[0] > 0)


def test_velocities_integrate_to_positions(fitted):
    promp, _, _ = fitted
    T = np.linspace(0.0, 2.5, 2001)  # a duration != 1: velocities are d/dt
    Y = promp.mean_trajectory(T)
    Yd = promp.mean_velocities(T)
    integral = Y[0] + np.concatenate(
        [np.zeros((1, 2)), np.cumsum(0.5 * (Yd[1:] + Yd[:-1]) * np.diff(T)[:, None], axis=0)]
    )
    # trapezoid rule with dt = 1.25e-3 on a smooth curve: error ~ dt^2 * max|y'''| ~ 1e-5
    assert_allclose(integral, Y, atol=1e-4)
    # velocity variance is the variance of the finite difference in the limit
    rng = np.random.default_rng(4)
    S = promp.sample_trajectories(T, 3000, rng)
    fd = np.gradient(S, T, axis=1).std(axis=0)
    # Monte Carlo with 3000 samples: relative error of a std ~ 1/sqrt(6000) ~ 1.3%
    assert_allclose(fd[10:-10], np.sqrt(promp.var_velocities(T))[10:-10], rtol=0.06, atol=1e-3)


def test_cov_shapes_and_consistency(fitted):
    promp, _, _ = fitted
    T = np.linspace(0.0, 1.0, 7)
    cov = promp.cov_trajectory(T)
    assert cov.shape == (14, 14)
    assert np.all(np.isfinite(cov))
    assert_allclose(np.diag(cov).reshape(2, 7).T, promp.var_trajectory(T), atol=1e-15)
    assert promp.cov_velocities(T).shape == (14, 14)


def test_sampling_is_reproducible_with_explicit_state(fitted):
    promp, T, _ = fitted
    a = promp.sample_trajectories(T, 5, np.random.RandomState(7))
    b = promp.sample_trajectories(T, 5, np.random.RandomState(7))
    assert a.shape == (5, 101, 2) and np.array_equal(a, b)
    assert np.array_equal(promp.sample_trajectories(T, 3, 9), promp.sample_trajectories(T, 3, 9))
    with pytest.raises(ValueError, match="random_state"):
        promp.sample_trajectories(T, 3, "seed")


def test_weights_round_trip():
    promp = ProMP(3, 15)
    T = np.linspace(0.0, 1.0, 80)
    w = np.random.default_rng(5).normal(size=45)
    Y = promp.trajectory_from_weights(T, w)
    # least squares on an exactly representable trajectory: conditioning of the basis ~1e8
    assert_allclose(promp.weights(T, Y), w, atol=1e-6)


def test_from_weight_distribution_and_errors():
    promp = ProMP(2, 3)
    with pytest.raises(NotImitatedError, match="imitate"):
        promp.mean_trajectory(np.linspace(0, 1, 5))
    with pytest.raises(ValueError, match=r"`mean` must have shape \(6,\)"):
        promp.from_weight_distribution(np.zeros(5), np.eye(6))
    assert promp.from_weight_distribution(np.zeros(6), np.eye(6)) is promp
    with pytest.raises(ValueError, match="positive maximum"):
        promp.mean_trajectory(np.zeros(4))
    with pytest.raises(ValueError, match="y_cov"):
        promp.condition_position([0.0, 0.0], y_cov=np.eye(3))
    with pytest.raises(ValueError, match="same number"):
        promp.imitate(np.ones((2, 4)), np.ones((3, 4, 2)))
    with pytest.raises(ValueError, match="n_dims"):
        ProMP(0)


def test_degenerate_demonstrations_give_finite_distribution():
    T = np.linspace(0.0, 1.0, 21)
    Ys = np.repeat(np.sin(np.pi * T)[None, :, None], 4, axis=0)  # identical demos
    promp = ProMP(1, 20).imitate(T, Ys)
    assert np.all(np.isfinite(promp.weight_mean)) and np.all(np.isfinite(promp.weight_cov))
    # least-squares fit error of 20 RBFs to this sine is 5e-6
    assert_allclose(promp.mean_trajectory(T), Ys[0], atol=2e-5)


@pytest.mark.parametrize(
    "Ys",
    [
        np.sin(np.linspace(0.0, 1.0, 21))[None, :, None],  # one demonstration
        np.zeros((3, 21, 1)),  # all zero
        np.ones((3, 21, 1)),  # constant
        np.zeros((3, 2, 1)) + np.arange(3.0)[:, None, None],  # two steps, 10 weights
    ],
    ids=["single", "zeros", "constant", "two-steps"],
)
def test_degenerate_demonstration_sets_stay_finite(Ys):
    T = np.linspace(0.0, 1.0, Ys.shape[1])
    promp = ProMP(1, 10).imitate(T, Ys)
    assert np.all(np.isfinite(promp.weight_mean)) and np.all(np.isfinite(promp.weight_cov))
    assert np.all(np.isfinite(promp.var_trajectory(T)))
    assert np.isfinite(promp.variance_) and promp.variance_ > 0.0


def test_blending_interpolates_between_promps():
    T = np.linspace(0.0, 1.0, 21)
    a = ProMP(1, 5).from_weight_distribution(np.zeros(5), 0.01 * np.eye(5))
    b = ProMP(1, 5).from_weight_distribution(np.ones(5), 0.04 * np.eye(5))
    alpha = np.linspace(0.0, 1.0, 21)
    mean, cov = blend_promps(a, b, T, alpha)
    assert mean.shape == (21, 1) and cov.shape == (21, 1, 1)
    # the ends reproduce each primitive (round-off of one 1x1 solve)
    assert_allclose(mean[0], a.mean_trajectory(T)[0], atol=1e-12)
    assert_allclose(mean[-1], b.mean_trajectory(T)[-1], atol=1e-12)
    assert_allclose(cov[-1, 0, 0], b.var_trajectory(T)[-1, 0], rtol=1e-12)
    # in between: the precision-weighted product of the marginals
    va, vb = a.var_trajectory(T)[10, 0], b.var_trajectory(T)[10, 0]
    prec = 0.5 / va + 0.5 / vb
    assert_allclose(cov[10, 0, 0], 1.0 / prec, rtol=1e-12)
    assert_allclose(mean[10, 0], (0.5 / vb) / prec, rtol=1e-12)


@pytest.mark.parametrize("module", ["_promp", "_contextual_promp", "_persistence", "_gmm"])
def test_docstring_examples_run(module):
    import doctest
    import importlib

    result = doctest.testmod(importlib.import_module(f"mp_gym.policies.{module}"))
    assert result.failed == 0
