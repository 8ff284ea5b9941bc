"""Test-wide setup: the headless renderer is chosen before any test imports mujoco.

(``render_mode="human"`` and the default GLFW backend abort the process on machines without
a screen; EGL works with no extra package.)
"""

import os

os.environ.setdefault("MUJOCO_GL", "egl")
