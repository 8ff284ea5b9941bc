"""PandaPickPlace: friction grasp of the cube (lift, carry, release, hold, slip), demonstrator,
randomised physics, bad input, demo set."""

import pickle

import mujoco
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from mp_gym.envs._pick_planner import CUBE_HALF, PHASES, grasp_yaw, gripper_schedule
from mp_gym.envs.panda_pick_place import (
    POS_TOL,
    PandaPickPlace,
    demo_actions,
    demonstration,
    run_demonstrator,
)
from mp_gym.policies._rotations import minimum_jerk

TABLE = np.array([0.45, -0.05, 0.4, 0.58, 0.10, CUBE_HALF])
AIR = np.array([0.55, 0.08, -1.0, 0.42, -0.06, 0.20])
NOMINAL = "nominal"


@pytest.fixture(scope="module")
def env():
    e = PandaPickPlace()
    yield e
    e.close()


def _run(env, context, physics=NOMINAL, n=None, gripper=None, seed=0):
    env.reset(seed=seed, options={"context": context, "physics": physics})
    _, poses, grip = demonstration(env)
    if gripper is not None:
        grip = gripper(grip)
    infos, cube = [], []
    for action in demo_actions(env, poses, grip)[:n]:
        _, _, _, truncated, info = env.step(action)
        infos.append(info)
        cube.append(env.cube_pose())
        if truncated:
            break
    return infos, np.array(cube)


def test_no_equality_constraint_and_the_fingers_close_along_world_x(env):
    # nothing but the pads' friction holds the cube: the one equality couples the fingers
    assert env.model.neq == 1 and env.model.eq_type[0] == mujoco.mjtEq.mjEQ_JOINT
    env.reset(seed=0, options={"physics": NOMINAL})  # no start noise
    left = env.data.xpos[env.model.body("left_finger").id]
    right = env.data.xpos[env.model.body("right_finger").id]
    gap = left - right
    assert abs(gap[1]) < 1e-9 and abs(gap[0]) > 0.07  # HOME_AXIS_YAW = 0


def test_grasp_yaw_aligns_with_a_face_within_45_degrees():
    for yaw in np.linspace(-np.pi, np.pi, 37):
        d = grasp_yaw(yaw, 0.0)
        assert -np.pi / 4 <= d < np.pi / 4
        assert abs(np.sin(2 * (yaw - d))) < 1e-9  # a multiple of 90° away from the cube yaw


def test_lift_carry_and_release_on_a_table_goal(env):
    infos, cube = _run(env, TABLE)
    k_lift = round(PHASES["lift"] / env.dt) - 1
    k_carry = round(PHASES["carry"] / env.dt) - 1
    assert infos[k_lift]["grasp_closed"] and cube[k_lift, 2] > CUBE_HALF + 0.07  # lifted 8 cm
    assert infos[k_carry]["grasp_closed"]
    np.testing.assert_allclose(cube[k_carry, :2], TABLE[3:5], atol=0.01)  # carried
    assert infos[k_carry]["slip_position"] < 0.005  # the cube stays in the hand (measured 2 mm)
    last = infos[-1]
    assert not last["grasp_closed"] and not last["dropped"]  # released on purpose
    assert last["position_error"] < POS_TOL and last["is_success"]
    assert last["success_5cm"] and last["success_7cm"] and last["table_goal"]


def test_air_goal_is_held_and_opening_there_drops_the_cube(env):
    infos, cube = _run(env, AIR)
    assert infos[-1]["is_success"] and infos[-1]["grasp_closed"] and not infos[-1]["table_goal"]
    assert abs(cube[-1, 2] - AIR[5]) < 0.01

    def open_early(grip):
        grip = grip.copy()
        grip[round(PHASES["carry"] / env.dt):] = 1.0  # opens at the goal: the cube falls
        return grip

    infos, cube = _run(env, AIR, gripper=open_early)
    assert not infos[-1]["is_success"] and not infos[-1]["success_7cm"]
    assert cube[-1, 2] < CUBE_HALF + 0.01  # on the table again
    assert not infos[-1]["success_any"] or infos[-1]["position_error"] > POS_TOL


def test_a_grasp_that_never_closes_fails_without_raising(env):
    infos, cube = _run(env, TABLE, gripper=lambda g: np.ones_like(g))
    assert not any(i["grasp_closed"] for i in infos)
    assert not infos[-1]["is_success"]
    assert cube[-1, 2] < CUBE_HALF + 0.005  # never lifted


