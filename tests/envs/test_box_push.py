"""PandaBoxPush: Dubins geometry, push demonstrator, yaw symmetry, contract, bad input."""

import pickle

import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from mp_gym.envs._push_planner import dubins_path, wrap
from mp_gym.envs.panda_box_push import BOX_START, BoxPushDemonstrator, PandaBoxPush, yaw_error


@pytest.mark.parametrize("seed", range(6))
def test_dubins_path_joins_the_poses_with_bounded_curvature(seed):
    rng = np.random.default_rng(seed)
    start, goal = rng.uniform(-0.3, 0.3, 2), rng.uniform(-0.3, 0.3, 2)
    th0, th1 = rng.uniform(-np.pi, np.pi, 2)
    path = dubins_path(start, th0, goal, th1, radius=0.1)
    # sampled at 2 mm: endpoint and heading exact up to round-off
    np.testing.assert_allclose(path.points[-1], goal, atol=1e-9)
    assert abs(wrap(path.headings[-1] - th1)) < 1e-9
    seg = np.diff(path.points, axis=0)
    assert np.all(np.linalg.norm(seg, axis=1) <= 0.002 + 1e-12)
    turn = np.abs(np.diff(np.unwrap(path.headings)))
    # curvature <= 1/radius; the chord of a 2 mm arc is shorter than the arc by 1e-4 relative
    assert np.all(turn <= np.linalg.norm(seg, axis=1) / 0.1 * (1 + 1e-3))


def _rollout(env, seed):
    env.reset(seed=seed)
    demo = BoxPushDemonstrator(env)
    demo.reset()
    obs, rew = [], []
    while True:
        o, r, _, truncated, info = env.step(demo.act())
        obs.append(o)
        rew.append(r)
        if truncated:
            return np.array(obs), np.array(rew), info


@pytest.fixture(scope="module")
def env():
    e = PandaBoxPush()
    yield e
    e.close()


def test_demonstrator_on_seeded_contexts(env):
    # documented rate DEMO_SUCCESS_RATE on seeds 0..99; three seeds here keep the test short
    for seed in (1, 2, 7):
        _, _, info = _rollout(env, seed)
        assert info["is_success"], info
        assert info["position_error"] < 0.05 and info["angle_error"] < 0.25
    # the episode is 4 s of simulated time (fancy_gym's box pushing: 2 s)
    assert env.episode_steps * env.dt == pytest.approx(4.0)


def test_the_box_is_closed_and_pushed_from_outside(env):
    env.reset(seed=2)
    demo = BoxPushDemonstrator(env)
    demo.reset()
    box = env.model.geom("box_geom").id
    for _ in range(env.episode_steps):
        env.step(demo.act())
        tip = env.data.site_xpos[env._tip]
        rel = env.data.xmat[env._box].reshape(3, 3).T @ (tip - env.data.xpos[env._box])
        # the rod's axis never enters the box's footprint (a closed 10 x 10 cm box; the 1 cm
        # rod's surface presses up to about 5 mm into the soft contact while it pushes)
        assert np.abs(rel[:2]).max() > 0.05
    assert env.model.geom_type[box] == 6  # mjGEOM_BOX: one solid, closed box


def test_yaw_error_is_modulo_a_quarter_turn():
    assert yaw_error(0.1, 0.1 + np.pi / 2) == pytest.approx(0.0, abs=1e-12)
    assert yaw_error(0.0, np.pi / 4) == pytest.approx(np.pi / 4)
    assert yaw_error(0.3, -0.1 + 2 * np.pi) == pytest.approx(0.4)


def test_same_seed_identical_and_reward_sum(env):
    obs_a, rew_a, _ = _rollout(env, 1)
    obs_b, rew_b, _ = _rollout(env, 1)
    assert np.array_equal(obs_a, obs_b) and np.array_equal(rew_a, rew_b)
    for variant in ("dense", "temporal_sparse", "sparse"):
        e = PandaBoxPush(reward_variant=variant, episode_duration=0.2)
        e.reset(seed=0)
        e.action_space.seed(0)
        for _ in range(10):
            _, reward, _, truncated, info = e.step(e.action_space.sample())
            terms = [v for k, v in info.items() if k.startswith("reward_")]
            assert terms and reward == sum(terms)
            if truncated:
                break


