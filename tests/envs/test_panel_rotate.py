"""DualPandaPanelRotate: weld grasps, internal force, demonstrator, Gymnasium contract."""

import pickle

import mujoco
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from mp_gym.envs._panel import (
    WeldGrasps,
    add_panel,
    minimum_jerk,
    panel_grasp_frames,
    panel_rotation_trajectory,
)
from mp_gym.envs.dual_panda_panel_rotate import (
    DualPandaPanelRotate,
    demo_actions,
    demonstration,
)


def _held_panel(limit: float = 50.0):
    """Panel held by two rigid (mocap) holders through the project's weld grasps."""
    spec = mujoco.MjSpec()
    spec.option.timestep = 0.002
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    for name, y in (("left", 0.2), ("right", -0.2)):
        holder = spec.worldbody.add_body(name=f"{name}_holder", pos=[0.5, y, 0.5], mocap=True)
        holder.add_site(name=f"{name}_tcp")
    panel = spec.worldbody.add_body(name="panel", pos=[0.5, 0.0, 0.5])
    panel.add_freejoint()
    panel.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.05, 0.25, 0.005], mass=1.0)
    panel.add_site(name="grasp_left", pos=[0, 0.2, 0])
    panel.add_site(name="grasp_right", pos=[0, -0.2, 0])
    grasps = WeldGrasps(("left_tcp", "right_tcp"), ("grasp_left", "grasp_right"), limit=limit)
    grasps.add(spec)
    model = spec.compile()
    grasps.bind(model)
    return model, mujoco.MjData(model), grasps


def test_weld_forces_carry_the_weight_and_measure_the_stretch():
    model, data, grasps = _held_panel()
    for _ in range(500):
        mujoco.mj_step(model, data)
    f = grasps.forces(data)
    # each holder carries half the 1 kg panel; the soft weld settles to 1e-6 N within 1 s
    np.testing.assert_allclose(f, [[0, 0, 4.905], [0, 0, 4.905]], atol=1e-3)
    assert grasps.internal_force(data) < 1e-3
    data.mocap_pos[0, 1] += 0.004  # stretch by 4 mm: a pure internal force along y
    for _ in range(500):
        mujoco.mj_step(model, data)
    f = grasps.forces(data)
    assert f[0, 1] > 10.0 and f[1, 1] < -10.0
    np.testing.assert_allclose(grasps.internal_force(data), 0.5 * abs(f[0, 1] - f[1, 1]))


def test_weld_breaks_above_the_limit_and_the_panel_drops():
    model, data, grasps = _held_panel(limit=20.0)
    for step in range(1500):
        data.mocap_pos[0, 1] = 0.2 + 1e-5 * step  # stretch slowly: 1.5 cm over 3 s
        mujoco.mj_step(model, data)
        force, broke = grasps.enforce_limit(data)
        if broke:
            break
    assert broke and force > 20.0 and not grasps.attached(data)
    z0 = data.qpos[2]
    for _ in range(100):
        mujoco.mj_step(model, data)
    assert data.qpos[2] < z0 - 0.01  # falls freely
    assert np.all(grasps.forces(data) == 0.0)


def test_panel_frame_trajectory_keeps_the_grasps_rigid():
    grasps = panel_grasp_frames(0.4, -np.pi / 4)
    times = np.linspace(0.0, 3.5, 50)
    poses, theta, omega = panel_rotation_trajectory(np.eye(4), grasps, 1.3, 3.0, times)
    distance = np.linalg.norm(poses[:, 0, :3, 3] - poses[:, 1, :3, 3], axis=-1)
    np.testing.assert_allclose(distance, distance[0], atol=1e-12)  # rigid: round-off only
    assert theta[0] == 0.0 and theta[-1] == pytest.approx(1.3) and omega[-1] == 0.0
    s, ds = minimum_jerk(np.array([0.0, 0.5, 1.0]))
    np.testing.assert_allclose(s, [0.0, 0.5, 1.0])
    np.testing.assert_allclose(ds, [0.0, 1.875, 0.0])


