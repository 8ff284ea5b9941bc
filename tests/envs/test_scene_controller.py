"""Scene composition (one/two arms, bring-your-own-robot) and the Cartesian controller."""

import mujoco
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from mp_gym.assets import asset_path
from mp_gym.envs._controller import CartesianController
from mp_gym.envs._scene import DUAL_ARM_Y, SceneBuilder, panda, robot_from_mjcf, ur5e_like


def _scene(robots, ys):
    builder = SceneBuilder()
    prefixes = [""] if len(robots) == 1 else ["left_", "right_"]
    for robot, prefix, y in zip(robots, prefixes, ys, strict=True):
        builder.add_arm(robot, prefix=prefix, pos=(0.0, y, 0.0))
    scene = builder.compile()
    data = mujoco.MjData(scene.model)
    mujoco.mj_resetDataKeyframe(scene.model, data, scene.home_key)
    mujoco.mj_forward(scene.model, data)
    return scene, data


def test_dual_arm_scene_has_combined_home_keyframe() -> None:
    scene, data = _scene([panda(), panda()], [DUAL_ARM_Y, -DUAL_ARM_Y])
    assert scene.model.nkey == 1 and scene.model.key(0).name == "home"
    assert [a.prefix for a in scene.arms] == ["left_", "right_"]
    assert scene.model.opt.integrator == mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    assert scene.model.opt.timestep == 0.002
    for arm in scene.arms:
        np.testing.assert_array_equal(data.qpos[arm.qpos_adr], arm.home_qpos)
    left, right = (data.site_xpos[a.site_id] for a in scene.arms)
    np.testing.assert_allclose(left * [1, -1, 1], right, atol=1e-12)
    assert data.ncon == 0
    assert np.all(scene.model.body_gravcomp[scene.model.jnt_bodyid[scene.arms[1].joint_ids]] == 1)


def test_bring_your_own_robot_rejects_missing_names() -> None:
    path = asset_path("ur5e_like", "ur5e_like.xml")
    with pytest.raises(ValueError, match="TCP site 'tool0' not found"):
        robot_from_mjcf(path, [f"ur_joint{i}" for i in range(1, 7)], "tool0")
    with pytest.raises(ValueError, match="joint 'elbow' not found"):
        robot_from_mjcf(path, ["ur_joint1", "elbow"], "flange")
    with pytest.raises(FileNotFoundError):
        robot_from_mjcf("/nonexistent/arm.xml", ["j"], "s")


@pytest.mark.parametrize("robot", [panda, ur5e_like], ids=["panda", "ur5e_like"])
@pytest.mark.parametrize("seed", range(3))
def test_kernel_kinematics_match_mujoco_and_finite_differences(robot, seed: int) -> None:
    scene, data = _scene([robot()], [0.1])
    model, arm = scene.model, scene.arms[0]
    ctrl = CartesianController(model, data, scene.arms)
    rng = np.random.default_rng(seed)
    q = rng.uniform(arm.joint_range[:, 0], arm.joint_range[:, 1])
    pos, quat, jac = ctrl.forward_kinematics(0, q)
    data.qpos[arm.qpos_adr] = q
    mujoco.mj_kinematics(model, data)
    mujoco.mj_comPos(model, data)
    # Same transforms in another order of floating-point operations: 1e-12.
    np.testing.assert_allclose(pos, data.site_xpos[arm.site_id], atol=1e-12)
    expected = np.zeros(4)
    mujoco.mju_mat2Quat(expected, data.site_xmat[arm.site_id])
    np.testing.assert_allclose(quat, expected * np.sign(expected[0]), atol=1e-12)
    jp, jr = np.zeros((3, model.nv)), np.zeros((3, model.nv))
    mujoco.mj_jacSite(model, data, jp, jr, arm.site_id)
    np.testing.assert_allclose(jac, np.vstack([jp, jr])[:, arm.dof_adr], atol=1e-12)
    # Central differences with h = 1e-6: truncation O(h^2) ~ 1e-12, rounding ~ 1e-10.
    h = 1e-6
    for j in range(arm.n_joints):
        dq = np.zeros(arm.n_joints)
        dq[j] = h
        p1, q1, _ = ctrl.forward_kinematics(0, q + dq)
        p0, q0, _ = ctrl.forward_kinematics(0, q - dq)
        np.testing.assert_allclose((p1 - p0) / (2 * h), jac[:3, j], atol=1e-8)
        r1, r0 = Rotation.from_quat(q1[[1, 2, 3, 0]]), Rotation.from_quat(q0[[1, 2, 3, 0]])
        np.testing.assert_allclose((r1 * r0.inv()).as_rotvec() / (2 * h), jac[3:, j], atol=1e-8)


