"""Gymnasium ids of the mp_gym environments.

Registration uses entry-point strings, so importing :mod:`mp_gym` does not import mujoco.
Add a task with one entry in :data:`ENVIRONMENTS`.
"""

from __future__ import annotations

from typing import Any

from gymnasium.envs.registration import register, registry

__all__ = ["ENVIRONMENTS", "register_environments"]

ENVIRONMENTS: dict[str, tuple[str, dict[str, Any]]] = {
    "mp_gym/PandaReach-v0": ("mp_gym.envs.panda_reach:PandaReach", {}),
    "mp_gym/PandaBoxPush-v0": ("mp_gym.envs.panda_box_push:PandaBoxPush", {}),
    "mp_gym/DualPandaPanelRotate-v0": (
        "mp_gym.envs.dual_panda_panel_rotate:DualPandaPanelRotate", {}
    ),
    "mp_gym/PandaReach-CartesianDMP-v0": (
        "mp_gym.episodic:EpisodicMPEnv", {"task": "PandaReach", "primitive": "CartesianDMP"}
    ),
    "mp_gym/PandaReach-ProMP-v0": (
        "mp_gym.episodic:EpisodicMPEnv", {"task": "PandaReach", "primitive": "ProMP"}
    ),
    "mp_gym/DualPandaPanelRotate-DualCartesianDMP-v0": (
        "mp_gym.episodic:EpisodicMPEnv",
        {"task": "DualPandaPanelRotate", "primitive": "DualCartesianDMP"},
    ),
    "mp_gym/PandaBoxPush-CartesianDMP-v0": (
        "mp_gym.episodic:EpisodicMPEnv", {"task": "PandaBoxPush", "primitive": "CartesianDMP"}
    ),
    "mp_gym/PandaPickPlace-v0": ("mp_gym.envs.panda_pick_place:PandaPickPlace", {}),
    "mp_gym/PandaPickPlace-CartesianDMP-v0": (
        "mp_gym.episodic:EpisodicMPEnv", {"task": "PandaPickPlace", "primitive": "CartesianDMP"}
    ),
    "mp_gym/PandaPickPlace-ProMP-v0": (
        "mp_gym.episodic:EpisodicMPEnv", {"task": "PandaPickPlace", "primitive": "ProMP"}
    ),
    "mp_gym/PandaDoorOpen-v0": ("mp_gym.envs.panda_door_open:PandaDoorOpen", {}),
    "mp_gym/PandaDoorOpen-CartesianDMP-v0": (
        "mp_gym.episodic:EpisodicMPEnv", {"task": "PandaDoorOpen", "primitive": "CartesianDMP"}
    ),
    "mp_gym/PandaDoorOpen-ProMP-v0": (
        "mp_gym.episodic:EpisodicMPEnv", {"task": "PandaDoorOpen", "primitive": "ProMP"}
    ),
}
"""Environment id -> (entry point, default keyword arguments)."""


def register_environments() -> None:
    """Register every id of :data:`ENVIRONMENTS` that is not registered yet (idempotent)."""
    for env_id, (entry_point, kwargs) in ENVIRONMENTS.items():
        if env_id not in registry:
            register(id=env_id, entry_point=entry_point, kwargs=dict(kwargs))


register_environments()
