"""Propagation of weight distributions to state distributions (unscented transform)."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from mp_gym.policies import ProDMP
from mp_gym.policies._state_space import propagate_weight_distribution


def _random_cov(rng, n, scale):
    A = rng.normal(size=(n, n))
    return scale * A @ A.T / n


def test_exact_for_prodmp_which_is_affine_in_the_weights():
    prodmp = ProDMP._example(np.random.default_rng(0))
    rng = np.random.default_rng(1)
    mean = prodmp.get_weights()
    cov = _random_cov(rng, prodmp.n_weights, 0.5)
    dist = propagate_weight_distribution(prodmp, mean, cov)
    assert np.array_equal(prodmp.get_weights(), mean)  # weights restored
    prodmp.from_weight_distribution(mean, cov)
    T = dist.T
    # the unscented transform is exact for affine maps: round-off of 2n + 1 rollouts
    assert_allclose(dist.mean, prodmp.mean_trajectory(T), atol=1e-10)
    assert_allclose(dist.std**2, prodmp.var_trajectory(T), atol=1e-10, rtol=1e-8)


def test_dmp_rollouts_match_monte_carlo():
    try:
        from mp_gym.policies import DMP
    except ImportError:  # pragma: no cover - the DMP lands in a parallel issue
        pytest.skip("mp_gym.policies.DMP is not importable yet")
    dmp = DMP(2, execution_time=1.0, dt=0.01, n_weights_per_dim=6)
    dmp.configure(start_y=np.zeros(2), goal_y=np.ones(2))
    rng = np.random.default_rng(2)
    mean = rng.normal(size=12) * 50
    cov = _random_cov(rng, 12, 100.0)
    dmp.set_weights(mean)
    dist = propagate_weight_distribution(dmp, mean, cov)
    samples = []
    for w in rng.multivariate_normal(mean, cov, 400):
        dmp.set_weights(w)
        samples.append(dmp.open_loop()[1])
    samples = np.array(samples)
    scale = samples.std(axis=0).max()
    # Monte Carlo with 400 samples: mean error ~ std / 20, std error ~ 3.5 %
    assert_allclose(dist.mean, samples.mean(axis=0), atol=0.2 * scale)
    assert_allclose(dist.std, samples.std(axis=0), atol=0.15 * scale)


class _Nonlinear:
    """Toy primitive whose rollout is y_t = sin(w) * t, nonlinear in the weights."""

    def __init__(self):
        self.w = np.zeros(2)

    def get_weights(self):
        return self.w.copy()

    def set_weights(self, w):
        self.w = np.asarray(w, dtype=float).copy()

    def open_loop(self):
        T = np.linspace(0.0, 1.0, 5)
        return T, np.sin(self.w)[None, :] * T[:, None]


def test_nonlinear_rollout_second_order_accuracy():
    prim = _Nonlinear()
    mean, var = np.array([0.3, 1.2]), np.array([0.01, 0.04])
    dist = propagate_weight_distribution(prim, mean, np.diag(var))
    # E[sin w] = sin(mu) exp(-var / 2) exactly for Gaussian w; the unscented transform is
    # accurate to second order: error ~ var^2 / 8 ~ 2e-4
    expected = np.sin(mean) * np.exp(-var / 2)
    assert_allclose(dist.mean[-1], expected, atol=5e-4)


def test_singular_and_invalid_covariances():
    prim = _Nonlinear()
    dist = propagate_weight_distribution(prim, np.zeros(2), np.zeros((2, 2)))
    assert np.all(dist.cov == 0.0)
    with pytest.raises(ValueError, match="positive semi-definite"):
        propagate_weight_distribution(prim, np.zeros(2), -np.eye(2))
    with pytest.raises(ValueError, match="weight_cov"):
        propagate_weight_distribution(prim, np.zeros(2), np.eye(3))