def _min_jerk_move(p0, q0, dp, yaw, duration=2.0, dt=0.002):
    """Desired pose and twist samples of a minimum-jerk move with a yaw about world z."""
    n = round(duration / dt) + 1
    tau = np.arange(n) * dt / duration
    s = 10 * tau**3 - 15 * tau**4 + 6 * tau**5
    sd = (30 * tau**2 - 60 * tau**3 + 30 * tau**4) / duration
    pos = p0 + s[:, None] * dp
    rot = Rotation.from_rotvec(np.outer(s * yaw, [0, 0, 1])) * Rotation.from_quat(q0[[1, 2, 3, 0]])
    vel = np.zeros((n, 6))
    vel[:, :3] = sd[:, None] * dp
    vel[:, 5] = sd * yaw
    return pos, rot, rot.as_quat()[:, [3, 0, 1, 2]], vel


def _tracking_errors(scene, data, moves):
    ctrl = CartesianController(scene.model, data, scene.arms)
    state = ctrl.tcp_state().copy()
    samples = [_min_jerk_move(state[a, :3], state[a, 3:7], *moves[a]) for a in range(len(moves))]
    n = samples[0][0].shape[0]
    pos = np.stack([s[0] for s in samples], axis=1)
    quat = np.stack([s[2] for s in samples], axis=1)
    vel = np.stack([s[3] for s in samples], axis=1)
    ep, eo = [], []
    for i in range(n):
        measured = ctrl.tcp_state()
        for a, s in enumerate(samples):
            ep.append(np.linalg.norm(measured[a, :3] - s[0][i]))
            actual = Rotation.from_quat(measured[a, [4, 5, 6, 3]])
            eo.append((actual * s[1][i].inv()).magnitude())
        ctrl.track(pos[i : i + 1], quat[i : i + 1], vel[i : i + 1])
    return np.sqrt(np.mean(np.square(ep))), np.degrees(np.sqrt(np.mean(np.square(eo))))


def test_tracking_minimum_jerk_move_with_60_degree_yaw() -> None:
    scene, data = _scene([panda()], [0.0])
    pos_rms, ori_rms = _tracking_errors(scene, data, [(np.array([0.1, 0.15, -0.1]), np.pi / 3)])
    # Measured 0.20 mm and 0.027 deg (TASKS.md bound: 1 mm, 0.2 deg);
    # dual arm 0.15 mm and 0.013 deg.
    assert pos_rms <= 1e-3
    assert ori_rms <= 0.2


def test_dual_arm_tracking() -> None:
    scene, data = _scene([panda(), panda()], [DUAL_ARM_Y, -DUAL_ARM_Y])
    moves = [(np.array([0.1, -0.1, -0.05]), np.pi / 3), (np.array([0.1, 0.1, -0.05]), -np.pi / 3)]
    pos_rms, ori_rms = _tracking_errors(scene, data, moves)
    assert pos_rms <= 1e-3
    assert ori_rms <= 0.2


def test_kinematic_plan_leaves_data_untouched_and_replays() -> None:
    scene, data = _scene([panda()], [0.0])
    ctrl = CartesianController(scene.model, data, scene.arms)
    state = ctrl.tcp_state().copy()
    pos, _, quat, vel = _min_jerk_move(state[0, :3], state[0, 3:7], np.array([0.1, 0, 0]), 0.5)
    before = (data.qpos.copy(), data.ctrl.copy(), data.time)
    plan = ctrl.track(pos[:, None], quat[:, None], vel[:, None], physics=False)
    np.testing.assert_array_equal(data.qpos, before[0])
    np.testing.assert_array_equal(data.ctrl, before[1])
    assert plan.n_done == len(pos) and plan.residual.max() < 1e-3
    _, done = ctrl.play(plan.ctrl)
    assert done == len(pos)
    np.testing.assert_allclose(ctrl.tcp_state()[0, :3], pos[-1], atol=2e-3)


def test_open_loop_fast_path_equals_closed_loop() -> None:
    """plan (kinematics only) + play gives bit-identical physics to tracking step by step."""
    scene, data = _scene([panda()], [0.0])
    ctrl = CartesianController(scene.model, data, scene.arms)
    state = ctrl.tcp_state().copy()
    pos, _, quat, vel = _min_jerk_move(state[0, :3], state[0, 3:7], np.array([0.1, 0.1, 0]), 0.6)
    args = (pos[:, None], quat[:, None], vel[:, None])
    plan = ctrl.track(*args, physics=False)
    qpos_fast, _ = ctrl.play(plan.ctrl)
    _, closed = _scene([panda()], [0.0])
    ctrl_closed = CartesianController(scene.model, closed, scene.arms)
    qpos_closed = []
    for i in range(len(pos)):
        ctrl_closed.track(*(a[i : i + 1] for a in args))
        qpos_closed.append(closed.qpos.copy())
    np.testing.assert_array_equal(qpos_fast, np.array(qpos_closed))


