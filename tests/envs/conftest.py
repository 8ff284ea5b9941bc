"""Shared fixtures of the environment tests; selects the headless renderer before mujoco loads."""

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import mujoco
import pytest


@pytest.fixture(scope="session")
def panda_model() -> mujoco.MjModel:
    """The shipped Panda model on its own (no scene)."""
    from mp_gym.assets import asset_path

    return mujoco.MjModel.from_xml_path(str(asset_path("panda", "panda.xml")))
