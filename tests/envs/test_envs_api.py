"""Public API of mp_gym.envs, import hygiene and the docstring examples."""

import doctest
import subprocess
import sys

import pytest

import mp_gym.envs
from mp_gym.envs import _scene, rewards


def test_all_names_exist() -> None:
    for name in mp_gym.envs.__all__:
        assert hasattr(mp_gym.envs, name), name


def test_importing_mp_gym_registers_ids_without_mujoco() -> None:
    code = (
        "import sys, mp_gym, gymnasium as gym; "
        "assert 'mp_gym/PandaReach-v0' in gym.registry; "
        "assert 'mujoco' not in sys.modules, 'import mp_gym must not import mujoco'"
    )
    subprocess.run([sys.executable, "-c", code], check=True)


@pytest.mark.parametrize("module", [_scene, rewards], ids=lambda m: m.__name__)
def test_docstring_examples_run(module) -> None:
    result = doctest.testmod(module)
    assert result.attempted > 0 and result.failed == 0
