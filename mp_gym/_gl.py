"""Headless rendering by default: pick MuJoCo's OpenGL platform before ``mujoco`` loads.

MuJoCo reads ``MUJOCO_GL`` once, when ``mujoco`` is imported; unset, it tries GLFW, which
needs a display and otherwise fails at the first ``render()`` (and may abort the process
later). :func:`select_platform` runs on ``import mp_gym``: on Linux with no ``DISPLAY`` /
``WAYLAND_DISPLAY`` and no ``MUJOCO_GL``, it sets ``MUJOCO_GL=egl`` when an EGL display
initialises, else ``osmesa`` when libOSMesa exists. A user's ``MUJOCO_GL`` always wins.

:func:`open_renderer` creates ``mujoco.Renderer`` only when a platform is usable and turns
every set-up failure into one :class:`RenderingUnavailableError` naming the fix; the process
stays usable (no half-made GL context is left to abort it later).
"""

from __future__ import annotations

import ctypes
import ctypes.util
import os
import sys
from typing import Any

from mp_gym.errors import MPGymError

__all__ = ["RenderingUnavailableError", "open_renderer", "select_platform", "selected"]

_HEADLESS = ("egl", "osmesa")
_STATE: dict[str, Any] = {"platform": None, "reason": None}


class RenderingUnavailableError(MPGymError, RuntimeError):
    """No OpenGL platform for off-screen rendering (the message says how to get one)."""


def _egl_works() -> bool:
    """Whether an EGL display initialises without a window system, as MuJoCo's EGL backend
    opens it (``eglQueryDevicesEXT`` + ``eglGetPlatformDisplayEXT(EGL_PLATFORM_DEVICE_EXT)``)."""
    name = ctypes.util.find_library("EGL") or "libEGL.so.1"
    try:
        egl = ctypes.CDLL(name)
        egl.eglGetProcAddress.restype = ctypes.c_void_p
        egl.eglGetProcAddress.argtypes = [ctypes.c_char_p]
        egl.eglInitialize.argtypes = [ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p]
        egl.eglTerminate.argtypes = [ctypes.c_void_p]
        query_address = egl.eglGetProcAddress(b"eglQueryDevicesEXT")
        display_address = egl.eglGetProcAddress(b"eglGetPlatformDisplayEXT")
        if not query_address or not display_address:
            return False
        query = ctypes.CFUNCTYPE(ctypes.c_uint, ctypes.c_int, ctypes.POINTER(ctypes.c_void_p),
                                 ctypes.POINTER(ctypes.c_int))(query_address)
        get_display = ctypes.CFUNCTYPE(ctypes.c_void_p, ctypes.c_uint, ctypes.c_void_p,
                                       ctypes.c_void_p)(display_address)
        devices = (ctypes.c_void_p * 16)()
        count = ctypes.c_int(0)
        if not query(16, devices, ctypes.byref(count)):
            return False
        for i in range(count.value):
            display = get_display(_EGL_PLATFORM_DEVICE_EXT, devices[i], None)
            if display and egl.eglInitialize(display, None, None):
                egl.eglTerminate(display)
                return True
        return False
    except (OSError, AttributeError):
        return False


_EGL_PLATFORM_DEVICE_EXT = 0x313F


def _osmesa_exists() -> bool:
    return ctypes.util.find_library("OSMesa") is not None


def _has_display() -> bool:
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def select_platform(environ: Any = None) -> str | None:
    """Set ``MUJOCO_GL`` for a machine without a display (Linux); return the platform.

    Does nothing when ``MUJOCO_GL`` is set, a display exists, the system is not Linux, or
    ``mujoco`` is already imported (then it is too late; :func:`open_renderer` explains).
    """
    environ = os.environ if environ is None else environ
    if environ.get("MUJOCO_GL"):
        _STATE.update(platform=environ["MUJOCO_GL"].lower(), reason=None)
        return _STATE["platform"]
    if not sys.platform.startswith("linux") or _has_display():
        return None
    if "mujoco" in sys.modules:
        _STATE.update(platform=None, reason="mujoco was imported before mp_gym without "
                      "MUJOCO_GL and there is no display")
        return None
    if _egl_works():
        platform = "egl"
    elif _osmesa_exists():
        platform = "osmesa"
    else:
        _STATE.update(platform=None, reason="neither EGL (libEGL with a usable device) nor "
                      "OSMesa (libOSMesa, Debian: libosmesa6) is available")
        return None
    environ["MUJOCO_GL"] = platform
    environ.setdefault("PYOPENGL_PLATFORM", platform)
    _STATE.update(platform=platform, reason=None)
    return platform


def selected() -> str | None:
    """The platform :func:`select_platform` chose or found (None: GLFW/none)."""
    return _STATE["platform"]


def open_renderer(model: Any, height: int, width: int) -> Any:
    """``mujoco.Renderer(model, height, width)``, or one clear error.

    Raises
    ------
    RenderingUnavailableError
        No display and no headless platform, or the OpenGL context could not be created.
    """
    import mujoco

    fix = ("set MUJOCO_GL=egl (or osmesa, Debian package libosmesa6) before Python imports "
           "mujoco, e.g. `MUJOCO_GL=egl python ...`")
    active = os.environ.get("MUJOCO_GL", "").lower()
    if sys.platform.startswith("linux") and not _has_display() and active not in _HEADLESS:
        reason = _STATE["reason"] or "there is no display and MUJOCO_GL is not egl/osmesa"
        raise RenderingUnavailableError(f"cannot render: {reason}; {fix}")
    try:
        return mujoco.Renderer(model, height, width)
    except (mujoco.FatalError, ImportError, RuntimeError, OSError, AttributeError) as exc:
        raise RenderingUnavailableError(
            f"cannot render with MUJOCO_GL={active or 'unset'}: {type(exc).__name__}: "
            f"{' '.join(str(exc).split())[:200]}; {fix}") from exc