@pytest.fixture(scope="module")
def env():
    e = DualPandaPanelRotate()
    yield e
    e.close()


def _run_demo(env, seed, context=None):
    env.reset(seed=seed, options={"context": context} if context is not None else None)
    infos, obs, rewards = [], [], []
    for action in demo_actions(env, demonstration(env.context)):
        o, r, _, truncated, info = env.step(action)
        obs.append(o)
        rewards.append(r)
        infos.append(info)
        if truncated:
            break
    return np.array(obs), np.array(rewards), infos


def test_demonstrator_succeeds_on_seeded_contexts(env):
    # documented rate 100 % on 100 seeded contexts; 6 here (train and test widths) keep it fast
    for seed in range(4):
        _, _, infos = _run_demo(env, seed)
        assert infos[-1]["is_success"], infos[-1]
        assert infos[-1]["peak_internal_force"] < 10.0
    for width, direction in ((0.35, -1.0), (0.45, 1.0)):
        _, _, infos = _run_demo(env, 0, np.array([width, np.deg2rad(90.0), direction]))
        assert infos[-1]["is_success"]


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
    obs_a, rew_a, _ = _run_demo(env, 11)
    obs_b, rew_b, _ = _run_demo(env, 11)
    assert np.array_equal(obs_a, obs_b) and np.array_equal(rew_a, rew_b)
    env.reset(seed=5)
    actions = demo_actions(env, demonstration(env.context))
    for a in actions[:20]:
        env.step(a)
    clone = pickle.loads(pickle.dumps(env))
    for a in actions[20:40]:
        o1, r1, _, _, i1 = env.step(a)
        o2, r2, _, _, i2 = clone.step(a)
        assert np.array_equal(o1, o2) and r1 == r2
        assert i1["peak_internal_force"] == i2["peak_internal_force"]


def test_inconsistent_arm_motion_breaks_the_weld(env):
    env.reset(seed=0)
    action = np.zeros(env.action_space.shape)
    action[1] = env.max_delta_pos  # left arm moves away along +y, the right one stays
    broken = False
    for _ in range(40):
        _, _, _, _, info = env.step(action)
        if info["weld_broken"]:
            broken = True
            break
    assert broken and info["peak_internal_force"] > 50.0
    assert not info["is_success"]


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
    with pytest.raises(ValueError, match="width"):
        add_panel(mujoco.MjSpec().worldbody, -0.3)
    with pytest.raises(ValueError, match="two sites"):
        WeldGrasps(("a",), ("b", "c"))
    e = DualPandaPanelRotate(episode_duration=0.2)
    with pytest.raises(ValueError, match="direction"):
        e.reset(seed=0, options={"context": [0.4, 1.2, 0.5]})
    e.reset(seed=0)
    with pytest.raises(ValueError, match="shape"):
        e.step(np.zeros(3))
    with pytest.raises(ValueError, match="finite"):
        e.step(np.full(e.action_space.shape, np.nan))



def test_shipped_demo_set_is_successful_and_regenerates():
    import io

    from mp_gym.assets import asset_path
    from mp_gym.envs import make_demos

    shipped = asset_path("demos", "dual_panda_panel_rotate.npz")
    with np.load(shipped) as demos:
        _, n_steps, n_arms, width = demos["Y"].shape
        assert (n_arms, width) == (2, 7) and demos["T"].shape == (n_steps,)
        assert demos["Y_measured"].shape == demos["Y"].shape and demos["success"].all()
        first = demos["context_index"] == 0
        assert first.sum() >= 2 and np.ptp(demos["Y"][first], axis=0).max() > 1e-3
    data = make_demos.generate("dual_panda_panel_rotate")
    if data != shipped.read_bytes():  # another CPU's MuJoCo code paths: round-off only
        with np.load(io.BytesIO(data)) as new, np.load(shipped) as old:
            for key in old:
                np.testing.assert_allclose(new[key], old[key], rtol=0, atol=1e-9)
