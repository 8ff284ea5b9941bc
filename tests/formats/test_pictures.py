"""Pictures: task cameras, goal markers at 320×240, captions, meshes, learning-curve labels."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from mp_gym._learning_curve import OBJECTIVE_LABELS, describe_run, plot_learning_curve
from mp_gym._video import caption_frames, goal_caption
from mp_gym.envs import DualPandaPanelRotate, PandaBoxPush, PandaReach, SceneBuilder, panda
from mp_gym.envs._visual_meshes import HIDDEN_GROUP, MESH_LINKS, panda_mesh_dir

TASKS = (PandaReach, PandaBoxPush, DualPandaPanelRotate)


def _green(image: np.ndarray) -> np.ndarray:
    """Pixels of the markers' green (the arm is grey, the table brown, the sky black)."""
    r, g, b = (image[..., k].astype(int) for k in range(3))
    return (g > 120) & (g > r + 50) & (g > b + 40)


def _project(model, data, camera: str, point: np.ndarray, width: int, height: int):
    """Pixel (column, row) of a world point seen by a fixed camera (pinhole, fovy)."""
    cam = model.camera(camera).id
    rot = data.cam_xmat[cam].reshape(3, 3)
    local = rot.T @ (point - data.cam_xpos[cam])  # camera looks along its -z
    f = 0.5 * height / np.tan(np.deg2rad(model.cam_fovy[cam]) / 2)
    return width / 2 + f * local[0] / -local[2], height / 2 - f * local[1] / -local[2]


def test_add_camera_looks_at_its_target():
    builder = SceneBuilder()
    builder.add_arm(panda())
    pos, lookat = np.array([1.5, -1.0, 1.2]), np.array([0.4, 0.1, 0.3])
    builder.add_camera("probe", pos=pos, lookat=lookat, fovy=40)
    scene = builder.compile()
    data = mujoco.MjData(scene.model)
    mujoco.mj_forward(scene.model, data)
    cam = scene.model.camera("probe").id
    view = -data.cam_xmat[cam].reshape(3, 3)[:, 2]
    np.testing.assert_allclose(view, (lookat - pos) / np.linalg.norm(lookat - pos), atol=1e-7)
    assert data.cam_xmat[cam].reshape(3, 3)[2, 1] > 0  # image up has world +z in it
    with pytest.raises(ValueError, match="straight up or down"):
        builder.add_camera("down", pos=(0, 0, 2), lookat=(0, 0, 0))


@pytest.mark.parametrize("task", TASKS)
def test_task_camera_is_the_default_and_shows_the_goal(task):
    env = task(render_mode="rgb_array", width=320, height=240)
    assert env.camera == "task"
    env.reset(seed=2)
    image = env.render()
    green = _green(image)
    # a goal a viewer can see: dozens of marker pixels at 320×240 (measured: 81 reach,
    # 273 box target, 265 panel outline)
    assert green.sum() >= 40, green.sum()
    # the arms are in the frame: every arm base and TCP projects inside the image
    for k, arm in enumerate(env.arms):
        for point in (arm.base_pos + np.array([0, 0, 0.3]), env.tcp_state(k)[:3]):
            u, v = _project(env.model, env.data, "task", point, 320, 240)
            assert 0 <= u < 320 and 0 <= v < 240, (task.__name__, point, u, v)
    env.close()


def test_markers_never_touch_the_physics():
    env = PandaReach()
    goal = env.model.body("goal").id
    geoms = [g for g in range(env.model.ngeom) if env.model.geom_bodyid[g] == goal]
    assert len(geoms) >= 5
    assert not env.model.geom_contype[geoms].any() and not env.model.geom_conaffinity[geoms].any()
    panel = DualPandaPanelRotate()
    panel.reset(options={"context": np.array([0.3, np.deg2rad(80), -1.0])})
    edges = [panel.model.geom(f"panel_goal_edge{i}").id for i in range(4)]
    assert not panel.model.geom_contype[edges].any()
    # the outline has the panel's width and sits at the goal angle
    np.testing.assert_allclose(panel.model.geom_pos[edges[2], 0], 0.15)
    rot = np.zeros(9)
    mujoco.mju_quat2Mat(rot, panel.data.mocap_quat[0])
    x_axis = rot.reshape(3, 3)[:, 0]  # panel x starts along world +y, turns by -80°
    np.testing.assert_allclose(np.arctan2(x_axis[1], x_axis[0]), np.deg2rad(90 - 80),
                               atol=1e-12)


def test_goal_caption_band_is_drawn_on_top_only():
    frame = np.full((240, 320, 3), 200, dtype=np.uint8)
    out = caption_frames([frame], goal_caption("mp_gym/PandaReach-CartesianDMP-v0"))[0]
    assert out.shape == frame.shape
    assert (out[:10] != 200).any() and (out[60:] == 200).all()
    assert goal_caption("mp_gym/DualPandaPanelRotate-v0").startswith("Goal:")
    assert goal_caption("mp_gym/Unknown-v0") is None


