"""Gymnasium ids of the mp_gym environments, from the task specs (:data:`mp_gym.specs.TASKS`).

Per task: ``mp_gym/<Task>-v0`` (the step-based env) and ``mp_gym/<Task>-<Primitive>-v0``
(the episodic env of each primitive the task supports). Registration uses entry-point strings,
so it imports neither mujoco nor the envs.

``import mp_gym`` does not import gymnasium (``import mp_gym.policies`` must stay light):
:func:`install` registers the ids at once when gymnasium is already imported, and otherwise
as soon as it is (a post-import hook on the module ``gymnasium``), so both
``import mp_gym; import gymnasium`` and the reverse order make the ids available.
"""

from __future__ import annotations

import importlib.abc
import importlib.machinery
import sys
from types import ModuleType
from typing import Any

__all__ = ["environments", "install", "register_environments"]


def environments() -> dict[str, tuple[str, dict[str, Any]]]:
    """Environment id -> (entry point, default keyword arguments), from the task specs."""
    from mp_gym.specs import TASKS

    out: dict[str, tuple[str, dict[str, Any]]] = {}
    for spec in TASKS.values():
        out[spec.env_id] = (spec.entry_point, {})
    for spec in TASKS.values():
        for primitive in spec.primitives:
            out[spec.episodic_id(primitive)] = (
                "mp_gym.episodic:EpisodicMPEnv", {"task": spec.name, "primitive": primitive})
    return out


def register_environments() -> None:
    """Register every mp_gym id that is not registered yet (idempotent; imports gymnasium)."""
    from gymnasium.envs.registration import register, registry

    for env_id, (entry_point, kwargs) in environments().items():
        if env_id not in registry:
            register(id=env_id, entry_point=entry_point, kwargs=dict(kwargs))


class _Loader(importlib.abc.Loader):
    """Runs the real loader of ``gymnasium``, then registers the mp_gym ids (and retires the
    hook)."""

    def __init__(self, loader: importlib.abc.Loader) -> None:
        self._loader = loader

    def create_module(self, spec: importlib.machinery.ModuleSpec) -> ModuleType | None:
        return self._loader.create_module(spec)

    def exec_module(self, module: ModuleType) -> None:
        self._loader.exec_module(module)
        sys.meta_path[:] = [f for f in sys.meta_path if not isinstance(f, _GymnasiumHook)]
        register_environments()

    def __getattr__(self, name: str) -> Any:  # get_source, is_package, resource readers
        return getattr(self._loader, name)


class _GymnasiumHook(importlib.abc.MetaPathFinder):
    """Meta-path finder that wraps the loader of the top-level module ``gymnasium`` (the
    other finders locate it; a mere ``find_spec`` leaves the hook in place)."""

    _busy = False

    def find_spec(self, fullname: str, path: Any, target: Any = None
                  ) -> importlib.machinery.ModuleSpec | None:
        if fullname != "gymnasium" or self._busy:
            return None
        self._busy = True
        try:
            for finder in sys.meta_path:
                find = None if finder is self else getattr(finder, "find_spec", None)
                spec = None if find is None else find(fullname, path, target)
                if spec is not None:
                    if spec.loader is not None:
                        spec.loader = _Loader(spec.loader)
                    return spec
            return None
        finally:
            self._busy = False


def install() -> None:
    """Make the ids available now (gymnasium imported) or when gymnasium is imported."""
    if "gymnasium" in sys.modules:
        register_environments()
    elif not any(isinstance(f, _GymnasiumHook) for f in sys.meta_path):
        sys.meta_path.insert(0, _GymnasiumHook())
