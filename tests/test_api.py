"""The public API: every exported name exists, and imports stay light."""

import importlib
import subprocess
import sys

import pytest

PACKAGES = ["mp_gym", "mp_gym.policies", "mp_gym.envs", "mp_gym.assets"]


@pytest.mark.parametrize("name", PACKAGES)
def test_all_names_exist(name):
    module = importlib.import_module(name)
    exported = getattr(module, "__all__", [])
    assert len(exported) == len(set(exported)), "duplicate names in __all__"
    for attr in exported:
        assert hasattr(module, attr), f"{name}.__all__ lists {attr!r} but it is missing"


def test_policies_import_neither_mujoco_torch_nor_cma():
    code = ("import sys, mp_gym.policies; "
            "print(sorted(m for m in ('mujoco', 'torch', 'cma', 'gymnasium.envs.mujoco', "
            "'stable_baselines3', 'ray', 'matplotlib') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout.strip()
    assert out == "[]", out


def test_public_callables_have_docstrings():
    import mp_gym.policies as policies

    missing = [n for n in policies.__all__
               if callable(getattr(policies, n)) and not getattr(policies, n).__doc__]
    assert not missing, missing


def test_doctests_of_the_primitives_run():
    import doctest

    import mp_gym.policies as policies

    failures = 0
    for name in policies.__all__:
        obj = getattr(policies, name)
        module = importlib.import_module(obj.__module__) if hasattr(obj, "__module__") else None
        if module is not None:
            failures += doctest.testmod(module, verbose=False).failed
    assert failures == 0
