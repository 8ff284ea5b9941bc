"""``MPGymEnv.run_targets`` (the batch episode loop) against ``step`` on every registered task.

The reference is the step loop itself: the same absolute actions stepped one by one. The two
must agree bit for bit (return, info, success, final observation), in every reward variant.
"""

import gymnasium as gym
import numpy as np
import pytest

import mp_gym  # noqa: F401  (registers the ids)
from mp_gym.envs._env_kernel import rotvec_to_quat
from mp_gym.policies._rotations import quaternion_exp, quaternion_log, quaternion_product
from tests.envs.test_env_contract import ENV_IDS


def _actions(env, seed: int, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Absolute actions (n, n_act) wandering about the home targets, some outside the Box;
    the equivalent pose targets (n, n_arms, 7) and gripper commands (n, n_arms)."""
    rng = np.random.default_rng(seed)
    t = np.arange(1, n + 1) * env.dt
    actions = np.zeros((n, env.action_space.shape[0]))
    grip = np.zeros((n, env.n_arms))
    poses = np.zeros((n, env.n_arms, 7))
    for a, index in enumerate(env._pose_index):
        pos, quat = env.target_pose(a)
        phase = rng.uniform(0, 2 * np.pi, 3)
        actions[:, index.start:index.start + 3] = pos + 0.05 * np.sin(2.0 * t[:, None] + phase)
        wobble = quaternion_exp(0.2 * np.sin(1.5 * t[:, None] + phase))
        actions[:, index.start + 3:index.stop] = quaternion_log(quaternion_product(wobble, quat))
        actions[n // 3, index.start] = 5.0  # far outside the workspace: clipped
    for offset, _, _ in env._grip_index:
        actions[:, offset] = np.sin(3.0 * t) * 1.2  # beyond ±1 at the peaks: clipped
    clipped = np.clip(actions, env._act_low, env._act_high)
    for a, index in enumerate(env._pose_index):
        poses[:, a, :3] = actions[:, index.start:index.start + 3]
        poses[:, a, 3:] = rotvec_to_quat(
            np.ascontiguousarray(clipped[:, index.start + 3:index.stop]))
        grip_entry = [o for o, _, _ in env._grip_index if index.stop <= o < index.stop + 1]
        if grip_entry:
            grip[:, a] = actions[:, grip_entry[0]]
    return actions, poses, grip


@pytest.mark.parametrize("variant", ["dense", "temporal_sparse", "sparse"])
@pytest.mark.parametrize("env_id", ENV_IDS)
def test_run_targets_equals_step_bit_for_bit(env_id: str, variant: str) -> None:
    kwargs = {"action_mode": "absolute", "reward_variant": variant, "episode_duration": 1.0}
    stepped = gym.make(env_id, **kwargs).unwrapped
    batch = gym.make(env_id, **kwargs).unwrapped
    stepped.reset(seed=3)
    actions, poses, grip = _actions(stepped, 3, stepped.episode_steps)
    total, info, rewards = 0.0, {}, []
    for action in actions:
        obs, reward, _, truncated, info = stepped.step(action)
        total += reward
        rewards.append(reward)
    assert truncated
    batch.reset(seed=3)
    outcome = batch.run_targets(poses, grip, record=True)
    assert outcome.episode_return == total
    assert outcome.info == info
    assert outcome.success == info["is_success"]
    np.testing.assert_array_equal(batch._last_obs, obs)
    assert outcome.trajectory.tcp.shape == (stepped.episode_steps, stepped.n_arms, 13)
    assert any(outcome.trajectory.flags & 2)  # the clipped step was flagged
    with pytest.raises(gym.error.ResetNeeded):
        batch.run_targets(poses, grip)


def test_run_targets_continues_after_steps_and_checks_input() -> None:
    env = gym.make("mp_gym/PandaReach-v0", action_mode="absolute").unwrapped
    env.reset(seed=0)
    actions, poses, grip = _actions(env, 0, 20)
    for action in actions[:5]:
        env.step(action)
    outcome = env.run_targets(poses[5:], grip[5:])
    assert env._step_count == 20 and not outcome.info.get("error")
    with pytest.raises(ValueError, match="poses"):
        env.run_targets(np.zeros((3, 2, 7)))
    bad = poses.copy()
    bad[2, 0, 1] = np.nan
    with pytest.raises(ValueError, match="finite"):
        env.run_targets(bad)


@pytest.mark.parametrize("variant", ["dense", "sparse"])
def test_successful_reach_by_run_targets_equals_step(variant: str) -> None:
    """The demonstrator succeeds: the hold counter and success_any agree as well."""
    from mp_gym.envs.panda_reach import PandaReach, demonstrate, poses_to_actions

    stepped = PandaReach(action_mode="absolute", reward_variant=variant)
    batch = PandaReach(action_mode="absolute", reward_variant=variant)
    stepped.reset(seed=5)
    actions = poses_to_actions(stepped, demonstrate(stepped)[1])
    total = 0.0
    for action in actions:
        _, reward, _, _, info = stepped.step(action)
        total += reward
    assert info["is_success"]
    batch.reset(seed=5)
    poses = np.concatenate([actions[:, None, :3], rotvec_to_quat(
        np.ascontiguousarray(actions[:, 3:6]))[:, None]], axis=-1)
    outcome = batch.run_targets(poses, actions[:, 6])
    assert outcome.success and outcome.info == info and outcome.episode_return == total
