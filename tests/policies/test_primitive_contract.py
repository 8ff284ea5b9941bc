"""The contract every DMP-like primitive keeps (the same name means the same thing)."""

import inspect

import numpy as np
import pytest

from mp_gym.policies import (
    DMP,
    CartesianDMP,
    DMPWithFinalVelocity,
    DualCartesianDMP,
    StateFollowingDMP,
    from_dict,
)

PRIMITIVES = [DMP, DMPWithFinalVelocity, CartesianDMP, DualCartesianDMP, StateFollowingDMP]
WITH_BATCH = [DMP, DMPWithFinalVelocity, CartesianDMP, DualCartesianDMP]


def _fitted(cls):
    return cls._example(np.random.default_rng(0))


@pytest.mark.parametrize("cls", PRIMITIVES, ids=lambda c: c.__name__)
def test_method_names_and_arguments(cls):
    for name in ("configure", "reset", "step", "open_loop", "imitate", "get_weights",
                 "set_weights", "to_dict", "parameter_space"):
        assert callable(getattr(cls, name, None)), f"{cls.__name__}.{name}"
    step = inspect.signature(cls.step).parameters
    assert list(step)[:3] == ["self", "last_y", "last_yd"]
    assert "coupling_term" in step
    imitate = inspect.signature(cls.imitate).parameters
    assert list(imitate)[1:4] == ["T", "Y", "regularization_coefficient"]
    configure = inspect.signature(cls.configure).parameters
    assert list(configure)[1:] == ["t", "start_y", "start_yd", "start_ydd", "goal_y", "goal_yd",
                                   "goal_ydd"]


@pytest.mark.parametrize("cls", PRIMITIVES, ids=lambda c: c.__name__)
def test_new_primitive_has_zero_weights(cls):
    # movement_primitives' convention: before imitate the weights are zero (a spring-damper)
    fitted = _fitted(cls)
    fresh = cls(**fitted._constructor_args())
    np.testing.assert_array_equal(fresh.get_weights(), np.zeros(fitted.n_weights))
    w = fitted.get_weights()
    assert w.shape == (fitted.n_weights,)
    assert fresh.set_weights(w) is fresh
    np.testing.assert_array_equal(fresh.get_weights(), w)


@pytest.mark.parametrize("cls", PRIMITIVES, ids=lambda c: c.__name__)
def test_open_loop_shapes_and_start(cls):
    dmp = _fitted(cls)
    T, Y = dmp.open_loop()
    assert T.ndim == 1 and Y.shape == (T.shape[0], dmp.n_dims)
    assert T[0] == 0.0
    np.testing.assert_allclose(Y[0], dmp.start_y)


@pytest.mark.parametrize("cls", PRIMITIVES, ids=lambda c: c.__name__)
def test_stepwise_rollout_follows_open_loop(cls):
    # DMP-like primitives either integrate their own state or the passed one; fed back their
    # own output, both must reproduce open_loop
    dmp = _fitted(cls)
    T, Y = dmp.open_loop()
    dmp.reset()
    y, yd = dmp.start_y.copy(), np.zeros(dmp.n_vel_dims)
    for i in range(1, len(T)):
        y, yd = dmp.step(y, yd)
        np.testing.assert_allclose(y, Y[i], atol=1e-12)  # same kernel arithmetic


@pytest.mark.parametrize("cls", PRIMITIVES, ids=lambda c: c.__name__)
def test_imitate_returns_self_and_round_trips(cls):
    dmp = _fitted(cls)
    T, Y = dmp.open_loop()
    again = cls(**dmp._constructor_args())
    assert again.imitate(T, Y) is again
    restored = from_dict(dmp.to_dict())
    np.testing.assert_array_equal(restored.open_loop()[1], Y)


@pytest.mark.parametrize("cls", WITH_BATCH, ids=lambda c: c.__name__)
def test_parameter_space_and_batch_agree(cls):
    dmp = _fitted(cls)
    space = dmp.parameter_space(learn=("weights", "goal"))
    rng = np.random.default_rng(1)
    thetas = rng.uniform(space.lower, space.upper, size=(3, space.size)) * 0.1
    _, Y = dmp.open_loop_batch(*space.batch(thetas))
    for i, theta in enumerate(thetas):
        space.apply(dmp, theta)
        np.testing.assert_allclose(dmp.open_loop()[1], Y[i], atol=1e-12)
    space.apply(dmp, np.zeros(space.size))
    np.testing.assert_allclose(space.theta_of(dmp), 0.0, atol=1e-12)


@pytest.mark.parametrize("cls", PRIMITIVES, ids=lambda c: c.__name__)
def test_temporal_scaling_keeps_weights(cls):
    dmp = _fitted(cls)
    w = dmp.get_weights()
    dmp.execution_time_ = 2.0 * dmp.execution_time_
    np.testing.assert_array_equal(dmp.get_weights(), w)
    T, _ = dmp.open_loop()
    assert T[-1] == pytest.approx(dmp.execution_time_)


@pytest.mark.parametrize("cls", PRIMITIVES, ids=lambda c: c.__name__)
def test_unknown_step_function_is_a_clear_error(cls):
    dmp = _fitted(cls)
    if "step_function" not in inspect.signature(cls.step).parameters:
        pytest.skip(f"{cls.__name__}.step has a single integrator")
    with pytest.raises(ValueError, match="step_function"):
        dmp.step(dmp.start_y, np.zeros(dmp.n_vel_dims), step_function="rk5")
