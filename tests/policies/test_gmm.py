"""Gaussian mixture EM, Gaussian mixture regression and contextual ProMPs."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from mp_gym.errors import NotImitatedError
from mp_gym.policies import ContextualProMP, GaussianMixture, ProMP


def _clusters(rng):
    return np.concatenate([
        rng.normal(-2.0, 0.5, (150, 3)),
        rng.normal(2.0, 0.3, (100, 3)),
        rng.normal([0.0, 3.0, 0.0], 0.4, (100, 3)),
    ])


@pytest.mark.parametrize("n_components", [1, 2, 3, 5])
def test_log_likelihood_increases_monotonically(n_components):
    X = _clusters(np.random.default_rng(0))
    gmm = GaussianMixture(n_components, random_state=1).fit(X)
    history = np.array(gmm.log_likelihood_history_)
    # EM never decreases the likelihood; reg_covar=1e-6 perturbs it by ~1e-6 / 0.09 relative
    # only at the first iteration, and float round-off of a mean over 350 samples is ~1e-13
    assert np.all(np.diff(history) >= -1e-12)
    assert gmm.n_iter_ == len(history)


def test_em_recovers_separated_clusters():
    X = _clusters(np.random.default_rng(2))
    gmm = GaussianMixture(3, random_state=0).fit(X)
    order = np.argsort(gmm.means_[:, 0] + 0.1 * gmm.means_[:, 1])
    # sample means of 100-150 points with std <= 0.5: standard error <= 0.05
    assert_allclose(gmm.means_[order], [[-2, -2, -2], [0, 3, 0], [2, 2, 2]], atol=0.2)
    assert_allclose(gmm.priors_[order], [150 / 350, 100 / 350, 100 / 350], atol=0.02)


def test_seeded_fit_is_reproducible():
    X = _clusters(np.random.default_rng(3))
    a = GaussianMixture(3, random_state=7).fit(X)
    b = GaussianMixture(3, random_state=7).fit(X)
    assert np.array_equal(a.means_, b.means_) and np.array_equal(a.covariances_, b.covariances_)


def test_gmr_recovers_linear_gaussian_relation():
    rng = np.random.default_rng(4)
    A = np.array([[1.5, -0.5], [0.3, 2.0], [0.0, 1.0]])
    b = np.array([0.1, -0.2, 0.3])
    S = np.diag([0.01, 0.04, 0.02])
    x = rng.normal(size=(5000, 2))
    y = x @ A.T + b + rng.multivariate_normal(np.zeros(3), S, 5000)
    gmm = GaussianMixture(1).fit(np.hstack([x, y]))
    query = np.array([0.5, -1.0])
    cond = gmm.condition([0, 1], query)
    mean, cov = cond.to_mvn()
    # regression from 5000 samples: coefficient standard error ~ 0.2 / sqrt(5000) ~ 3e-3
    assert_allclose(mean, A @ query + b, atol=2e-2)
    # covariance estimate from 5000 samples: relative error ~ sqrt(2 / 5000) ~ 2%
    assert_allclose(cov, S, atol=3e-3)


def test_gmr_with_two_components_picks_the_right_branch():
    rng = np.random.default_rng(5)
    x1, x2 = rng.normal(-3, 0.3, 200), rng.normal(3, 0.3, 200)
    X = np.concatenate([np.c_[x1, 2 * x1 + 1], np.c_[x2, -x2]])
    X[:, 1] += rng.normal(0, 0.05, 400)
    gmm = GaussianMixture(2, random_state=0).fit(X)
    # far from the other component its responsibility is ~exp(-50): the conditional is the
    # branch's regression line, to the sampling error of its slope (~0.05 / (0.3 sqrt 200))
    assert_allclose(gmm.condition([0], [-3.2]).to_mvn()[0], [2 * -3.2 + 1], atol=2e-2)
    assert_allclose(gmm.condition([0], [2.8]).to_mvn()[0], [-2.8], atol=2e-2)


def test_degenerate_data_is_regularised_not_nan():
    gmm = GaussianMixture(3, reg_covar=1e-6).fit(np.ones((10, 4)))
    assert np.all(np.isfinite(gmm.covariances_))
    assert_allclose(np.linalg.eigvalsh(gmm.covariances_).min(), 1e-6, rtol=1e-6)
    wide = GaussianMixture(2).fit(np.random.default_rng(6).normal(size=(5, 30)))
    assert np.all(np.isfinite(wide.score_samples(np.zeros((1, 30)))))


def test_gmm_errors():
    with pytest.raises(NotImitatedError):
        GaussianMixture().score_samples(np.zeros((1, 2)))
    with pytest.raises(ValueError, match="at least n_components"):
        GaussianMixture(4).fit(np.zeros((3, 2)))
    gmm = GaussianMixture(1).fit(np.random.default_rng(7).normal(size=(20, 3)))
    with pytest.raises(ValueError, match="indices"):
        gmm.condition([0, 1, 2], [0, 0, 0])
    with pytest.raises(ValueError, match="`x` must have shape"):
        gmm.condition([0], [0.0, 1.0])


def _panel_like_demos(rng, widths, n_per_width=4):
    T = np.linspace(0.0, 1.0, 41)
    Ys, C = [], []
    for w in widths:
        for _ in range(n_per_width):
            s = rng.normal(1.0, 0.02)
            Ys.append(np.c_[w * s * np.sin(np.pi * T), -w * s * np.sin(np.pi * T)])
            C.append([w])
    return T, np.array(Ys), np.array(C)


def test_contextual_promp_interpolates_unseen_context():
    rng = np.random.default_rng(8)
    T, Ys, C = _panel_like_demos(rng, [0.3, 0.4, 0.6])
    cpromp = ContextualProMP(2, 12, n_components=1).imitate(T, Ys, C)
    promp = cpromp.condition_context([0.5])
    assert isinstance(promp, ProMP)
    expected = np.c_[0.5 * np.sin(np.pi * T), -0.5 * np.sin(np.pi * T)]
    # linear in the context; demos scaled by N(1, 0.02) -> the conditional mean is off by the
    # sample noise (~0.5 * 0.02 / sqrt(12)) plus the 12-RBF fit error (~1e-2 at the ends)
    assert_allclose(promp.mean_trajectory(T), expected, atol=2e-2)
    mixture = cpromp.conditional_mixture([0.5])
    assert mixture.means_.shape == (1, 24)
    with pytest.raises(NotImitatedError):
        ContextualProMP(2).condition_context([0.5])
    with pytest.raises(ValueError, match="contexts"):
        ContextualProMP(2).imitate(T, Ys, C[:-1])
