"""Packaging: every package is listed, and the built wheel works outside the repository.

The wheel test builds the wheel, installs it into a fresh virtual environment in a temporary
folder (dependencies from the package index, as a user would get them), imports every
module from outside the repository and runs a DMP there. It takes about a minute.
"""

from __future__ import annotations

import os
import subprocess
import sys
import tomllib
import venv
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
FOLDER_OF_PACKAGE = {"mp_gym": "mp_gym", "mp_gym.policies": "policies",
                     "mp_gym.envs": "envs", "mp_gym.assets": "assets"}


def _config() -> dict:
    return tomllib.loads((ROOT / "pyproject.toml").read_text())


def _packages_on_disk() -> set[str]:
    found = set()
    for package, folder in FOLDER_OF_PACKAGE.items():
        for init in (ROOT / folder).rglob("__init__.py"):
            relative = init.parent.relative_to(ROOT / folder)
            found.add(".".join([package, *relative.parts]))
    return found


def test_every_package_folder_is_listed():
    listed = set(_config()["tool"]["setuptools"]["packages"])
    missing = _packages_on_disk() - listed
    assert not missing, f"add these packages to [tool.setuptools] packages: {sorted(missing)}"
    stale = listed - _packages_on_disk()
    assert not stale, f"listed packages without a folder: {sorted(stale)}"


def test_package_dir_mapping():
    mapping = _config()["tool"]["setuptools"]["package-dir"]
    assert mapping == FOLDER_OF_PACKAGE
    assert not (ROOT / "conftest.py").exists(), "conftest.py belongs under tests/"


def _modules() -> list[str]:
    names = []
    for package, folder in FOLDER_OF_PACKAGE.items():
        for path in sorted((ROOT / folder).rglob("*.py")):
            relative = path.relative_to(ROOT / folder).with_suffix("")
            parts = [p for p in relative.parts if p != "__init__"]
            if path.name == "__main__.py":
                continue
            names.append(".".join([package, *parts]))
        for path in sorted((ROOT / folder).rglob("*.pyx")):
            relative = path.relative_to(ROOT / folder).with_suffix("")
            names.append(".".join([package, *relative.parts]))
    return names


SMOKE = """
import importlib, sys, numpy as np
for name in sys.argv[1:]:
    importlib.import_module(name)
import mp_gym
from mp_gym.policies import DMP
assert 'site-packages' in mp_gym.__file__, mp_gym.__file__
T = np.linspace(0, 1, 101)
Y = np.column_stack([T ** 2 * (3 - 2 * T), np.sin(np.pi * T) ** 2])  # at rest at both ends
_, Y2 = DMP(2, n_weights_per_dim=20).imitate(T, Y).open_loop()
assert abs(Y2 - Y).max() < 1e-2, abs(Y2 - Y).max()  # 20 RBFs reproduce it to ~1e-3
print("wheel ok", len(sys.argv) - 1, "modules")
"""


@pytest.mark.slow
def test_wheel_installs_and_imports_in_a_fresh_environment(tmp_path):
    dist = tmp_path / "dist"
    subprocess.run([sys.executable, "-m", "build", "--wheel", "--outdir", str(dist), str(ROOT)],
                   check=True, capture_output=True, text=True, timeout=900)
    wheels = list(dist.glob("mp_gym-*.whl"))
    assert len(wheels) == 1, wheels
    env_dir = tmp_path / "venv"
    venv.create(env_dir, with_pip=True)
    python = env_dir / "bin" / "python"
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME")}
    install = subprocess.run([str(python), "-m", "pip", "install", "--quiet", str(wheels[0])],
                             capture_output=True, text=True, timeout=1200, env=env)
    assert install.returncode == 0, install.stderr[-3000:]
    run = subprocess.run([str(python), "-c", SMOKE, *_modules()], capture_output=True,
                         text=True, timeout=600, cwd=tmp_path, env=env)
    assert run.returncode == 0, run.stderr[-3000:]
    assert "wheel ok" in run.stdout
