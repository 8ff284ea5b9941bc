"""Safe persistence: round trips over the whole registry, hostile input, atomic saves."""

import copy
import json
import os
import pickle

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import mp_gym.policies  # noqa: F401 - registers every persistent class
from mp_gym.errors import PersistenceError
from mp_gym.policies import (
    ProMP,
    from_dict,
    read_json,
    read_pickle,
    read_yaml,
    write_json,
    write_pickle,
    write_yaml,
)
from mp_gym.policies import _persistence as persistence
from mp_gym.policies import _persistence_files as files

REGISTRY = persistence.registered_classes()
FORMATS = {
    "dict": (lambda obj: obj.to_dict(), from_dict),
    "json": (files.dumps_json, files.loads_json),
    "yaml": (files.dumps_yaml, files.loads_yaml),
    "pickle": (files.dumps_pickle, files.loads_pickle),
}
LOADERS = [files.loads_json, files.loads_yaml, files.loads_pickle]


def _promp_dict():
    return ProMP._example(np.random.default_rng(0)).to_dict()


@pytest.mark.parametrize("name", sorted(REGISTRY))
@pytest.mark.parametrize("fmt", sorted(FORMATS))
def test_round_trip_reproduces_rollout_exactly(name, fmt):
    cls = REGISTRY[name]
    assert hasattr(cls, "_example") and hasattr(cls, "_rollout"), (
        f"{name} must provide _example(rng) and _rollout() (see mp_gym.policies._persistence)")
    original = cls._example(np.random.default_rng(42))
    dump, load = FORMATS[fmt]
    restored = load(dump(original))
    assert type(restored) is cls
    assert np.array_equal(restored._rollout(), original._rollout())
    assert restored.to_dict() == original.to_dict()


@pytest.mark.parametrize("fmt", ["json", "yaml", "pickle"])
def test_file_round_trip(tmp_path, fmt):
    writer, reader = {"json": (write_json, read_json), "yaml": (write_yaml, read_yaml),
                      "pickle": (write_pickle, read_pickle)}[fmt]
    promp = ProMP._example(np.random.default_rng(1))
    path = tmp_path / f"promp.{fmt}"
    writer(path, promp)
    again = reader(path)
    T = np.linspace(0.0, 2.0, 33)
    assert np.array_equal(again.mean_trajectory(T), promp.mean_trajectory(T))
    assert np.array_equal(again.weight_cov, promp.weight_cov)
    assert sorted(os.listdir(tmp_path)) == [path.name]  # no temporary file left behind


def test_large_seed_is_not_mistaken_for_a_size():
    from mp_gym.policies import GaussianMixture

    gmm = GaussianMixture(2, random_state=2**40)
    assert from_dict(gmm.to_dict()).random_state == 2**40


def test_unfitted_object_round_trips():
    restored = from_dict(ProMP(3, 4).to_dict())
    assert (restored.n_dims, restored.n_weights_per_dim) == (3, 4)
    assert not hasattr(restored, "weight_mean_")


def test_class_method_checks_the_type():
    d = _promp_dict()
    assert isinstance(ProMP.from_dict(d), ProMP)


@pytest.mark.parametrize(
    ("mutate", "message"),
    [
        (lambda d: d.update({"class": "os.system"}), "`class` must be one of"),
        (lambda d: d.update({"class": "Persistent"}), "`class` must be one of"),
        (lambda d: d.pop("state"), "missing"),
        (lambda d: d.update({"extra": 1}), "unexpected"),
        (lambda d: d.update({"format": "pickle"}), "`format`"),
        (lambda d: d.update({"format_version": 2}), "format_version"),
        (lambda d: d.update({"format_version": True}), "format_version"),
        (lambda d: d.update({"format_version": np.ones(2)}), "format_version"),
        (lambda d: d.update({"format": np.array(["mp_gym"])}), "`format`"),
        (lambda d: d["args"].update({"n_dims": 3}), "shape"),
        (lambda d: d["args"].update({"n_dims": "2"}), "integer"),
        (lambda d: d["args"].update({"bogus": 1}), "bogus"),
        (lambda d: d["state"]["weight_mean_"]["__ndarray__"].update({"shape": [9]}),
         "values but shape"),
        (lambda d: d["state"]["weight_mean_"]["__ndarray__"].update({"dtype": "object"}),
         "dtype"),
        (lambda d: d["state"]["weight_mean_"]["__ndarray__"]["data"].__setitem__(0, "x"),
         "float64"),
        (lambda d: d["state"]["weight_mean_"]["__ndarray__"]["data"].__setitem__(0, float("nan")),
         "finite"),
        (lambda d: d["state"]["weight_mean_"]["__ndarray__"].update({"shape": [10**9, 10**9]}),
         "values in total"),
        (lambda d: d["args"].update({"n_dims": 10**6, "n_weights_per_dim": 10**6}),
         "multiply"),
        (lambda d: d["state"].pop("weight_cov_"), "weight_cov_"),
    ],
)
def test_bad_dictionaries_raise_persistence_error(mutate, message):
    d = _promp_dict()
    mutate(d)
    with pytest.raises(PersistenceError, match=message):
        from_dict(d)
    assert issubclass(PersistenceError, ValueError)


def test_yaml_tags_and_aliases_are_refused(tmp_path):
    hostile = [
        "!!python/object/apply:os.system ['echo pwned > {}']".format(tmp_path / "pwned"),
        "format: !!python/name:os.system mp_gym\n",
        "a: &x [1, 2]\nb: *x\n",
        "format: !custom mp_gym\n",
    ]
    for text in hostile:
        with pytest.raises(PersistenceError):
            files.loads_yaml(text)
    assert not (tmp_path / "pwned").exists()


