"""Public names, docstrings, doctests and light imports of the evaluators and the optimiser."""

from __future__ import annotations

import doctest
import importlib
import inspect
import subprocess
import sys

import pytest

MODULES = ["mp_gym.evaluators", "mp_gym.optimize"]
DOCTESTED = ["mp_gym.optimize", "mp_gym._evaluators._serial", "mp_gym._checkpoint",
             "mp_gym._learning_curve", "mp_gym._toy_tasks"]


@pytest.mark.parametrize("name", MODULES)
def test_exported_names_exist_and_are_documented(name):
    module = importlib.import_module(name)
    for attr in module.__all__:
        assert hasattr(module, attr), f"{name}.__all__ lists {attr!r} but it is missing"
        obj = getattr(module, attr)
        if inspect.isclass(obj) or inspect.isfunction(obj):  # not the type alias
            assert obj.__doc__, f"{name}.{attr} has no docstring"


@pytest.mark.parametrize("name", DOCTESTED)
def test_doctests_run(name):
    assert doctest.testmod(importlib.import_module(name), verbose=False).failed == 0


def test_importing_them_loads_neither_cma_ray_matplotlib_nor_tqdm():
    code = ("import sys, mp_gym.evaluators, mp_gym.optimize; "
            "print(sorted(m for m in ('cma', 'ray', 'matplotlib', 'tqdm', 'mujoco') "
            "if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout.strip()
    assert out == "[]", out


def test_ray_evaluator_without_ray_names_the_extra(monkeypatch):
    from mp_gym.evaluators import RayEvaluator

    monkeypatch.setitem(sys.modules, "ray", None)  # import ray -> ImportError
    with pytest.raises(ImportError, match=r'pip install "mp_gym\[ray\]"'):
        RayEvaluator(lambda: None)