def test_reference_respects_joint_limits_without_velocity_spikes() -> None:
    scene, data = _scene([panda()], [0.0])
    arm = scene.arms[0]
    ctrl = CartesianController(scene.model, data, scene.arms)
    # start joint 4 inside the 0.02 rad margin band, then ask for a far unreachable pose
    data.qpos[arm.qpos_adr[3]] = arm.joint_range[3, 1] - 0.005
    mujoco.mj_forward(scene.model, data)
    ctrl.reset()
    state = ctrl.tcp_state().copy()
    n = 500
    pos = np.repeat(state[None, :, :3] + [1.0, 0.0, 0.0], n, 0)
    quat = np.repeat(state[None, :, 3:7], n, 0)
    plan = ctrl.track(pos, quat, physics=False)
    low, high = arm.joint_range.T
    assert np.all(plan.q[:, 0] >= low - 1e-12) and np.all(plan.q[:, 0] <= high + 1e-12)
    assert np.all(np.abs(plan.qd[:, 0]) <= arm.velocity_limits * (1 + 1e-9))


ODD_ARM = """
<mujoco model="odd_arm">
  <compiler angle="radian"/>
  <worldbody>
    <body name="base" pos="0.05 0 0" quat="0.9 0.1 0 0.2">
      <geom type="cylinder" size="0.05 0.02"/>
      <body name="l1" pos="0 0 0.1">
        <joint name="a1" axis="0.3 0.4 0.866" pos="0.01 0.02 0" ref="0.2" range="-3 3"/>
        <geom type="capsule" fromto="0 0 0 0 0 0.2" size="0.03"/>
        <body name="l2" pos="0 0.02 0.2" euler="0.3 -0.2 0.5">
          <joint name="a2" axis="1 0 0" pos="0 0 0.03" range="-2 2"/>
          <geom type="capsule" fromto="0 0 0 0.2 0 0" size="0.03"/>
          <body name="l3" pos="0.2 0 0">
            <joint name="a3" axis="0 1 0" range="-2 2"/>
            <geom type="capsule" fromto="0 0 0 0 0 0.15" size="0.02"/>
            <site name="tip" pos="0.01 0.02 0.15" euler="0.1 0.2 0.3"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
  <actuator>
    <position joint="a1" kp="100" kv="10"/>
    <position joint="a2" kp="100" kv="10"/>
    <position joint="a3" kp="100" kv="10"/>
  </actuator>
</mujoco>
"""


def test_bring_your_own_robot_with_general_axes_anchors_and_refs(tmp_path) -> None:
    """Kernel FK/Jacobian on a chain with tilted axes, joint anchors and refs."""
    path = tmp_path / "odd_arm.xml"
    path.write_text(ODD_ARM)
    robot = robot_from_mjcf(path, ["a1", "a2", "a3"], "tip", home_qpos=[0.2, 0.1, -0.1])
    builder = SceneBuilder(table=False)
    builder.add_arm(robot, pos=(0.1, -0.2, 0.3), yaw=0.7)
    scene = builder.compile()
    data = mujoco.MjData(scene.model)
    ctrl = CartesianController(scene.model, data, scene.arms)
    arm = scene.arms[0]
    rng = np.random.default_rng(5)
    for _ in range(10):
        q = rng.uniform(arm.joint_range[:, 0], arm.joint_range[:, 1])
        pos, quat, jac = ctrl.forward_kinematics(0, q)
        data.qpos[arm.qpos_adr] = q
        mujoco.mj_kinematics(scene.model, data)
        mujoco.mj_comPos(scene.model, data)
        np.testing.assert_allclose(pos, data.site_xpos[arm.site_id], atol=1e-12)
        expected = np.zeros(4)
        mujoco.mju_mat2Quat(expected, data.site_xmat[arm.site_id])
        np.testing.assert_allclose(quat, expected * np.sign(expected[0]), atol=1e-12)
        jp, jr = np.zeros((3, scene.model.nv)), np.zeros((3, scene.model.nv))
        mujoco.mj_jacSite(scene.model, data, jp, jr, arm.site_id)
        np.testing.assert_allclose(jac, np.vstack([jp, jr])[:, arm.dof_adr], atol=1e-12)


def test_bring_your_own_robot_needs_position_servos(tmp_path) -> None:
    path = tmp_path / "motor_arm.xml"
    servo = '<position joint="a3" kp="100" kv="10"/>'
    path.write_text(ODD_ARM.replace(servo, '<motor joint="a3"/>'))
    with pytest.raises(ValueError, match="position servo"):
        robot_from_mjcf(path, ["a1", "a2", "a3"], "tip")
