"""``run_targets`` against ``step`` on a *successful* episode of every registered task, and the
vectorised reward terms (``_batch_terms``) against the per-step hooks.

``test_run_targets.py`` drives every id with wandering actions (clipping, no success); here
each task replays its first successful shipped demonstration (the commanded poses and gripper
commands, absolute mode, from the demonstration's reset seed and context), so the hold
counter, ``success_any``, the terminal and sparse terms and the task's success metrics are
exercised where they matter. Every comparison is exact: both paths run the same
floating-point operations.
"""

import math

import gymnasium as gym
import numpy as np
import pytest

import mp_gym  # noqa: F401  (registers the ids)
from mp_gym.assets import asset_path
from mp_gym.envs import poses_to_actions
from mp_gym.envs._env_kernel import rotvec_to_quat
from mp_gym.envs._episode import run_targets
from mp_gym.envs._task_hooks import TaskHooks
from mp_gym.specs import TASKS
from tests.envs.test_env_contract import ENV_IDS

SPEC_OF_ID = {spec.env_id: spec for spec in TASKS.values()}
_EPISODES: dict[str, tuple] = {}


def test_every_step_based_id_has_a_task_spec() -> None:
    assert set(ENV_IDS) <= set(SPEC_OF_ID), "a registered task without a TaskSpec"
    assert {"mp_gym/PandaReach-v0", "mp_gym/PandaBoxPush-v0", "mp_gym/DualPandaPanelRotate-v0",
            "mp_gym/PandaPickPlace-v0", "mp_gym/PandaDoorOpen-v0"} <= set(ENV_IDS)


def _episode(env_id: str) -> tuple[int, np.ndarray, np.ndarray, dict]:
    """Reset seed, context, absolute actions (n, n_act) and env options of the task's first
    successful shipped demonstration (its commanded poses and gripper; cached)."""
    if env_id not in _EPISODES:
        spec = SPEC_OF_ID[env_id]
        demos = np.load(asset_path("demos", spec.demo_file))
        i = int(np.flatnonzero(demos["success"])[0])
        options = {"action_mode": "absolute", "max_delta_pos": 10.0, "max_delta_rot": math.pi}
        env = gym.make(env_id, **options).unwrapped
        n = env.episode_steps + 1  # the demonstration's poses, the last one held to the end
        poses = demos["Y"][i].reshape(demos["T"].size, env.n_arms, 7)[:n]
        poses = np.concatenate([poses, np.repeat(poses[-1:], n - poses.shape[0], axis=0)])
        gripper = spec.gripper
        if "gripper" in demos.files:  # timed events: the command of every pose
            gripper = demos["gripper"][i][:n]
            gripper = np.concatenate([gripper, np.repeat(gripper[-1:], n - gripper.size)])[1:]
        actions = poses_to_actions(env, poses, gripper)
        env.close()
        _EPISODES[env_id] = (int(demos["seeds"][i]), demos["contexts"][i], actions, options)
    return _EPISODES[env_id]


def _targets(env, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The pose targets and gripper commands that ``step`` forms from absolute actions."""
    poses = np.zeros((actions.shape[0], env.n_arms, 7))
    grip = np.ones((actions.shape[0], env.n_arms))
    for a, index in enumerate(env._pose_index):
        poses[:, a, :3] = actions[:, index.start:index.start + 3]
        rotation = np.ascontiguousarray(actions[:, index.start + 3:index.stop])
        poses[:, a, 3:] = rotvec_to_quat(rotation)
        if any(offset == index.stop for offset, _, _ in env._grip_index):
            grip[:, a] = actions[:, index.stop]
    return poses, grip


def _reset(env, seed: int, context: np.ndarray) -> None:
    env.reset(seed=seed, options={"context": context})


@pytest.mark.parametrize("variant", ["dense", "temporal_sparse", "sparse"])
@pytest.mark.parametrize("env_id", ENV_IDS)
def test_successful_episode_run_targets_equals_step(env_id: str, variant: str) -> None:
    seed, context, actions, options = _episode(env_id)
    stepped = gym.make(env_id, reward_variant=variant, **options).unwrapped
    batch = gym.make(env_id, reward_variant=variant, **options).unwrapped
    _reset(stepped, seed, context)
    total, info = 0.0, {}
    for action in actions[:stepped.episode_steps]:
        obs, reward, _, truncated, info = stepped.step(action)
        total += reward
        if truncated:
            break
    assert info["is_success"], f"{env_id}: the replayed demonstration does not succeed"
    _reset(batch, seed, context)
    poses, grip = _targets(batch, actions)
    outcome = batch.run_targets(poses, grip)
    assert outcome.episode_return == total
    assert outcome.info == info  # every reward term, metric, flag and the success bookkeeping
    assert outcome.success == info["is_success"]
    np.testing.assert_array_equal(batch._last_obs, obs)
    assert (batch._step_count, batch._hold, batch._success_any) == (
        stepped._step_count, stepped._hold, stepped._success_any)
    stepped.close()
    batch.close()


@pytest.mark.parametrize("variant", ["dense", "temporal_sparse", "sparse"])
@pytest.mark.parametrize("env_id", ENV_IDS)
def test_vectorised_terms_equal_the_per_step_hooks(env_id: str, variant: str) -> None:
    """A task's ``_batch_terms`` (scored once per episode) gives exactly what its per-step
    hooks give after every control step; tasks without it are scored by the hooks."""
    seed, context, actions, options = _episode(env_id)
    env = gym.make(env_id, reward_variant=variant, **options).unwrapped
    if type(env)._batch_terms is TaskHooks._batch_terms:
        pytest.skip(f"{env_id} has no vectorised terms: run_targets scores it by its per-step "
                    "hooks (test_successful_episode_run_targets_equals_step)")
    poses, grip = _targets(env, actions)
    outcomes = []
    for batch in (True, False):
        _reset(env, seed, context)
        outcomes.append((run_targets(env, poses, grip, True, batch), env._last_obs.copy(),
                         env._hold, env._success_any))
    (vectorised, obs_v, hold_v, any_v), (hooks, obs_h, hold_h, any_h) = outcomes
    assert vectorised.episode_return == hooks.episode_return
    assert vectorised.info == hooks.info
    assert vectorised.info["success_any"]
    np.testing.assert_array_equal(obs_v, obs_h)
    assert (hold_v, any_v) == (hold_h, any_h)
    for name, a, b in zip(vectorised.trajectory._fields, vectorised.trajectory,
                          hooks.trajectory, strict=True):
        np.testing.assert_array_equal(a, b, err_msg=name)
    env.close()
