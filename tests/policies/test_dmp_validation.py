"""Bad input to the DMP family: clear errors naming the argument, never NaN trajectories."""

import numpy as np
import pytest

from mp_gym.errors import NonFiniteStateError
from mp_gym.policies import (
    DMP,
    CouplingTermObstacleAvoidance3D,
    CouplingTermPos1DToPos1D,
    DMPWithFinalVelocity,
    SpringDamper,
    StateFollowingDMP,
)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"execution_time": 0.0}, "execution_time"),
        ({"execution_time": -1.0}, "execution_time"),
        ({"execution_time": float("nan")}, "execution_time"),
        ({"dt": 0.0}, "`dt`"),
        ({"dt": -0.01}, "`dt`"),
        ({"int_dt": 0.0}, "int_dt"),
        ({"n_weights_per_dim": 1}, "n_weights_per_dim"),
        ({"n_weights_per_dim": 2.5}, "n_weights_per_dim"),
        ({"alpha_y": [1.0, 2.0]}, "alpha_y"),
        ({"beta_y": -1.0}, "beta_y"),
        ({"p_gain": -0.1}, "p_gain"),
    ],
)
@pytest.mark.parametrize("cls", [DMP, DMPWithFinalVelocity])
def test_constructor_rejects(cls, kwargs, match):
    with pytest.raises(ValueError, match=match):
        cls(3, **kwargs)


def test_n_dims_must_be_a_positive_integer():
    for bad in (0, -2, 1.5, "3", True):
        with pytest.raises(ValueError, match="n_dims"):
            DMP(bad)


def _ready(n_dims=3):
    return DMP(n_dims).set_weights(np.zeros(10 * n_dims))


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"start_y": np.zeros(2)}, r"`start_y` must have shape \(3,\); got \(2,\)"),
        ({"goal_y": [0.0, np.nan, 1.0]}, "goal_y.*finite"),
        ({"goal_yd": np.zeros((3, 1))}, "goal_yd"),
        ({"t": float("inf")}, "`t`"),
    ],
)
def test_configure_rejects_and_changes_nothing(kwargs, match):
    dmp = _ready()
    before = dmp.start_yd.copy()
    with pytest.raises(ValueError, match=match):
        dmp.configure(start_yd=np.ones(3), **kwargs)  # valid, but not applied either
    np.testing.assert_array_equal(dmp.start_yd, before)


def test_imitate_rejects_bad_demonstrations():
    dmp = DMP(2)
    T = np.linspace(0, 1, 11)
    with pytest.raises(ValueError, match=r"`Y` must have shape \(n, 2\)"):
        dmp.imitate(T, np.zeros((11, 3)))
    with pytest.raises(ValueError, match="same number of steps"):
        dmp.imitate(T, np.zeros((10, 2)))
    with pytest.raises(ValueError, match="strictly increasing"):
        dmp.imitate(T[::-1], np.zeros((11, 2)))
    with pytest.raises(ValueError, match="finite"):
        dmp.imitate(T, np.full((11, 2), np.inf))
    with pytest.raises(ValueError, match="at least 3"):
        dmp.imitate(T[:2], np.zeros((2, 2)))
    with pytest.raises(ValueError, match="regularization_coefficient"):
        dmp.imitate(T, np.zeros((11, 2)), regularization_coefficient=-1.0)


def test_step_and_weights_reject_bad_shapes_and_values():
    dmp = _ready()
    with pytest.raises(ValueError, match=r"`last_y` must have shape \(3,\)"):
        dmp.step(np.zeros(4), np.zeros(3))
    with pytest.raises(ValueError, match="last_yd"):
        dmp.step(np.zeros(3), np.zeros(2))
    with pytest.raises(ValueError, match=r"last_y.*finite"):
        dmp.step(np.array([0.0, np.nan, 0.0]), np.zeros(3))
    with pytest.raises(ValueError, match=r"`weights` must have shape \(30,\)"):
        dmp.set_weights(np.zeros(29))
    with pytest.raises(ValueError, match=r"step_function.*'rk4', 'euler'"):
        dmp.step(np.zeros(3), np.zeros(3), step_function="RK4")
    with pytest.raises(ValueError, match="run_t"):
        dmp.open_loop(run_t=-1.0)


def test_coupling_terms_are_checked_against_the_primitive():
    dmp = _ready(2)
    with pytest.raises(ValueError, match="couples 3 dimensions"):
        dmp.open_loop(coupling_term=CouplingTermObstacleAvoidance3D(np.zeros(3)))
    with pytest.raises(ValueError, match=r"coupling\(y, yd\)"):
        dmp.open_loop(coupling_term=object())
    with pytest.raises(ValueError, match="lf"):
        CouplingTermPos1DToPos1D(0.1, lf=[1.0])

    class Broken:
        def coupling(self, y, yd):
            return np.zeros(5), np.zeros(5)

    with pytest.raises(ValueError):  # the callback's result cannot be broadcast to (2,)
        dmp.open_loop(coupling_term=Broken())


def test_batch_rejects_bad_populations():
    dmp = _ready()
    with pytest.raises(ValueError, match=r"`weights` must have shape \(n, 30\)"):
        dmp.open_loop_batch(np.zeros((4, 29)))
    with pytest.raises(ValueError, match=r"`goals` must have shape \(4, 3\)"):
        dmp.open_loop_batch(np.zeros((4, 30)), goals=np.zeros((3, 3)))
    with pytest.raises(ValueError, match="execution_times"):
        dmp.open_loop_batch(np.zeros((4, 30)), execution_times=[1.0, 0.0, 1.0, 1.0])
    with pytest.raises(ValueError, match="built-in"):
        class Custom:
            def coupling(self, y, yd):
                return 0.0, 0.0
        dmp.open_loop_batch(np.zeros((4, 30)), coupling_term=Custom())


def test_divergence_raises_instead_of_returning_nan():
    dmp = DMP(2, dt=0.01, int_dt=0.01, alpha_y=1e6, beta_y=1e6).set_weights(np.zeros(20))
    dmp.configure(goal_y=[1.0, 1.0])
    with pytest.raises(NonFiniteStateError, match="non-finite"):
        dmp.open_loop(step_function="euler")
    with pytest.raises(NonFiniteStateError, match="diverged"):
        dmp.open_loop_batch(np.zeros((3, 20)), step_function="euler")
    assert issubclass(NonFiniteStateError, ValueError)


def test_other_primitives_validate_too():
    with pytest.raises(ValueError, match="`k`"):
        SpringDamper(2, k=0.0)
    with pytest.raises(ValueError, match="n_viapoints"):
        StateFollowingDMP(2, 1.0, n_viapoints=1)
    with pytest.raises(ValueError, match="execution_time"):
        StateFollowingDMP(2, 0.0)
