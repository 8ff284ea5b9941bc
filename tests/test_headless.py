"""Headless by default: ``import mp_gym`` picks EGL/OSMesa; a failed GL set-up is one clear error.

Each case runs in a subprocess with a clean environment (no DISPLAY, no MUJOCO_GL), since
MuJoCo reads MUJOCO_GL once, at import.
"""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

SCRIPT = """
import os, sys
{before}
import gymnasium as gym
import mp_gym
from mp_gym._gl import RenderingUnavailableError
print("MUJOCO_GL", os.environ.get("MUJOCO_GL"))
env = gym.make("mp_gym/PandaReach-v0", render_mode="rgb_array", width=64, height=48)
env.reset(seed=0)
try:
    print("frame", env.render().shape)
except RenderingUnavailableError as exc:
    print("error", exc)
env.reset(seed=1)
env.step(env.action_space.sample())
env.close()
print("usable")
"""


def _run(before: str = "", **extra: str) -> subprocess.CompletedProcess:
    env = {"PATH": os.environ.get("PATH", "/usr/bin:/bin"), "HOME": os.environ.get("HOME", "/"),
           **extra}
    return subprocess.run([sys.executable, "-c", SCRIPT.format(before=before)], env=env,
                          capture_output=True, text=True, timeout=300)


def test_import_selects_a_headless_platform():
    process = _run()
    assert process.returncode == 0, process.stderr
    lines = process.stdout.splitlines()
    assert lines[-1] == "usable"
    platform = lines[0].split()[1]
    if platform in ("egl", "osmesa"):
        assert lines[1] == "frame (48, 64, 3)", process.stdout
    else:  # a machine with neither: one clear error naming the fix, and the process goes on
        assert platform == "None" and lines[1].startswith("error cannot render")
        assert "MUJOCO_GL=egl" in lines[1]


def test_a_users_mujoco_gl_wins_and_fails_clearly_without_display():
    process = _run(MUJOCO_GL="glfw")
    assert process.returncode == 0, process.stderr  # no abort (exit 134) later
    lines = process.stdout.splitlines()
    assert lines[0] == "MUJOCO_GL glfw"
    assert lines[1].startswith("error cannot render: there is no display")
    assert "MUJOCO_GL=egl" in lines[1] and lines[-1] == "usable"


def test_mujoco_imported_first_is_explained():
    process = _run(before="import mujoco")
    assert process.returncode == 0, process.stderr
    lines = process.stdout.splitlines()
    assert lines[1].startswith("error cannot render: mujoco was imported before mp_gym")
    assert lines[-1] == "usable"


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="Linux platform selection")
def test_selection_rules():
    import mujoco  # noqa: F401

    from mp_gym import _gl

    assert _gl.select_platform({"MUJOCO_GL": "osmesa"}) == "osmesa"  # the user's choice
    assert _gl.select_platform({"DISPLAY": ":0"}) is None  # a screen: GLFW as usual
    environ: dict[str, str] = {}
    chosen = _gl.select_platform(environ)  # this process imported mujoco already
    assert chosen is None and "MUJOCO_GL" not in environ
