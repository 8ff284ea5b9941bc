"""Task specs and run specs: what a task is, and what a run is, as frozen records.

- :class:`TaskSpec`: one per task (ids, entry point, episodic adapter, demonstrations,
  primitive defaults); :data:`TASKS` lists them, :func:`task_spec` finds one by id or name.
  Add a task with its env module in ``envs/`` and its spec module in ``mp_gym/_specs/``
  (one line in :data:`_SPEC_MODULES`).
- :class:`RunSpec`: one optimisation or RL run (task, primitive, mode, θ layout, objective,
  env options, seed, algorithm settings), to and from JSON and YAML; every run folder holds
  its ``config.yaml``.

Importing this module imports neither gymnasium nor mujoco.
"""

from __future__ import annotations

import importlib

from mp_gym._specs._run import MODES, RunSpec
from mp_gym._specs._task import TaskAdapter, TaskSpec

__all__ = ["MODES", "TASKS", "RunSpec", "TaskAdapter", "TaskSpec", "task_name", "task_spec"]

_SPEC_MODULES = (
    "mp_gym._specs.panda_reach",
    "mp_gym._specs.panda_box_push",
    "mp_gym._specs.dual_panda_panel_rotate",
    "mp_gym._specs.panda_pick_place",
    "mp_gym._specs.panda_door_open",
)
"""One module per task; each defines ``SPEC``."""

TASKS: dict[str, TaskSpec] = {
    spec.name: spec for spec in (importlib.import_module(m).SPEC for m in _SPEC_MODULES)
}
"""Task name -> :class:`TaskSpec`."""


def task_name(env_id: str) -> str:
    """``"mp_gym/PandaReach-v0"``, ``"mp_gym/PandaReach-ProMP-v0"``, ``"PandaReach-v0"`` or
    ``"PandaReach"`` -> ``"PandaReach"`` (no check)."""
    return str(env_id).split("/")[-1].split("-")[0]


def task_spec(env_id: str) -> TaskSpec:
    """The :class:`TaskSpec` of a task id or name; ``ValueError`` naming the known tasks."""
    if not isinstance(env_id, str):
        raise ValueError(f"`env_id` must be a task id string such as 'mp_gym/PandaReach-v0'; "
                         f"got {type(env_id).__name__} {env_id!r}")
    spec = TASKS.get(task_name(env_id))
    if spec is None:
        raise ValueError(f"`env_id` must name a known task, one of "
                         f"{[s.env_id for s in TASKS.values()]}; got {env_id!r}")
    return spec
