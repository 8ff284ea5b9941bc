"""Actuator-side gravity compensation, joint friction and the published Panda limits."""

import mujoco
import numpy as np

from mp_gym.envs._robots import PANDA_FRICTION_LOSS
from mp_gym.envs._scene import SceneBuilder, panda


def _panda_scene():
    builder = SceneBuilder()
    builder.add_arm(panda())
    scene = builder.compile()
    data = mujoco.MjData(scene.model)
    mujoco.mj_resetDataKeyframe(scene.model, data, scene.home_key)
    mujoco.mj_forward(scene.model, data)
    return scene, data


def test_gravity_compensation_goes_through_the_actuators() -> None:
    scene, data = _panda_scene()
    model, dofs = scene.model, scene.arms[0].dof_adr
    joints = scene.arms[0].joint_ids
    assert np.all(model.jnt_actgravcomp[joints])
    np.testing.assert_array_equal(model.jnt_actfrcrange[joints, 1], [87] * 4 + [12] * 3)
    for _ in range(50):  # hold the home posture
        mujoco.mj_step(model, data)
    assert np.all(data.qfrc_passive[dofs] == 0.0)  # not a passive force any more
    assert abs(data.qfrc_gravcomp[dofs[1]]) > 20.0  # joint 2 carries the arm (N·m)
    # the actuator force holds compensation + servo torque, within the joint's limits
    residual = data.qfrc_actuator[dofs] - data.qfrc_gravcomp[dofs]
    np.testing.assert_allclose(residual, data.actuator_force[scene.arms[0].actuator_ids],
                               atol=1e-9)


def test_gravity_compensation_counts_against_the_torque_limit() -> None:
    """With joint 2's limit below its gravity torque the arm sags: the budget is shared."""
    scene, data = _panda_scene()
    model, arm = scene.model, scene.arms[0]
    q0 = data.qpos[arm.qpos_adr].copy()
    data.ctrl[arm.actuator_ids] = q0
    model.jnt_actfrcrange[arm.joint_ids[1]] = [-5.0, 5.0]
    for _ in range(500):
        mujoco.mj_step(model, data)
        assert abs(data.qfrc_actuator[arm.dof_adr[1]]) <= 5.0 + 1e-9
    assert abs(data.qpos[arm.qpos_adr[1]] - q0[1]) > 0.3  # rad: it could not hold


def test_joint_friction_is_the_published_identification() -> None:
    scene, _ = _panda_scene()
    dofs = scene.arms[0].dof_adr
    np.testing.assert_array_equal(scene.model.dof_frictionloss[dofs], PANDA_FRICTION_LOSS)
    # half the sigmoid amplitude phi_1 of Gaz et al. (2019)
    phi1 = np.array([0.54615, 0.87224, 0.64068, 1.2794, 0.83904, 0.30301, 0.56489])
    np.testing.assert_allclose(PANDA_FRICTION_LOSS, phi1 / 2, atol=1e-4)


def test_reference_stays_within_the_acceleration_and_jerk_limits() -> None:
    """A reach demonstration stepped at 50 Hz: the reference obeys the Franka limits at every
    physics step; without the limits the same targets exceed them (the check can fail)."""
    import dataclasses

    from mp_gym.envs._robots import PANDA_ACCELERATION_LIMITS, PANDA_JERK_LIMITS
    from mp_gym.envs.panda_reach import PandaReach, demonstrate, poses_to_actions

    peaks = {}
    limited_panda = dataclasses.replace(panda(), acceleration_limits=PANDA_ACCELERATION_LIMITS,
                                        jerk_limits=PANDA_JERK_LIMITS)
    for name, robot in (("limited", limited_panda), ("unlimited", panda())):
        env = PandaReach(robot=robot)
        env.reset(seed=2)
        for action in poses_to_actions(env, demonstrate(env, start=env.target_pose(0))[1]):
            *_, info = env.step(action)
        assert info["is_success"]
        peaks[name] = env.controller.peaks(0)
    limited, unlimited = peaks["limited"], peaks["unlimited"]
    assert np.all(limited["acceleration"] <= np.array(PANDA_ACCELERATION_LIMITS) * (1 + 1e-9))
    assert np.all(limited["jerk"] <= np.array(PANDA_JERK_LIMITS) * (1 + 1e-9))
    assert np.any(unlimited["acceleration"] > PANDA_ACCELERATION_LIMITS)


def test_measured_acceleration_is_the_velocity_change_per_physics_step() -> None:
    """``peaks()["measured_acceleration"]`` is max |Δq̇| / dt over the physics steps (reference:
    the same episode stepped one physics step per control step, differenced in NumPy), not
    ``data.qacc``: with the implicitfast integrator qacc is the explicit acceleration before the
    servos' implicit damping, several times the acceleration the joints really have."""
    from mp_gym.envs.panda_reach import PandaReach, demonstrate

    env = PandaReach(frame_skip=1, action_mode="absolute")
    env.reset(seed=10003)
    _, poses = demonstrate(env, start=env.target_pose(0))
    dt = env.model.opt.timestep
    dofs = env.arms[0].dof_adr
    finite, explicit = np.zeros(7), np.zeros(7)
    velocity = env.data.qvel[dofs].copy()
    for pose in poses[1:101]:  # the first 0.2 s, 100 physics steps
        env.run_targets(pose.reshape(1, 1, 7), 1.0)
        finite = np.maximum(finite, np.abs(env.data.qvel[dofs] - velocity) / dt)
        explicit = np.maximum(explicit, np.abs(env.data.qacc[dofs]))
        velocity = env.data.qvel[dofs].copy()
    measured = env.controller.peaks(0)["measured_acceleration"]
    np.testing.assert_allclose(measured, finite, rtol=1e-12, atol=1e-12)
    # joints 1 and 3 start a counter-rotation (the nullspace pull) at the first physics step:
    # qacc reads 21 rad/s² there, the joints accelerate at a few rad/s²
    assert explicit[[0, 2]].min() > 3.0 * finite[[0, 2]].max()
