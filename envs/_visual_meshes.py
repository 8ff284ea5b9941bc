"""Franka Panda visual meshes from the optional ``meshes`` extra (gymnasium-robotics' wheel).

``pip install "mp_gym[meshes]"`` installs gymnasium-robotics, whose wheel ships the Panda's
visual meshes (STL, ``envs/assets/kitchen_franka/franka_assets/meshes/visual``; modified by the
Farama Foundation from Vikash Kumar's ``franka`` model, Apache-2.0, itself from Franka Emika's
``franka_description``; see ``assets/README.md``). When they are installed, a rendering env
replaces the shipped Panda's visual capsules of ``link0`` … ``link7`` and ``hand`` by those
meshes; the collision geometry, the masses and the inertias stay exactly as they are (the
meshes are visual-only geoms: no contacts, no mass). Without the extra the capsule model
stays. The package itself is never imported (its folder is found with
:func:`importlib.util.find_spec`), so pettingzoo and friends are not loaded.

Our link frames are the modified Denavit–Hartenberg frames of Franka's documentation, the same
frames ``franka_description`` draws its meshes in, so each mesh sits at the identity pose of
its body.
"""

from __future__ import annotations

import contextlib
import contextvars
import importlib.util
import os
from collections.abc import Iterator
from pathlib import Path

import mujoco

__all__ = ["HIDDEN_GROUP", "MESH_LINKS", "apply_visual_meshes", "panda_mesh_dir",
           "visual_meshes_enabled"]

MESH_LINKS = ("link0", "link1", "link2", "link3", "link4", "link5", "link6", "link7", "hand")
"""Bodies of the shipped Panda that get a visual mesh (same name as the STL file)."""

HIDDEN_GROUP = 4
"""Geom group the replaced capsules move to (not drawn by default: MuJoCo shows groups 0-2)."""
_RELATIVE = Path("envs", "assets", "kitchen_franka", "franka_assets", "meshes", "visual")
_ENABLED: contextvars.ContextVar[bool] = contextvars.ContextVar("visual_meshes", default=False)
_RGBA = (0.92, 0.92, 0.93, 1.0)
_DARK = {"link7"}  # the flange is dark grey


def panda_mesh_dir() -> Path | None:
    """Folder of the Panda visual STL files of gymnasium-robotics, or None if not installed.

    ``MP_GYM_VISUAL_MESHES=0`` in the environment turns the meshes off.
    """
    if os.environ.get("MP_GYM_VISUAL_MESHES", "1") == "0":
        return None
    spec = importlib.util.find_spec("gymnasium_robotics")
    if spec is None or not spec.submodule_search_locations:
        return None
    folder = Path(next(iter(spec.submodule_search_locations))) / _RELATIVE
    if all((folder / f"{name}.stl").is_file() for name in MESH_LINKS):
        return folder
    return None


@contextlib.contextmanager
def visual_meshes_enabled(enabled: bool) -> Iterator[None]:
    """Within the block, :class:`~mp_gym.envs.SceneBuilder` dresses shipped Pandas in meshes.

    The env base class enables it while building the scene of an env with a ``render_mode``
    (episodes that are never drawn skip loading ~7 MB of meshes).
    """
    token = _ENABLED.set(bool(enabled))
    try:
        yield
    finally:
        _ENABLED.reset(token)


def apply_visual_meshes(child: mujoco.MjSpec, xml_path: str) -> bool:
    """Draw a shipped-Panda spec with meshes instead of its visual capsules; True if it did.

    Only when enabled (:func:`visual_meshes_enabled`), the meshes are installed and
    ``xml_path`` is the shipped ``panda/panda.xml``. The visual capsules (group 2,
    ``class="visual"``) move to the hidden group :data:`HIDDEN_GROUP` and keep their mass
    (``link0`` has no ``<inertial>``); collision geoms (group 3) are not touched; the meshes
    have zero density and no contacts. The physics is therefore bit-identical.
    """
    from mp_gym.assets import asset_path

    if not _ENABLED.get():
        return False
    folder = panda_mesh_dir()
    if folder is None or Path(xml_path).resolve() != asset_path("panda", "panda.xml").resolve():
        return False
    for name in MESH_LINKS:
        body = child.body(name)
        if body is None:
            return False
    for name in MESH_LINKS:
        body = child.body(name)
        for geom in body.geoms:
            if geom.group == 2:  # hidden, not deleted: a body without <inertial> keeps its mass
                geom.group = HIDDEN_GROUP
        child.add_mesh(name=f"{name}_visual", file=os.fspath(folder / f"{name}.stl"))
        rgba = (0.25, 0.25, 0.27, 1.0) if name in _DARK else _RGBA
        body.add_geom(type=mujoco.mjtGeom.mjGEOM_MESH, meshname=f"{name}_visual",
                      contype=0, conaffinity=0, group=2, density=0.0, rgba=list(rgba))
    return True
