"""DualPandaPanelRotate: friction grasp physics, internal wrench, slip, demonstrator, contract."""

import pickle

import mujoco
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from mp_gym.envs._panel import add_panel, panel_grasp_frames, panel_inertial
from mp_gym.envs.dual_panda_panel_rotate import (
    CLOSE_TIME,
    LIFT,
    LIFT_TIME,
    PANEL_CENTRE,
    DualPandaPanelRotate,
    demo_actions,
    demonstration,
)

NOMINAL = {"options": {"physics": "nominal"}}


@pytest.fixture(scope="module")
def env():
    e = DualPandaPanelRotate()
    yield e
    e.close()


def _run_demo(env, seed, context=None, physics=None, n=None):
    options = {"physics": physics} if physics is not None else {}
    if context is not None:
        options["context"] = context
    env.reset(seed=seed, options=options)
    infos, obs, rewards = [], [], []
    for action in demo_actions(env, demonstration(env.context, env.dt))[:n]:
        o, r, _, truncated, info = env.step(action)
        obs.append(o)
        rewards.append(r)
        infos.append(info)
        if truncated:
            break
    return np.array(obs), np.array(rewards), infos


def _lifted(env, context=(0.4, 1.3, 1.0), physics="nominal"):
    """Env after the grippers closed and the panel was lifted (nominal physics)."""
    n = round((CLOSE_TIME + LIFT_TIME + 0.1) / env.dt)
    _, _, infos = _run_demo(env, 0, np.array(context), physics, n=n)
    return infos[-1]


def test_panel_mass_and_inertia_follow_the_width_like_mujoco_computes_them():
    for width in (0.3, 0.5):
        mass, com, inertia = panel_inertial(width, -np.pi / 4)
        # reference: MuJoCo's own composition of the same geoms with per-geom masses
        spec = mujoco.MjSpec()
        body = spec.worldbody.add_body(name="p")
        body.add_freejoint()
        box = mujoco.mjtGeom.mjGEOM_BOX
        body.add_geom(type=box, size=[width / 2, 0.1, 0.006], mass=16.2 * width * 0.2)
        for k in range(2):
            frame = panel_grasp_frames(width, -np.pi / 4)[k]
            body.add_geom(type=box, size=[0.015, 0.025, 0.02], mass=0.1,
                          pos=[*frame[:2, 3], 0.006 + 0.02],
                          quat=[np.cos(-np.pi / 8), 0, 0, np.sin(-np.pi / 8)])
        model = spec.compile()
        assert mass == pytest.approx(model.body_mass[1], rel=1e-12)
        np.testing.assert_allclose(com, model.body_ipos[1], atol=1e-12)
        np.testing.assert_allclose(np.sort(np.linalg.eigvalsh(inertia)),
                                   np.sort(model.body_inertia[1]), rtol=1e-9)
    # the two halves of add_panel (rigid bodies either side of the mid-section sensor) compose
    # to the whole panel
    for width in (0.3, 0.5):
        parts = [panel_inertial(width, -np.pi / 4, 1.1, side=s) for s in ("left", "right")]
        mass, com, inertia = panel_inertial(width, -np.pi / 4, 1.1)
        assert sum(p[0] for p in parts) == pytest.approx(mass, rel=1e-12)
        np.testing.assert_allclose(sum(p[0] * p[1] for p in parts) / mass, com, atol=1e-12)
        total = sum(i + m * ((c - com) @ (c - com) * np.eye(3) - np.outer(c - com, c - com))
                    for m, c, i in parts)
        np.testing.assert_allclose(total, inertia, rtol=1e-9, atol=1e-12)
    with pytest.raises(ValueError, match="side"):
        panel_inertial(0.4, side="middle")
    # heavier with the width: the plate's mass follows its area
    assert panel_inertial(0.5)[0] - 0.2 == pytest.approx(5 / 3 * (panel_inertial(0.3)[0] - 0.2))


def test_compiled_model_carries_the_width_and_randomised_mass(env):
    for width, scale in ((0.3, 0.8), (0.5, 1.25)):
        env.reset(seed=0, options={"context": [width, 1.2, 1.0],
                                   "physics": {"panel_mass_scale": scale}})
        mass = panel_inertial(width, -np.pi / 4, scale)[0]
        assert sum(env.model.body_mass[b] for b in env._halves) == pytest.approx(mass)
        for plate in ("plate", "plate_right"):  # the two halves
            assert env.model.geom_size[env._geom[plate], 0] == pytest.approx(width / 4)
        # MuJoCo's own composition of the two rigid halves equals the whole panel
        mujoco.mj_forward(env.model, env.data)
        assert env.model.body_subtreemass[env._panel_body] == pytest.approx(mass, rel=1e-12)
        com = env.data.subtree_com[env._panel_body] - env.data.xpos[env._panel_body]
        rot = env.data.xmat[env._panel_body].reshape(3, 3)
        np.testing.assert_allclose(rot.T @ com, panel_inertial(width, -np.pi / 4, scale)[1],
                                   atol=1e-12)