def test_pickle_with_globals_is_refused(tmp_path):
    class Boom:
        def __reduce__(self):
            return (os.system, (f"echo pwned > {tmp_path / 'pwned'}",))

    for payload in (pickle.dumps(Boom()), pickle.dumps(ProMP(1, 2))):
        with pytest.raises(PersistenceError, match="only plain data"):
            files.loads_pickle(payload)
    assert not (tmp_path / "pwned").exists()


def test_json_non_finite_and_truncated():
    text = files.dumps_json(ProMP._example(np.random.default_rng(2))).decode()
    with pytest.raises(PersistenceError, match="non-finite"):
        files.loads_json(text.replace("[", "[NaN, ", 1))
    with pytest.raises(PersistenceError, match="not a valid JSON"):
        files.loads_json(text[: len(text) // 2])
    with pytest.raises(PersistenceError, match="nested"):
        d = _promp_dict()
        d["args"] = json.loads('{"n_dims": ' + "[" * 100 + "]" * 100 + "}")
        files.loads_json(json.dumps(d))
    with pytest.raises(PersistenceError, match="not a valid JSON"):
        files.loads_json("[" * 100_000 + "]" * 100_000)  # RecursionError in the parser


def test_file_size_cap(tmp_path, monkeypatch):
    path = tmp_path / "big.json"
    write_json(path, ProMP._example(np.random.default_rng(3)))
    monkeypatch.setattr(files, "MAX_FILE_BYTES", 100)
    with pytest.raises(PersistenceError, match="bytes"):
        read_json(path)


def test_interrupted_save_keeps_the_old_file(tmp_path, monkeypatch):
    path = tmp_path / "promp.json"
    write_json(path, ProMP(1, 2))
    before = path.read_bytes()

    def crash(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(files.os, "replace", crash)
    with pytest.raises(KeyboardInterrupt):
        write_json(path, ProMP._example(np.random.default_rng(4)))
    assert path.read_bytes() == before
    assert sorted(os.listdir(tmp_path)) == ["promp.json"]


def test_saving_non_persistent_or_non_finite_fails_cleanly(tmp_path):
    with pytest.raises(PersistenceError, match="only registered"):
        write_json(tmp_path / "x.json", object())
    promp = ProMP(1, 2)
    promp.weight_mean_ = np.array([np.inf, 0.0])
    promp.weight_cov_ = np.eye(2)
    with pytest.raises(PersistenceError, match="non-finite"):
        write_json(tmp_path / "x.json", promp)
    assert not (tmp_path / "x.json").exists()


def test_registry_rejects_foreign_classes():
    class Foreign(persistence.Persistent):
        pass

    with pytest.raises(ValueError, match="only mp_gym classes"):
        persistence.register_persistent(Foreign)


# --- property-based fuzzing: only PersistenceError ever escapes a loader ------------------
_json_values = st.recursive(
    st.none() | st.booleans() | st.integers() | st.floats() | st.text(max_size=8),
    lambda children: st.lists(children, max_size=4)
    | st.dictionaries(st.text(max_size=8), children, max_size=4),
    max_leaves=30,
)
_FUZZ = settings(max_examples=150, deadline=None,
                 suppress_health_check=[HealthCheck.too_slow])


@_FUZZ
@given(st.binary(max_size=300))
def test_fuzz_random_bytes(data):
    for load in LOADERS:
        with pytest.raises(PersistenceError):
            load(data)


@_FUZZ
@given(_json_values)
def test_fuzz_random_structures(tree):
    with pytest.raises(PersistenceError):
        from_dict(tree)
    for text in (json.dumps(tree).encode(), pickle.dumps(tree)):
        for load in (files.loads_json, files.loads_pickle):
            try:
                load(text)
            except PersistenceError:
                pass


def _paths(tree, prefix=()):
    yield prefix
    if isinstance(tree, dict):
        for k, v in tree.items():
            yield from _paths(v, (*prefix, k))
    elif isinstance(tree, list):
        for i, v in enumerate(tree):
            yield from _paths(v, (*prefix, i))


_VALID = _promp_dict()
_VALID_PATHS = [p for p in _paths(_VALID) if p]


@_FUZZ
@given(st.sampled_from(_VALID_PATHS), _json_values)
def test_fuzz_mutated_valid_object(path, replacement):
    d = copy.deepcopy(_VALID)
    node = d
    for key in path[:-1]:
        node = node[key]
    node[path[-1]] = replacement
    for dump, load in (FORMATS["dict"], (None, files.loads_json),
                       (None, files.loads_yaml)):
        try:
            if dump is None:
                text = json.dumps(d).encode()
                obj = load(text)
            else:
                obj = load(d)
        except PersistenceError:
            continue
        # accepted: the object is valid and usable
        obj._rollout() if hasattr(obj, "weight_mean_") else None


@settings(max_examples=60, deadline=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
@given(st.binary(max_size=200) | _json_values.map(lambda t: json.dumps(t).encode()))
def test_fuzz_file_readers(tmp_path, data):
    path = tmp_path / "fuzz.bin"
    path.write_bytes(data)
    for read in (read_json, read_yaml, read_pickle):
        with pytest.raises(PersistenceError):
            read(path)


@_FUZZ
@given(st.integers(min_value=0, max_value=200), st.binary(min_size=1, max_size=4))
def test_fuzz_truncated_and_corrupted_saves(cut, junk):
    promp = ProMP._example(np.random.default_rng(5))
    for dump, load in (FORMATS["json"], FORMATS["yaml"], FORMATS["pickle"]):
        data = dump(promp)
        for broken in (data[: len(data) * cut // 201], data[:cut] + junk + data[cut + 1:]):
            try:
                obj = load(broken)
            except PersistenceError:
                continue
            assert isinstance(obj, ProMP)  # a harmless change (e.g. whitespace) still loads
