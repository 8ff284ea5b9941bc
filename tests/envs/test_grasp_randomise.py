"""Grasp module (pads, grip command, internal wrench) and randomisation ranges, without a task."""

import mujoco
import numpy as np
import pytest

from mp_gym.assets import asset_path
from mp_gym.envs._grasp import (
    GRIP_FORCE_LIMIT,
    PAD_CONDIM,
    PAD_FRICTION,
    configure_pads,
    grip_action,
    internal_wrench,
    pad_geom_ids,
)
from mp_gym.envs._randomise import PhysicsRanges


def _hand_spec():
    spec = mujoco.MjSpec.from_file(str(asset_path("panda", "panda.xml")))
    configure_pads(spec, "")
    return spec


def test_pads_take_part_in_contacts_with_documented_friction_and_force_limit():
    model = _hand_spec().compile()
    for g in pad_geom_ids(model, ""):
        assert model.geom_condim[g] == PAD_CONDIM == 4
        np.testing.assert_allclose(model.geom_friction[g], PAD_FRICTION)
        assert model.geom_contype[g] and model.geom_conaffinity[g]
    act = model.actuator("gripper").id
    np.testing.assert_allclose(model.actuator_forcerange[act], [-70.0, 70.0])
    # the servo's largest force (kp × full opening) stays within the continuous limit
    assert model.actuator_gainprm[act, 0] * 0.08 <= GRIP_FORCE_LIMIT


def test_grip_action_commands_the_width_that_gives_the_force():
    # squeeze F on width w: ctrl = w - F / kp, action linear in ctrl over [0, 0.08] m
    assert grip_action(0.0, 0.05) == pytest.approx(2 * 0.05 / 0.08 - 1)
    assert grip_action(20.0, 0.05) == pytest.approx(2 * (0.05 - 20 / 800) / 0.08 - 1)
    assert grip_action(60.0, 0.05) == -1.0  # beyond kp * width: fully closed
    with pytest.raises(ValueError, match=r"force.*\[0, 70.0\].*90"):
        grip_action(90.0, 0.05)


def test_grip_force_comes_from_the_gripper_servo():
    # the panel's 5 cm handles closed with ctrl 0: each pad presses with the tendon force of
    # the gripper servo, kp (800 N/m) × opening ≈ 40 N, inside the Franka Hand's 70 N
    from mp_gym.envs.dual_panda_panel_rotate import (
        DualPandaPanelRotate,
        demo_actions,
        demonstration,
    )

    env = DualPandaPanelRotate()
    env.reset(seed=0, options={"physics": "nominal"})
    for action in demo_actions(env, demonstration(env.context, env.dt))[:12]:  # closing only
        env.step(action)
    for arm, monitor in zip(env.arms, env.monitors, strict=True):
        servo = -env.data.actuator_force[arm.gripper_actuator_id]
        opening = env.data.actuator_length[arm.gripper_actuator_id]
        assert servo == pytest.approx(800.0 * opening, rel=0.02)  # ctrl 0, fingers at rest
        normal = monitor.measure(env.model, env.data)[2]
        np.testing.assert_allclose(normal, servo, rtol=0.05)
        assert 35.0 < servo < GRIP_FORCE_LIMIT
    env.close()


def test_internal_wrench_separates_squeeze_from_shared_load():
    weight = np.array([0.0, 0.0, 5.0])
    squeeze = np.array([0.0, 12.0, 0.0])
    f, t = internal_wrench(weight + squeeze, np.zeros(3), weight - squeeze, np.zeros(3))
    assert f == pytest.approx(12.0) and t == 0.0
    f, t = internal_wrench(weight, [0, 0, 2.0], weight, [0, 0, -2.0])  # counter-rotation
    assert f == 0.0 and t == pytest.approx(2.0)


def test_physics_ranges_draw_check_and_fix():
    ranges = PhysicsRanges({"mass": (0.5, 1.5, 1.0), "mu": (0.2, 0.4, 0.3)})
    a = ranges.draw(np.random.default_rng(0))
    b = ranges.draw(np.random.default_rng(0), {"mu": 0.25})
    assert 0.5 <= a["mass"] <= 1.5 and a["mass"] == b["mass"] and b["mu"] == 0.25
    assert ranges.draw(np.random.default_rng(0), "nominal") == {"mass": 1.0, "mu": 0.3}
    with pytest.raises(ValueError, match=r"'mass' must lie in \[0.5, 1.5\]; got 2.0"):
        ranges.check("mass", 2.0)
    with pytest.raises(ValueError, match="must be a real number"):
        ranges.check("mass", "heavy")
    with pytest.raises(ValueError, match="nan"):
        ranges.check("mass", float("nan"))
    with pytest.raises(ValueError, match="low <= nominal <= high"):
        PhysicsRanges({"x": (1.0, 0.0, 0.5)})
    with pytest.raises(ValueError, match="dict"):
        ranges.draw(np.random.default_rng(0), 3)


def test_a_randomised_task_without_apply_physics_cannot_be_built() -> None:
    # _apply_physics is abstract: a task that forgets it fails at construction, naming it
    from mp_gym.envs._randomise import RandomisedPhysics
    from mp_gym.envs.panda_reach import PandaReach

    class Forgetful(PandaReach):
        _apply_physics = RandomisedPhysics._apply_physics

    with pytest.raises(TypeError, match="_apply_physics"):
        Forgetful()
