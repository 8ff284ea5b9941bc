"""Copies of every registered primitive, and the input bounds of issue #16."""

from __future__ import annotations

import copy
import pickle

import numpy as np
import pytest

from mp_gym.policies import DMP, CartesianDMP, ProMP
from mp_gym.policies._persistence import registered_classes
from mp_gym.policies._time_grid import MAX_TIME_SAMPLES

CLASSES = sorted(registered_classes().items())


def _rollout(obj):
    return np.asarray(obj._rollout())


def _copies(obj):
    yield "pickle", pickle.loads(pickle.dumps(obj))
    yield "copy", copy.copy(obj)
    yield "deepcopy", copy.deepcopy(obj)
    cloudpickle = pytest.importorskip("cloudpickle")
    yield "cloudpickle", cloudpickle.loads(cloudpickle.dumps(obj))


@pytest.mark.parametrize("name,cls", CLASSES, ids=[n for n, _ in CLASSES])
def test_every_primitive_copies_independently_with_identical_rollouts(name, cls):
    obj = cls._example(np.random.default_rng(3))
    reference = _rollout(obj)
    for how, dup in _copies(obj):
        assert type(dup) is cls, how
        np.testing.assert_array_equal(_rollout(dup), reference, err_msg=how)  # bit-identical
        if hasattr(dup, "set_weights") and hasattr(dup, "get_weights"):
            dup.set_weights(dup.get_weights() + 1.0)  # changing the copy leaves the original
            np.testing.assert_array_equal(_rollout(obj), reference, err_msg=how)


@pytest.mark.parametrize("kwargs", [dict(dt=5.0, execution_time=1.0),
                                    dict(execution_time=1e9, dt=1e-6)])
def test_time_grid_bounds_at_construction(kwargs):
    with pytest.raises(ValueError, match="dt"):
        DMP(2, **kwargs)
    with pytest.raises(ValueError, match="dt"):
        CartesianDMP(**kwargs)


def test_time_grid_bounds_when_loading_a_file():
    d = DMP(2).to_dict()
    d["args"]["dt"] = 1e-300
    from mp_gym.policies import from_dict

    with pytest.raises(ValueError, match=str(MAX_TIME_SAMPLES)):
        from_dict(d)
    with pytest.raises(ValueError, match="run_t"):
        DMP(2).open_loop(run_t=1e9)


def test_promp_imitate_rejects_non_increasing_times():
    T = np.linspace(0.0, 1.0, 20)
    Y = np.sin(T)[:, None]
    with pytest.raises(ValueError, match="strictly increasing"):
        ProMP(1, 5).imitate([T[::-1]], [Y])


@pytest.mark.parametrize("bad", [["a"] * 20, [True] * 20, np.ones(20) * 1j])
def test_weights_must_be_real_numbers(bad):
    with pytest.raises(ValueError, match="real numbers"):
        DMP(2).set_weights(bad)


def test_a_rollout_beyond_the_magnitude_bound_raises():
    from mp_gym.errors import NonFiniteStateError
    from mp_gym.policies._kernel_primitive import MAX_STATE_MAGNITUDE

    dmp = DMP(2).set_weights(np.full(20, 1e300))
    with pytest.raises(NonFiniteStateError, match="MAX_STATE_MAGNITUDE"):
        dmp.open_loop()
    with pytest.raises(NonFiniteStateError):
        dmp.open_loop_batch(np.full((2, 20), 1e300))
    assert MAX_STATE_MAGNITUDE == 1e12
    DMP(2).set_weights(np.full(20, 1e3)).open_loop()  # large but physical: fine
