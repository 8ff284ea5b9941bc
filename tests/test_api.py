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


HEAVY = ('mujoco', 'gymnasium', 'torch', 'cma', 'stable_baselines3', 'ray', 'matplotlib')


@pytest.mark.parametrize("module", ["mp_gym", "mp_gym.policies", "mp_gym.specs"])
def test_light_modules_import_neither_gymnasium_mujoco_torch_nor_cma(module):
    code = (f"import sys, {module}; "
            f"print(sorted(m for m in {HEAVY!r} if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout.strip()
    assert out == "[]", out


@pytest.mark.parametrize("order", [
    "import mp_gym, gymnasium as gym",
    "import gymnasium as gym, mp_gym",
    "import importlib.util, mp_gym; importlib.util.find_spec('gymnasium'); import gymnasium as gym",
])
def test_ids_are_registered_whichever_is_imported_first(order):
    code = (f"{order}; env = gym.make('mp_gym/PandaReach-v0'); "
            "print(type(env.unwrapped).__name__, "
            "sum(i.startswith('mp_gym/') for i in gym.registry))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout.strip()
    from mp_gym._registration import environments

    assert out == f"PandaReach {len(environments())}", out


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