def test_no_equality_constraint_holds_the_panel(env):
    env.reset(seed=0)
    assert env.model.neq == 2  # the two finger-coupling equalities of the hands, nothing else
    for i in range(env.model.neq):
        assert env.model.eq_type[i] == mujoco.mjtEq.mjEQ_JOINT


def test_grasp_holds_under_the_task_accelerations_and_weight_is_shared(env):
    # the fastest rotation of the context box (90° in 2.5 s), the lightest friction and the
    # heaviest panel of the randomisation ranges
    physics = {"pad_friction": 0.7, "panel_mass_scale": 1.25, "joint_noise": 0.0}
    _, _, infos = _run_demo(env, 0, np.array([0.5, np.pi / 2, 1.0]), physics)
    last = infos[-1]
    assert last["is_success"] and not last["grasp_failed"], last
    assert last["slip_position"] < 0.005 and last["slip_angle"] < 0.05  # tolerance 1 cm / 0.1
    # static hold, measured per physics step: the two hands' vertical forces carry the weight
    weight = sum(env.model.body_mass[b] for b in env._halves) * 9.81
    for _ in range(50):
        mujoco.mj_step(env.model, env.data)
        total = sum(m.measure(env.model, env.data)[0] for m in env.monitors)
        # the support is out of contact; the pads carry the weight to 1 % (panel at rest)
        assert total[2] == pytest.approx(weight, rel=0.01)


def test_opening_the_grippers_drops_the_panel(env):
    info = _lifted(env)
    assert info["grasp_closed"] and not info["grasp_failed"]
    z0 = env.data.xpos[env._panel_body][2]
    assert z0 > PANEL_CENTRE[2] + 0.8 * LIFT
    action = np.zeros(env.action_space.shape)
    action[[6, 13]] = 1.0  # open both hands, hold the poses
    for _ in range(15):
        _, _, _, _, info = env.step(action)
    assert info["grasp_failed"] and not info["grasp_closed"] and not info["is_success"]
    assert env.data.xpos[env._panel_body][2] < z0 - 0.02  # back on the support


def test_a_grasp_that_never_closes_is_reported_not_raised(env):
    env.reset(seed=0, options={"physics": "nominal"})
    actions = demo_actions(env, demonstration(env.context, env.dt), gripper=1.0)
    for action in actions:
        _, _, _, truncated, info = env.step(action)
        if truncated:
            break
    assert info["grasp_failed"] and not info["grasp_closed"] and not info["is_success"]


def test_squeeze_is_measured_per_physics_step_and_fails_the_task(env):
    _lifted(env)
    left = env.arms[0]
    # squeeze: the left arm's servo references move 2 cm towards the right hand (world -y)
    _, _, jac = env.controller.forward_kinematics(0, env.data.qpos[left.qpos_adr])
    dq = np.linalg.lstsq(jac, np.r_[0.0, -0.02, 0.0, 0.0, 0.0, 0.0], rcond=None)[0]
    env.data.ctrl[left.actuator_ids] += dq
    peak = 0.0
    for _ in range(100):
        mujoco.mj_step(env.model, env.data)
        (f_l, _, _), (f_r, _, _) = (m.measure(env.model, env.data) for m in env.monitors)
        squeeze = 0.5 * (f_l - f_r)
        peak = max(peak, float(np.linalg.norm(squeeze)))
    # the arm servos are stiff, the gripper (800 N/m) and the pads' friction give: a 2 cm
    # squeeze exceeds the 40 N limit; its direction is along the grasp line
    assert peak > 50.0
    line = env.data.site_xpos[env.monitors[0].tcp] - env.data.site_xpos[env.monitors[1].tcp]
    cos = abs(squeeze @ line) / (np.linalg.norm(squeeze) * np.linalg.norm(line))
    assert cos > 0.8
    # the env's own check, from the mid-section sensor: a 3 mm squeeze in one control step
    # (measured 54 N) fails the task
    _lifted(env)
    action = np.zeros(env.action_space.shape)
    action[[6, 13]] = -1.0
    action[1] = -0.003  # the left hand towards the right one (world -y)
    _, _, _, _, info = env.step(action)
    assert info["peak_internal_force"] > env.force_limit and not env._success()