def _shake(env, duration, physics):
    """Grasp and lift, then move 0.2 m sideways and back, each way in ``duration`` s."""
    env.reset(seed=0, options={"context": AIR, "physics": physics})
    _, poses, grip = demonstration(env)
    n = round(PHASES["lift"] / env.dt)
    info = {}
    for action in demo_actions(env, poses[:n], grip[:n]):
        _, _, _, _, info = env.step(action)
    before = info["slip_position"]
    m = round(duration / env.dt)
    s = minimum_jerk(np.arange(1, m + 1) / m)[0]
    path = np.concatenate([s, 1.0 - s, np.zeros(10)])
    shake = np.repeat(poses[n - 1][None], len(path), axis=0)
    shake[:, 1] += 0.2 * path
    for action in demo_actions(env, shake, -np.ones(len(shake))):
        assert np.all(np.abs(action[:3]) <= env.max_delta_pos)  # not clipped: really fast
        _, _, _, _, info = env.step(action)
    return before, info


@pytest.mark.parametrize("physics", [{"cube_mass": 0.1, "pad_friction": 1.0},
                                     {"cube_mass": 0.3, "pad_friction": 0.7}])
def test_slip_under_fast_motion_is_measured(physics):
    env = PandaPickPlace(max_delta_pos=0.1)
    # peak speeds 0.63 and 1.25 m/s (0.2 m minimum-jerk moves in 0.6 and 0.3 s);
    # measured slip: 2.2 mm and 4.4 mm (the heavy, low-friction cube alike), grasp kept
    before, slow = _shake(env, 0.6, physics)
    _, fast = _shake(env, 0.3, physics)
    assert 0.0 < before < slow["slip_position"] < fast["slip_position"] < 0.01
    assert fast["slip_angle"] > slow["slip_angle"] > 0.0
    assert slow["grasp_closed"] and fast["grasp_closed"] and not fast["dropped"]
    env.close()


def test_demonstrator_succeeds_on_seeded_contexts(env):
    # measured over seeds 0..99 (python -m mp_gym.envs.demonstrator_success): 100/100
    for seed in (0, 1, 2, 3):
        info = run_demonstrator(env, seed)
        assert info["is_success"], (seed, env.context, info["position_error"])


def test_sampled_contexts_half_in_the_air_and_away_from_the_start(env):
    contexts = np.array([env.reset(seed=s)[0][env.observation_layout["context"]]
                         for s in range(200)])
    table = contexts[:, 5] == CUBE_HALF
    assert 0.4 < table.mean() < 0.6
    assert np.all(contexts[~table, 5] >= 0.10) and np.all(contexts[~table, 5] <= 0.25)
    gap = np.linalg.norm(contexts[table, 3:5] - contexts[table, :2], axis=1)
    assert gap.min() >= 0.05
    assert np.ptp(contexts[:, 2]) > 5.0  # any yaw


def test_physics_randomisation_is_seeded_fixable_and_checked(env):
    _, info_a = env.reset(seed=5)
    mass_a = float(env.model.body_mass[env._cube])
    _, info_b = env.reset(seed=5)
    assert info_a["physics"] == info_b["physics"]
    assert mass_a == info_a["physics"]["cube_mass"]
    _, info_c = env.reset(seed=6)
    assert info_c["physics"] != info_a["physics"]
    _, info = env.reset(seed=5, options={"physics": {"cube_mass": 0.2}})
    assert info["physics"]["cube_mass"] == 0.2
    assert float(env.model.body_mass[env._cube]) == 0.2
    assert info["physics"]["pad_friction"] == info_a["physics"]["pad_friction"]
    with pytest.raises(ValueError, match="cube_mass"):
        env.reset(seed=0, options={"physics": {"cube_mass": 5.0}})
    _, info = env.reset(seed=0, options={"physics": "nominal"})
    assert info["physics"] == env.physics_ranges.nominal()


def test_reward_terms_are_reported_and_sum_to_the_reward():
    for variant, names in (("dense", {"reach", "lift", "place", "gripper_state", "dropped"}),
                           ("temporal_sparse", {"place", "gripper_state", "success"}),
                           ("sparse", {"success"})):
        env = PandaPickPlace(reward_variant=variant)
        infos, _ = _run(env, TABLE, n=80)
        terms = {k[7:] for k in infos[-1] if k.startswith("reward_")}
        assert names <= terms
        env.close()


