"""PandaDoorOpen: the contact latch, the lever grasp, context placement, randomised hinge
physics, demonstrator, bad input, demo set."""

import pickle

import mujoco
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from mp_gym.envs._door import UNLATCH_ANGLE, door_geometry, grasp_pose
from mp_gym.envs.panda_door_open import (
    ANGLE_GOAL,
    PARK,
    PandaDoorOpen,
    demo_actions,
    demonstration,
    run_demonstrator,
)

NOMINAL = "nominal"


@pytest.fixture(scope="module")
def env():
    e = PandaDoorOpen()
    yield e
    e.close()


def _ctx(side, width=0.3, x=0.6, y=0.0):
    return np.array([x, y, side, width])


def test_only_the_finger_coupling_is_an_equality_and_the_latch_is_joints_and_contacts(env):
    m = env.model
    assert m.neq == 1 and m.eq_type[0] == mujoco.mjtEq.mjEQ_JOINT  # the Panda's fingers
    for name in ("door_l", "door_r"):
        handle = m.joint(f"{name}_handle_joint")
        assert handle.limited and handle.range[0] == 0.0 and m.jnt_stiffness[handle.id] > 0
        assert m.joint(f"{name}_hinge").limited


@pytest.mark.parametrize("side", [1.0, -1.0])
def test_the_latch_holds_the_door_unless_the_lever_is_lifted(env, side):
    # pulling without lifting the lever: the tongue stops on the catch and the hand slips off
    # (measured: hinge < 1e-3 rad, slip 11 cm); lifted to 0.55 rad: opens to 0.45 rad
    closed = run_demonstrator(env, 0, {"context": _ctx(side), "physics": NOMINAL}, turn_angle=0.0)
    assert closed["hinge_angle"] < 0.01 and not closed["is_success"] and not closed["unlatched"]
    info = run_demonstrator(env, 0, {"context": _ctx(side), "physics": NOMINAL})
    assert info["unlatched"] and info["grasp_closed"] and info["is_success"]
    assert info["hinge_angle"] > ANGLE_GOAL + 0.1 and info["handle_angle"] > UNLATCH_ANGLE
    assert info["slip_position"] < 0.005  # the lever stays in the pinch (measured 1.7 mm)


def test_a_grasp_that_never_closes_fails_without_raising(env):
    env.reset(seed=0, options={"context": _ctx(1.0), "physics": NOMINAL})
    _, poses, gripper = demonstration(env)
    info = {}
    for action in demo_actions(env, poses, np.ones_like(gripper)):  # stays fully open
        _, _, _, _, info = env.step(action)
    assert not info["grasp_closed"] and not info["is_success"]


@pytest.mark.parametrize("side,width", [(1.0, 0.25), (-1.0, 0.40)])
def test_context_places_and_sizes_the_active_door_in_the_compiled_model(env, side, width):
    env.reset(seed=0, options={"context": _ctx(side, width, 0.62, -0.03)})
    m = env.model
    active, parked = ("door_l", "door_r") if side > 0 else ("door_r", "door_l")
    np.testing.assert_allclose(m.body(active).pos[:2], [0.62, -0.03])
    assert abs(m.body(parked).pos[1]) == PARK
    assert m.geom(f"{active}_leaf").size[1] == pytest.approx(width / 2)
    # the hinge sits at the context's side and the lever grasp point is where the demo goes
    hinge = env.data.xpos[m.body(f"{active}_leaf_body").id]
    assert np.sign(hinge[1] - (-0.03)) == side
    frame = m.body(active).pos
    pos, _ = grasp_pose(frame, width, side, 0.0, 0.0)
    lever = env.data.geom_xpos[m.geom(f"{active}_lever").id]
    assert np.linalg.norm(pos[:2] - lever[:2]) < 0.03  # 2 cm from the lever's centre
    np.testing.assert_allclose(door_geometry(width, side)["hinge"], m.body(
        f"{active}_leaf_body").pos)


def test_demonstrator_succeeds_on_seeded_contexts(env):
    # measured over seeds 0..99 (python -m mp_gym.envs.demonstrator_success): 100/100
    for seed in (0, 1, 2):
        info = run_demonstrator(env, seed)
        assert info["is_success"], (seed, env.context, info["hinge_angle"])


def test_hinge_damping_and_friction_are_randomised_into_the_model(env):
    _, a = env.reset(seed=4)
    dof = env._ids[env.side]["hinge_dof"]
    assert env.model.dof_damping[dof] == a["physics"]["hinge_damping"]
    assert env.model.dof_frictionloss[dof] == a["physics"]["hinge_friction"]
    _, b = env.reset(seed=4)
    assert a["physics"] == b["physics"]
    _, c = env.reset(seed=5)
    assert c["physics"] != a["physics"]
    with pytest.raises(ValueError, match="hinge_damping"):
        env.reset(seed=0, options={"physics": {"hinge_damping": 3.0}})


def test_reward_terms_and_determinism_and_pickle():
    for variant, names in (("dense", {"reach", "handle", "door"}),
                           ("temporal_sparse", {"door", "success"}), ("sparse", {"success"})):
        e = PandaDoorOpen(reward_variant=variant)
        e.reset(seed=1)
        _, poses, gripper = demonstration(e)
        infos = [e.step(a)[4] for a in demo_actions(e, poses, gripper)[:60]]
        assert names <= {k[7:] for k in infos[-1] if k.startswith("reward_")}
        clone = pickle.loads(pickle.dumps(e))
        action = demo_actions(e, poses[60:61], gripper[60:61])[0]
        assert e.step(action)[1] == clone.step(action)[1]
        e.close()


def test_check_env():
    check_env(PandaDoorOpen(), skip_render_check=True)


def test_bad_input(env):
    with pytest.raises(ValueError, match="side"):
        env.reset(options={"context": _ctx(0.5)})
    with pytest.raises(ValueError, match="context"):
        env.reset(options={"context": _ctx(1.0, width=0.5)})
    with pytest.raises(ValueError, match="context"):
        env.reset(options={"context": _ctx(1.0, x=0.8)})
    env.reset(seed=0)
    with pytest.raises(ValueError, match="action"):
        env.step(np.full(7, np.inf))
    with pytest.raises(ValueError, match="action"):
        env.step(np.zeros((7, 1)))


def test_shipped_demo_set_uses_training_seeds_and_is_successful():
    from mp_gym.assets import asset_path
    from mp_gym.envs.protocol import EVAL_SEED_START, TRAIN_SEEDS

    with np.load(asset_path("demos", "panda_door_open.npz")) as demos:
        n, steps, width = demos["Y"].shape
        assert width == 7 and demos["T"].shape == (steps,) and n <= 30
        assert demos["success"].all() and demos["angles"].shape == (n, steps, 2)
        assert all(s in TRAIN_SEEDS and s < EVAL_SEED_START for s in demos["seeds"])
        assert set(demos["contexts"][:, 2]) == {-1.0, 1.0}  # both hinge sides


@pytest.mark.slow
def test_demo_set_regenerates_byte_identically():
    import io

    from mp_gym.assets import asset_path
    from mp_gym.envs import make_demos

    shipped = asset_path("demos", "panda_door_open.npz")
    data = make_demos.generate("panda_door_open")
    if data != shipped.read_bytes():  # another CPU's MuJoCo code paths: round-off only
        with np.load(io.BytesIO(data)) as new, np.load(shipped) as old:
            for key in old:
                np.testing.assert_allclose(new[key], old[key], rtol=0, atol=1e-9)