def _pulse(env, kind, magnitude):
    """One held control step during which an 8 ms squeeze (equal and opposite forces along the
    grasp line on the two panel halves) or twist (torques about the normal) acts from the
    fourth physics step on: the 50 Hz samples at the control ticks do not see it."""
    left, right = env._halves
    t0 = env.data.time

    def pulse(model, data):
        data.xfrc_applied[:] = 0.0
        if t0 + 0.006 - 1e-9 < data.time < t0 + 0.014 - 1e-9:
            axes = data.xmat[left].reshape(3, 3)
            if kind == "squeeze":  # the left half sits at +x: push the halves together
                data.xfrc_applied[left, :3] = -magnitude * axes[:, 0]
                data.xfrc_applied[right, :3] = magnitude * axes[:, 0]
            else:
                data.xfrc_applied[left, 3:] = magnitude * axes[:, 2]
                data.xfrc_applied[right, 3:] = -magnitude * axes[:, 2]

    hold = np.zeros(env.action_space.shape)
    hold[[6, 13]] = -1.0
    mujoco.set_mjcb_control(pulse)
    try:
        info = env.step(hold)[4]
    finally:
        mujoco.set_mjcb_control(None)
    force, torque = (float(np.linalg.norm(env.data.sensordata[a : a + 3])) for a in env._mid)
    return info, force, torque


@pytest.mark.parametrize(("kind", "magnitude"), [("squeeze", 45.0), ("twist", 3.0)])
def test_a_squeeze_or_twist_between_the_control_ticks_is_caught(env, kind, magnitude):
    _lifted(env)
    before = (env._peak[0], env._peak[1])
    assert before[0] < env.force_limit and before[1] < env.torque_limit
    info, force, torque = _pulse(env, kind, magnitude)
    index, limit = (0, env.force_limit) if kind == "squeeze" else (1, env.torque_limit)
    sample = (force, torque)[index]
    # the sensor at the control tick (the 50 Hz sample) reads the calm hold (measured 1.4 N,
    # 0.4 N·m), and so does the contact-based wrench of the control step ...
    assert sample < 0.5 * limit
    assert (info["internal_force"], info["internal_torque"])[index] < 0.5 * limit
    # ... the per-physics-step peak sees the pulse (the mid-section carries it whole: the
    # forces are internal, the hands take none of it) and the task fails
    peak = (info["peak_internal_force"], info["peak_internal_torque"])[index]
    assert peak == pytest.approx(magnitude, rel=0.05) and peak > limit
    assert not env._success()


def test_twist_is_measured_and_fails_the_task(env):
    _lifted(env)
    # counter-rotate the hands about the panel normal by ±10° (delta actions, 0.05 rad/step)
    action = np.zeros(env.action_space.shape)
    action[[6, 13]] = -1.0
    action[5], action[12] = 0.05, -0.05
    peak_torque = 0.0
    for step in range(8):
        _, _, _, _, info = env.step(action if step < 4 else np.r_[np.zeros(6), -1.0,
                                                                  np.zeros(6), -1.0])
        peak_torque = max(peak_torque, info["internal_torque"])
    assert info["peak_internal_torque"] > env.torque_limit or info["slip_angle"] > 0.1
    assert peak_torque > 1.0


def test_demonstrator_succeeds_on_seeded_contexts(env):
    # measured rate: DEMO_SUCCESS_RATE; 3 randomised seeds + 2 test widths keep it fast
    for seed in range(3):
        _, _, infos = _run_demo(env, seed)
        assert infos[-1]["is_success"], infos[-1]
        assert infos[-1]["peak_internal_force"] < 50.0
    test_env = DualPandaPanelRotate(widths="test")
    for width, direction in ((0.35, -1.0), (0.45, 1.0)):
        _, _, infos = _run_demo(test_env, 7, np.array([width, np.deg2rad(90.0), direction]))
        assert infos[-1]["is_success"], infos[-1]


def test_physics_randomisation_is_seeded_fixable_and_checked(env):
    _, a = env.reset(seed=3)
    _, b = env.reset(seed=3)
    _, c = env.reset(seed=4)
    assert a["physics"] == b["physics"] != c["physics"]
    _, fixed = env.reset(seed=3, options={"physics": {"pad_friction": 0.9}})
    assert fixed["physics"]["pad_friction"] == 0.9
    assert fixed["physics"]["panel_mass_scale"] == a["physics"]["panel_mass_scale"]
    assert np.all(env.model.geom_friction[env._pads, 0] == 0.9)
    _, nominal = env.reset(seed=3, options={"physics": "nominal"})
    assert nominal["physics"] == env.physics_ranges.nominal()
    with pytest.raises(ValueError, match=r"pad_friction.*\[0.7, 1.2\].*5.0"):
        env.reset(seed=0, options={"physics": {"pad_friction": 5.0}})
    with pytest.raises(ValueError, match="unknown physics parameter 'gravity'"):
        env.reset(seed=0, options={"physics": {"gravity": 1.0}})
    with pytest.raises(ValueError, match="randomise"):
        DualPandaPanelRotate(randomise="yes")