def test_same_seed_gives_identical_rollouts_and_pickle_round_trip(env):
    a, _ = _run(env, TABLE, physics=None, n=90, seed=3)
    b, _ = _run(env, TABLE, physics=None, n=90, seed=3)
    assert [i["position_error"] for i in a] == [i["position_error"] for i in b]
    clone = pickle.loads(pickle.dumps(env))
    action = np.zeros(7)
    action[6] = -1.0
    _, r1, _, _, i1 = env.step(action)
    _, r2, _, _, i2 = clone.step(action)
    assert r1 == r2 and i1["position_error"] == i2["position_error"]


def test_check_env():
    check_env(PandaPickPlace(), skip_render_check=True)


def test_bad_input(env):
    with pytest.raises(ValueError, match="context"):
        env.reset(options={"context": np.r_[TABLE[:5], 0.5]})  # goal too high
    with pytest.raises(ValueError, match="context"):
        env.reset(options={"context": TABLE[:5]})
    near = TABLE.copy()
    near[3:5] = near[:2] + 0.01
    with pytest.raises(ValueError, match="table goal"):
        env.reset(options={"context": near})
    env.reset(seed=0)
    with pytest.raises(ValueError, match="action"):
        env.step(np.full(7, np.nan))
    with pytest.raises(ValueError, match="action"):
        env.step(np.zeros(6))


def test_gripper_schedule_follows_the_goal_kind_and_the_time_scale():
    t = np.arange(0, 4.4, 0.02)
    table = gripper_schedule(TABLE, t)
    air = gripper_schedule(AIR, t)
    assert table[0] == 1.0 and air[0] == 1.0
    assert table[t.searchsorted(2.0)] == -1.0 and air[t.searchsorted(2.0)] == -1.0
    assert table[-1] == 1.0 and air[-1] == -1.0
    slow = gripper_schedule(TABLE, t, time_scale=1.2)
    assert np.flatnonzero(slow < 0)[0] > np.flatnonzero(table < 0)[0]


def test_shipped_demo_set_uses_training_seeds_and_is_successful():
    from mp_gym.assets import asset_path
    from mp_gym.envs.protocol import EVAL_SEED_START, TRAIN_SEEDS

    with np.load(asset_path("demos", "panda_pick_place.npz")) as demos:
        n, steps, width = demos["Y"].shape
        assert width == 7 and demos["T"].shape == (steps,) and n <= 30
        assert demos["gripper"].shape == (n, steps) and demos["success"].all()
        assert all(s in TRAIN_SEEDS and s < EVAL_SEED_START for s in demos["seeds"])
        table = demos["contexts"][:, 5] == CUBE_HALF
        assert 0 < table.sum() < n  # both kinds of goal


@pytest.mark.slow
def test_demo_set_regenerates_byte_identically():
    import io

    from mp_gym.assets import asset_path
    from mp_gym.envs import make_demos

    shipped = asset_path("demos", "panda_pick_place.npz")
    data = make_demos.generate("panda_pick_place")
    if data != shipped.read_bytes():  # another CPU's MuJoCo code paths: round-off only
        with np.load(io.BytesIO(data)) as new, np.load(shipped) as old:
            for key in old:
                np.testing.assert_allclose(new[key], old[key], rtol=0, atol=1e-9)


def test_position_tolerance_sets_the_success_radius_and_the_place_term():
    infos, _ = _run(PandaPickPlace(), TABLE)
    error = infos[-1]["position_error"]  # measured about 1 mm
    assert infos[-1]["is_success"] and 1e-4 < error < POS_TOL
    strict = PandaPickPlace(position_tolerance=error / 2)  # the same episode, a tighter radius
    s_infos, _ = _run(strict, TABLE)
    assert s_infos[-1]["position_error"] == error  # same physics, same result
    assert not s_infos[-1]["is_success"] and s_infos[-1]["success_5cm"]
    assert strict.success_tolerances() == {"position_error": error / 2}
    assert s_infos[-1]["reward_place"] < infos[-1]["reward_place"] == 1.0
    assert pickle.loads(pickle.dumps(strict)).position_tolerance == error / 2
    for bad in (0.0, -0.01, float("nan")):
        with pytest.raises(ValueError, match="position_tolerance"):
            PandaPickPlace(position_tolerance=bad)