@pytest.mark.skipif(panda_mesh_dir() is None, reason="needs the meshes extra")
def test_visual_meshes_change_the_picture_not_the_physics():
    plain = PandaReach()
    drawn = PandaReach(render_mode="rgb_array", width=160, height=120)
    assert plain.model.nmesh == 0 and drawn.model.nmesh == len(MESH_LINKS)
    for name in ("body_mass", "body_inertia", "body_ipos", "body_iquat"):
        np.testing.assert_array_equal(getattr(plain.model, name), getattr(drawn.model, name),
                                      err_msg=name)
    mesh = drawn.model.geom_type == mujoco.mjtGeom.mjGEOM_MESH
    for name in ("geom_size", "geom_pos", "geom_contype", "geom_conaffinity", "geom_bodyid"):
        np.testing.assert_array_equal(getattr(plain.model, name),
                                      getattr(drawn.model, name)[~mesh], err_msg=name)
    hidden = drawn.model.geom_group == HIDDEN_GROUP
    assert hidden.sum() >= len(MESH_LINKS)  # the capsules are hidden, not deleted
    assert not drawn.model.geom_contype[mesh].any() and (drawn.model.geom_group[mesh] == 2).all()
    rng = np.random.default_rng(5)
    for env in (plain, drawn):
        env.reset(seed=4)
    actions = rng.uniform(-1, 1, (30, *plain.action_space.shape)) * plain.action_space.high
    runs = [[env.step(a) for a in actions] for env in (plain, drawn)]
    for a, b in zip(*runs, strict=True):
        np.testing.assert_array_equal(a[0], b[0])
        assert a[1] == b[1]
    assert drawn.render().shape == (120, 160, 3)


def test_no_meshes_without_the_switch(monkeypatch):
    monkeypatch.setenv("MP_GYM_VISUAL_MESHES", "0")
    env = PandaReach(render_mode="rgb_array", width=160, height=120)
    assert env.model.nmesh == 0


def _history(n=4):
    return [{"n_episodes": 16 * (i + 1), "mean_return": -1.0 + i, "best_return": i,
             "best_so_far_return": i, "best_success_rate": i / n, "mean_success_rate": i / 8}
            for i in range(n)]


def test_learning_curve_names_the_objective_and_labels_every_line():
    from mp_gym.specs import RunSpec

    task_id = RunSpec("mp_gym/PandaReach-v0").run_id  # what refine stores as config.task_id
    fig = plot_learning_curve(_history(), task_id=task_id)
    ax, right = fig.axes
    assert ax.get_ylabel() == OBJECTIVE_LABELS["success"]
    assert ax.get_title() == ("PandaReach: CartesianDMP, one contextual policy "
                              "(learns weights, goal, duration)")
    lines = [*ax.get_lines(), *right.get_lines()]
    legend = [t.get_text() for t in fig.legends[0].get_texts()]
    assert len(legend) == len(lines) == 5 and sorted(legend) == sorted(
        line.get_label() for line in lines)


def test_describe_run_reads_options_and_unknown_ids():
    from mp_gym.specs import RunSpec

    spec = RunSpec("mp_gym/PandaBoxPush-v0", mode="oracle", learn=("goal",), objective="return",
                   env_kwargs={"episode_duration": 2.0})
    title, label = describe_run(spec.run_id)
    assert title.endswith("task options: episode_duration=2.0")
    assert "oracle" in title and label == OBJECTIVE_LABELS["return"]
    assert describe_run("task") == ("task", "objective")
    assert describe_run('["not", "a", "run"]')[1] == "objective"


def test_reach_camera_frames_every_goal_of_the_context_box():
    env = PandaReach()
    corners = np.array(np.meshgrid(*zip(env.context_low[:3], env.context_high[:3], strict=True))).T
    for goal in corners.reshape(-1, 3):
        u, v = _project(env.model, env.data, "task", goal, 320, 240)
        assert 10 <= u < 310 and 30 <= v < 235, (goal, u, v)  # below the caption band


def test_rl_learning_curve_labels_every_line_and_names_task_primitive_mode():
    from mp_gym._rl._plot import plot_rl_learning_curve, rl_title

    title = rl_title("mp_gym/PandaReach-v0", None, "contextual", "episodic", "ppo", 0)
    assert title == "PandaReach: CartesianDMP, one contextual policy; episodic PPO (seed 0)"
    rows = [{"episodes": 16 * i, "timesteps": 16 * i, "success_rate": 0.5, "mean_return": i,
             "train_mean_return": None if i == 0 else i - 0.5} for i in range(3)]
    fig = plot_rl_learning_curve(rows, title=title, objective="success")
    ax, right = fig.axes
    assert ax.get_ylabel() == OBJECTIVE_LABELS["success"] and ax.get_title() == title
    lines = [*ax.get_lines(), *right.get_lines()]
    assert len(fig.legends[0].get_texts()) == len(lines) == 3