def test_reward_is_the_sum_of_its_terms_for_every_variant():
    for variant in ("dense", "temporal_sparse", "sparse"):
        e = DualPandaPanelRotate(reward_variant=variant, episode_duration=0.2)
        e.reset(seed=3)
        e.action_space.seed(0)
        for _ in range(10):
            _, reward, _, truncated, info = e.step(e.action_space.sample() * 0.1)
            terms = {k: v for k, v in info.items() if k.startswith("reward_")}
            assert terms and reward == sum(terms.values())
            if truncated:
                break


def test_same_seed_gives_identical_rollouts_and_pickle_round_trip(env):
    obs_a, rew_a, _ = _run_demo(env, 11, n=60)
    obs_b, rew_b, _ = _run_demo(env, 11, n=60)
    assert np.array_equal(obs_a, obs_b) and np.array_equal(rew_a, rew_b)
    env.reset(seed=5)
    actions = demo_actions(env, demonstration(env.context))
    for a in actions[:30]:
        env.step(a)
    clone = pickle.loads(pickle.dumps(env))
    assert clone.physics == env.physics
    for a in actions[30:50]:
        o1, r1, _, _, i1 = env.step(a)
        o2, r2, _, _, i2 = clone.step(a)
        assert np.array_equal(o1, o2) and r1 == r2
        assert i1["peak_internal_force"] == i2["peak_internal_force"]
        assert i1["slip_position"] == i2["slip_position"]


def test_check_env():
    check_env(DualPandaPanelRotate(episode_duration=0.2), skip_render_check=True)


def test_bad_input():
    with pytest.raises(ValueError, match="reward_variant"):
        DualPandaPanelRotate(reward_variant="shaped")
    with pytest.raises(ValueError, match="widths"):
        DualPandaPanelRotate(widths=[-0.3])
    with pytest.raises(ValueError, match="widths"):
        DualPandaPanelRotate(widths="validation")
    with pytest.raises(ValueError, match="force_limit"):
        DualPandaPanelRotate(force_limit=-5.0)
    with pytest.raises(ValueError, match="torque_limit"):
        DualPandaPanelRotate(torque_limit=0.0)
    with pytest.raises(ValueError, match="width"):
        add_panel(mujoco.MjSpec().worldbody, -0.3)
    e = DualPandaPanelRotate(episode_duration=0.2)
    with pytest.raises(ValueError, match="direction"):
        e.reset(seed=0, options={"context": [0.4, 1.2, 0.5]})
    with pytest.raises(ValueError, match="context"):
        e.reset(seed=0, options={"context": [0.6, 1.2, 1.0]})
    e.reset(seed=0)
    with pytest.raises(ValueError, match="shape"):
        e.step(np.zeros(3))
    with pytest.raises(ValueError, match="finite"):
        e.step(np.full(e.action_space.shape, np.nan))


def test_shipped_demo_set_records_its_success_and_regenerates():
    import io

    from mp_gym.assets import asset_path
    from mp_gym.envs import make_demos

    shipped = asset_path("demos", "dual_panda_panel_rotate.npz")
    with np.load(shipped) as demos:
        _, n_steps, n_arms, width = demos["Y"].shape
        assert (n_arms, width) == (2, 7) and demos["T"].shape == (n_steps,)
        assert demos["Y_measured"].shape == demos["Y"].shape
        # 17 of 18 succeed since the task was tightened (40 N / 2.5 N·m at every physics
        # step): one noisy demonstration (index 14) fails it; the flags are recorded as
        # measured (the demonstrator: 99 % on the held-out contexts)
        assert demos["success"].sum() >= 17 and demos["success"].dtype == bool
        first = demos["context_index"] == 0
        assert first.sum() >= 2 and np.ptp(demos["Y"][first], axis=0).max() > 1e-3
    data = make_demos.generate("dual_panda_panel_rotate")
    if data != shipped.read_bytes():  # another CPU's MuJoCo code paths: round-off only
        with np.load(io.BytesIO(data)) as new, np.load(shipped) as old:
            for key in old:
                np.testing.assert_allclose(new[key], old[key], rtol=0, atol=1e-9)
