"""Export of the shipped demonstration sets (``assets/demos/*.npz``) as Minari datasets.

Each shipped demonstration is a sequence of commanded TCP poses; :func:`export_demo_set`
executes it again in its step-based task and records the episode with
:mod:`mp_gym._minari`'s recorder (same layout as ``mp-gym record-demos``).
"""

from __future__ import annotations

import os
from typing import Any

import numpy as np

from mp_gym._minari import (
    _EpisodeRecorder,
    _make,
    _target_path,
    _write,
    dataset_id_for,
    require_minari,
)

__all__ = ["export_demo_set"]


def _follow_actions(env: Any, pose: np.ndarray, gripper: float) -> np.ndarray:
    """Delta action that moves every arm's target to ``pose`` (n_arms, 7) from where it is."""
    from mp_gym.envs._demo_tools import world_rotvec

    action = np.zeros(env.action_space.shape)
    col = 0
    for k, arm in enumerate(env.arms):
        pos, quat = env.target_pose(k)
        action[col:col + 3] = pose[k, :3] - pos
        action[col + 3:col + 6] = world_rotvec(quat, pose[k, 3:])
        col += 6
        if arm.gripper_actuator_id >= 0:
            action[col] = gripper
            col += 1
    return action


def export_demo_set(env_id: str, output: str | os.PathLike[str], *,
                    dataset_id: str | None = None) -> Any:
    """Write a shipped demonstration set (``assets/demos``) as a Minari dataset.

    Each demonstration is executed again in the step-based task, from the reset seed and the
    context it was generated with: every step's action moves the controller's target to the
    next recorded pose (delta actions; the gripper is held as the demonstrator held it), so the
    episodes carry observations, rewards and infos like :func:`record_demonstrations`'
    (``infos["target_pose"]`` equals the shipped ``Y`` up to round-off).

    Returns
    -------
    minari.MinariDataset
        Id ``mp_gym/<Task>/shipped-v0`` unless ``dataset_id`` is given.
    """
    from mp_gym._checks import check_choice
    from mp_gym.assets import asset_path
    from mp_gym.specs import TASKS, task_spec

    require_minari()
    check_choice(env_id, "env_id", tuple(spec.env_id for spec in TASKS.values()))
    dataset_id = dataset_id or dataset_id_for(env_id, "shipped")
    _target_path(output, dataset_id)
    with np.load(asset_path("demos", task_spec(env_id).demo_file), allow_pickle=False) as data:
        T, Y, contexts, seeds = data["T"], data["Y"], data["contexts"], data["seeds"]
    env = _make(env_id, None)
    base = env.unwrapped
    gripper = task_spec(env_id).gripper  # the constant gripper action of the task
    poses = Y.reshape(Y.shape[0], Y.shape[1], -1, 7)
    if T[0] == 0.0:  # the first sample is the start pose itself
        poses = poses[:, 1:]
    with _EpisodeRecorder(base) as recorder:
        for i in range(Y.shape[0]):
            # each demonstration was recorded under its own training seed at its context
            base.reset(seed=int(seeds[i]), options={"context": contexts[i]})
            for pose in poses[i]:
                _, _, terminated, truncated, _ = base.step(_follow_actions(base, pose, gripper))
                if terminated or truncated:
                    break
    try:
        return _write(env, recorder.episodes, output, dataset_id, "mp_gym shipped "
                      f"demonstration set ({task_spec(env_id).demo_file}), replayed",
                      f"the {Y.shape[0]} shipped demonstrations of {env_id}, executed again")
    finally:
        env.close()