def test_pickle_round_trip(env):
    env.reset(seed=2)
    demo = BoxPushDemonstrator(env)
    demo.reset()
    for _ in range(150):
        env.step(demo.act())
    clone = pickle.loads(pickle.dumps(env))
    action = np.zeros(env.action_space.shape)
    action[1] = 0.005
    for _ in range(20):
        o1, r1, *_ = env.step(action)
        o2, r2, *_ = clone.step(action)
        assert np.array_equal(o1, o2) and r1 == r2


def test_context_sampling_respects_the_distance():
    e = PandaBoxPush(episode_duration=0.2)
    for seed in range(20):
        e.reset(seed=seed)
        assert np.linalg.norm(e.context[:2] - BOX_START - e.context[3:5]) >= 0.3
        assert np.all(e.context >= e.context_low) and np.all(e.context <= e.context_high)
        # the box starts at the context's start pose
        xy, yaw = e.box_pose()
        np.testing.assert_allclose(xy, BOX_START + e.context[3:5], atol=1e-9)
        assert yaw == pytest.approx(e.context[5], abs=1e-9)
    np.testing.assert_allclose(e.context_high[3:] - e.context_low[3:],
                               [0.1, 0.1, np.pi / 3])  # ±5 cm, ±30°


def test_physics_randomisation_is_applied_to_the_compiled_model():
    e = PandaBoxPush(episode_duration=0.2)
    _, a = e.reset(seed=3)
    mass0 = e._box_mass0
    assert e.model.body_mass[e._box] == pytest.approx(mass0 * a["physics"]["box_mass_scale"])
    assert np.all(e.model.geom_friction[e._box_geoms, 0] == a["physics"]["box_friction"])
    _, b = e.reset(seed=3)
    assert a["physics"] == b["physics"]
    e.reset(seed=3, options={"physics": "nominal"})
    assert e.model.body_mass[e._box] == pytest.approx(mass0)
    with pytest.raises(ValueError, match=r"box_friction.*\[0.3, 0.5\].*0.9"):
        e.reset(seed=0, options={"physics": {"box_friction": 0.9}})
    fixed = PandaBoxPush(episode_duration=0.2, randomise=False)
    _, f = fixed.reset(seed=3)
    assert f["physics"] == fixed.physics_ranges.nominal()


def test_check_env():
    check_env(PandaBoxPush(episode_duration=0.2), skip_render_check=True)


def test_bad_input():
    with pytest.raises(ValueError, match="reward_variant"):
        PandaBoxPush(reward_variant="shaped")
    e = PandaBoxPush(episode_duration=0.2)
    with pytest.raises(ValueError, match=r"0\.3 m"):
        e.reset(seed=0, options={"context": [0.45, 0.1, 0.0, 0.0, 0.0, 0.0]})
    with pytest.raises(ValueError, match="context"):
        e.reset(seed=0, options={"context": [0.45, 0.1, 0.0]})
    with pytest.raises(ValueError, match="context"):  # start offset beyond ±5 cm
        e.reset(seed=0, options={"context": [0.45, 0.4, 0.0, 0.08, 0.0, 0.0]})
    e.reset(seed=0)
    with pytest.raises(ValueError, match="finite"):
        e.step(np.full(e.action_space.shape, np.inf))



def test_shipped_demo_set_is_successful_and_regenerates():
    import io

    from mp_gym.assets import asset_path
    from mp_gym.envs import make_demos

    shipped = asset_path("demos", "panda_box_push.npz")
    with np.load(shipped) as demos:
        _, n_steps, width = demos["Y"].shape
        assert width == 7 and demos["T"].shape == (n_steps,) and demos["success"].all()
        assert demos["Y_measured"].shape == demos["Y"].shape == demos["box"].shape
        first = demos["context_index"] == 0
        assert first.sum() >= 2 and np.ptp(demos["Y"][first], axis=0).max() > 1e-3
    data = make_demos.generate("panda_box_push")
    if data != shipped.read_bytes():  # another CPU's MuJoCo code paths: round-off only
        with np.load(io.BytesIO(data)) as new, np.load(shipped) as old:
            for key in old:
                np.testing.assert_allclose(new[key], old[key], rtol=0, atol=1e-9)
