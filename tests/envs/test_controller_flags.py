"""The controller's honesty flags in ``info`` and the per-physics-step sensor peaks."""

import math

import mujoco
import numpy as np
import pytest

from mp_gym.envs._base import MPGymEnv
from mp_gym.envs._scene import Scene, SceneBuilder, panda
from mp_gym.envs.panda_reach import PandaReach

FLAGS = ("target_clipped", "joint_limit_saturated", "ik_unreachable")


def _quiet(info: dict) -> bool:
    return not any(info[k] for k in FLAGS)


def test_a_reachable_move_raises_no_flag() -> None:
    env = PandaReach()
    env.reset(seed=0)
    action = np.zeros(7)
    action[6] = 1.0
    for k in range(40):  # forward, speeding up to 10 cm/s over 0.4 s
        action[0] = 0.002 * min(1.0, (k + 1) / 20)
        *_, info = env.step(action)
        assert _quiet(info) and info["ik_residual"] < 1e-3 and info["ik_residual_angle"] < 1e-3
    assert info["ik_residual"] < 1e-5  # at constant speed FK(q_ref) lands on the target


def test_workspace_clip_is_flagged_in_both_action_modes() -> None:
    env = PandaReach(action_mode="absolute")
    env.reset(seed=0)
    pos, _ = env.target_pose()
    action = np.concatenate([pos, [math.pi, 0.0, 0.0], [1.0]])
    *_, info = env.step(action)
    assert not info["target_clipped"]
    action[2] = env.workspace_high[2] + 0.1
    *_, info = env.step(action)
    assert info["target_clipped"] and info["action_clipped"]
    delta = PandaReach()
    delta.reset(seed=0)
    up = np.array([0.0, 0.0, delta.max_delta_pos, 0.0, 0.0, 0.0, 1.0])
    z0 = delta.target_pose()[0][2]  # the randomised start: about 0.52 m high
    flagged = [delta.step(up)[4]["target_clipped"] for _ in range(40)]
    # steps of max_delta_pos cross the workspace top after (top - z0) / step of them
    first = math.floor((delta.workspace_high[2] - z0) / delta.max_delta_pos)
    assert not any(flagged[:first]) and all(flagged[first + 1:])


def test_unreachable_target_is_flagged_with_its_residual() -> None:
    env = PandaReach(action_mode="absolute", max_delta_pos=0.004)  # target at 0.2 m/s
    env.reset(seed=0)
    _, quat = env.target_pose()
    far = np.array([0.85, 0.5, 0.8])  # 1.14 m from the shoulder: the Panda reaches 0.855 m
    rotvec = 2 * math.acos(quat[0]) * quat[1:] / np.linalg.norm(quat[1:])
    action = np.concatenate([far, rotvec, [1.0]])
    infos = [env.step(action)[4] for _ in range(100)]
    assert infos[-1]["ik_unreachable"]
    assert infos[-1]["ik_residual"] > 0.1  # metres: the target runs on, out of reach
    assert infos[0]["ik_residual"] < infos[-1]["ik_residual"] / 10


def test_joint_seven_at_its_limit_is_flagged() -> None:
    env = PandaReach()
    env.reset(seed=0)
    yaw = np.array([0.0, 0.0, 0.0, 0.0, 0.0, env.max_delta_rot, 1.0])  # about the TCP axis
    infos = []
    while not (infos and infos[-1]["joint_limit_saturated"]) and len(infos) < 100:
        infos.append(env.step(yaw)[4])
    assert 20 < len(infos) < 100  # q7 starts 2.1 rad from the bound, 0.1 rad per step
    q7 = env.controller.reference(0)[0][6]
    low = env.arms[0].joint_range[6, 0] + env.controller.limit_margin
    # held at the range minus the margin (within the step it may brake back off it)
    assert q7 == pytest.approx(low, abs=0.05)
    more = [env.step(yaw)[4] for _ in range(5)]
    assert all(i["joint_limit_saturated"] for i in more)
    assert more[-1]["ik_unreachable"] and more[-1]["ik_residual_angle"] > 0.3  # runs away


class _SensorTask(MPGymEnv):
    """One Panda with a joint-velocity and an actuator-force sensor (no task terms)."""

    context_low = np.zeros(1)
    context_high = np.ones(1)

    def _build_scene(self) -> Scene:
        builder = SceneBuilder()
        builder.add_arm(panda())
        builder.spec.add_sensor(type=mujoco.mjtSensor.mjSENS_JOINTVEL,
                                objtype=mujoco.mjtObj.mjOBJ_JOINT, objname="joint4")
        builder.spec.add_sensor(type=mujoco.mjtSensor.mjSENS_ACTUATORFRC,
                                objtype=mujoco.mjtObj.mjOBJ_ACTUATOR, objname="actuator2")
        return builder.compile()

    def _sample_context(self) -> np.ndarray:
        return np.zeros(1)

    def success_tolerances(self) -> dict[str, float]:
        return {}

    def _success(self) -> bool:
        return False

    def _task_reward_terms(self) -> tuple[dict, dict]:
        return {}, {}


def test_sensor_peaks_are_the_maximum_over_the_physics_steps() -> None:
    """frame_skip = 1: the peak is |sensordata|; frame_skip = 10: at least that, and exactly
    the maximum over the ten physics steps (replayed one physics step per env step)."""
    one = _SensorTask(frame_skip=1, action_mode="absolute")
    ten = _SensorTask(frame_skip=10, action_mode="absolute")
    assert ten.sensor_peaks.shape == (2,)
    for env in (one, ten):
        env.reset(seed=0)
    pos, quat = ten.target_pose()
    rotvec = 2 * math.acos(quat[0]) * quat[1:] / np.linalg.norm(quat[1:])
    action = np.concatenate([pos + [0.0, 0.0, -0.02], rotvec, [1.0]])
    ten.step(action)
    ten.step(action)
    assert np.all(ten.sensor_peaks >= np.abs(ten.data.sensordata))
    one.step(action)
    np.testing.assert_array_equal(one.sensor_peaks, np.abs(one.data.sensordata))
    peaks = ten.sensor_peaks.copy()
    ten.reset(seed=0)
    target = np.concatenate([action[:3], _rotvec_quat(rotvec)])
    outcome = ten.run_targets(np.stack([target, target])[:, None], 1.0, record=True)
    np.testing.assert_array_equal(outcome.trajectory.sensor_peaks[1], peaks)


def _rotvec_quat(r: np.ndarray) -> np.ndarray:
    from mp_gym.envs._env_kernel import rotvec_to_quat

    return rotvec_to_quat(np.ascontiguousarray(r[None]))[0]
