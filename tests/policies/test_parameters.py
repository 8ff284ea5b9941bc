"""The flat parameter vector θ of the primitives."""

import numpy as np
import pytest

from mp_gym.policies import DMP, DMPWithFinalVelocity, ParameterSpace


def _fitted(cls=DMP):
    T = np.linspace(0.0, 1.0, 101)
    Y = np.column_stack([np.sin(np.pi * T) ** 2, T**2 * (3 - 2 * T)])
    return cls(2, n_weights_per_dim=8).imitate(T, Y)


@pytest.mark.parametrize("cls", [DMP, DMPWithFinalVelocity])
def test_zero_theta_reproduces_the_primitive(cls):
    dmp = _fitted(cls)
    _, before = dmp.open_loop()
    space = dmp.parameter_space()
    assert space.size == dmp.n_weights + 2 + 1
    assert np.all(np.isfinite(space.lower)) and np.all(space.lower < space.upper)
    space.apply(dmp, np.zeros(space.size))
    _, after = dmp.open_loop()
    np.testing.assert_array_equal(after, before)


def test_theta_round_trip_and_meaning():
    dmp = _fitted()
    space = dmp.parameter_space()
    rng = np.random.default_rng(0)
    theta = rng.uniform(space.lower, space.upper)
    space.apply(dmp, theta)
    np.testing.assert_allclose(space.theta_of(dmp), theta, atol=1e-12)
    np.testing.assert_allclose(dmp.goal_y, space.base_goal + theta[space.slices["goal"]])
    assert dmp.execution_time_ == pytest.approx(space.base_execution_time
                                                * np.exp(theta[space.slices["duration"]][0]))


def test_batch_matches_individual_configurations():
    dmp = _fitted()
    space = dmp.parameter_space(learn=("weights", "goal"))
    rng = np.random.default_rng(1)
    thetas = rng.uniform(space.lower, space.upper, size=(5, space.size))
    W, G, taus = space.batch(thetas)
    _T, Y = dmp.open_loop_batch(W, G, taus)
    for i, theta in enumerate(thetas):
        space.apply(dmp, theta)
        np.testing.assert_array_equal(dmp.open_loop()[1], Y[i])


def test_bad_parameter_spaces():
    dmp = _fitted()
    with pytest.raises(ValueError, match="learn"):
        ParameterSpace(dmp, ("weights", "stiffness"))
    with pytest.raises(ValueError, match="learn"):
        ParameterSpace(dmp, "weights")
    with pytest.raises(ValueError, match="duration_bounds"):
        ParameterSpace(dmp, duration_bounds=(1.5, 2.0))
    space = dmp.parameter_space()
    with pytest.raises(ValueError, match=r"`theta` must have shape"):
        space.config(np.zeros(space.size + 1))
    with pytest.raises(ValueError, match="finite"):
        space.config(np.full(space.size, np.nan))
