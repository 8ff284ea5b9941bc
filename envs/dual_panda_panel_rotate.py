"""``DualPandaPanelRotate``: two Pandas rotate a held panel about its normal.

The panel (width ``w`` along its x axis, 0.2 m deep) starts horizontal, centred at
``PANEL_CENTRE``, held at its two handles by soft weld equalities between each arm's TCP site and
the grasp sites (pre-attached grasps, :class:`~mp_gym.envs._panel.WeldGrasps`). The task is to
rotate it by ``direction * angle`` about its normal (z) without moving its centre and without
squeezing or stretching it: the welds break (the panel drops) when the internal grasp force
exceeds 50 N.

Context ``(width, angle, direction)``: width (m) from ``widths`` (training set 0.30/0.40/0.50;
``widths="test"`` gives 0.35/0.45), angle uniform in [60°, 90°] (rad), direction −1 (cw) or +1
(ccw). The panel geometry follows the width at reset (grasp sites, handles and plate are moved
in the compiled model; mass and inertia stay those of the widest panel).

Success (held for 0.5 s at the end): angle error < 3°, panel centre moved < 2 cm, welds never
broken (internal force ≤ 50 N at every control step, sampled at 50 Hz).

Demonstrator (:func:`demonstration`, replayed with :func:`demo_actions`): rotate the panel frame
about its normal with a minimum-jerk angle over 3 s; both grasp poses are constant in the panel
frame. Measured success rate (``DEMO_SUCCESS_RATE``): 100 % on 100 seeded contexts with the
training widths (seeds 0..99) and 100 % on 100 with the test widths; the peak internal force
stayed below 2.3 N.
"""

from __future__ import annotations

from typing import Any, ClassVar

import mujoco
import numpy as np

from mp_gym._checks import check_choice, check_positive
from mp_gym.envs import rewards
from mp_gym.envs._base import MPGymEnv
from mp_gym.envs._demo_tools import canonical_quaternions, mat_to_quat, solve_ik, world_rotvec
from mp_gym.envs._markers import add_outline_marker, outline_geoms, set_outline
from mp_gym.envs._panel import (
    HANDLE_HEIGHT,
    PANEL_DEPTH,
    PANEL_THICKNESS,
    WeldGrasps,
    add_panel,
    grasp_offset,
    panel_grasp_frames,
    panel_rotation_trajectory,
)
from mp_gym.envs._scene import DUAL_ARM_Y, Scene, SceneBuilder, panda

__all__ = [
    "DEMO_SUCCESS_RATE",
    "DualPandaPanelRotate",
    "demo_actions",
    "demonstration",
    "make_demo_set",
    "run_demonstrator",
]

TRAIN_WIDTHS = (0.30, 0.40, 0.50)
TEST_WIDTHS = (0.35, 0.45)
PANEL_CENTRE = np.array([0.42, 0.0, 0.2])
GRASP_YAW = -np.pi / 4  # hand yaw in the panel frame: joint 7 starts near the middle of its range
FORCE_LIMIT = 50.0
ANGLE_TOL = np.deg2rad(3.0)
CENTRE_TOL = 0.02
ROTATION_TIME = 3.0
DEMO_SUCCESS_RATE = 1.0
"""Demonstrator success rate measured over 100 seeded contexts (seeds 0..99, training widths)."""

# Panel frame at rest: x along world +y (left arm side), normal up.
_PANEL_ROT0 = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])


def _panel_pose0() -> np.ndarray:
    pose = np.eye(4)
    pose[:3, :3] = _PANEL_ROT0
    pose[:3, 3] = PANEL_CENTRE
    return pose


class DualPandaPanelRotate(MPGymEnv):
    """Two Pandas rotate a panel held by pre-attached weld grasps (see the module docstring).

    Parameters
    ----------
    widths : {"train", "test"} or sequence of float
        Panel widths sampled at reset.
    force_limit : float
        Internal force (N) that breaks the welds.
    **kwargs
        Passed to :class:`~mp_gym.envs._base.MPGymEnv`.
    """

    default_episode_duration: ClassVar[float] = 4.5
    context_low: ClassVar[np.ndarray] = np.array([0.30, np.deg2rad(60.0), -1.0])
    context_high: ClassVar[np.ndarray] = np.array([0.50, np.deg2rad(90.0), 1.0])
    context_names: ClassVar[tuple[str, ...]] = ("width", "angle", "direction")

    def __init__(self, *, widths: Any = "train", force_limit: float = FORCE_LIMIT, **kwargs: Any):
        if isinstance(widths, str):
            check_choice(widths, "widths", ("train", "test"))
            widths = TRAIN_WIDTHS if widths == "train" else TEST_WIDTHS
        self.widths = tuple(float(w) for w in np.atleast_1d(np.asarray(widths, dtype=float)))
        if not self.widths or any(
            not (self.context_low[0] <= w <= self.context_high[0]) for w in self.widths
        ):
            raise ValueError(f"`widths` must lie in [0.30, 0.50] m; got {widths!r}")
        force_limit = check_positive(force_limit, "force_limit")
        self.grasps = WeldGrasps(
            ("left_tcp", "right_tcp"), ("panel_grasp_left", "panel_grasp_right"), limit=force_limit
        )
        self._force, self._peak_force, self._broken = 0.0, 0.0, False
        self._err = (0.0, 0.0)
        super().__init__(**kwargs)
        self._init_kwargs.update(widths=self.widths, force_limit=force_limit)

    # ------------------------------------------------------------------ scene
    def _build_scene(self) -> Scene:
        builder = SceneBuilder()
        builder.add_arm(panda(), prefix="left_", pos=(0.0, DUAL_ARM_Y, 0.0))
        builder.add_arm(panda(), prefix="right_", pos=(0.0, -DUAL_ARM_Y, 0.0))
        add_panel(builder.worldbody, max(TRAIN_WIDTHS), pos=PANEL_CENTRE,
                  quat=mat_to_quat(_PANEL_ROT0), grasp_yaw=GRASP_YAW)
        self.grasps.add(builder.spec)
        for prefix in ("left_", "right_"):  # the hands straddle the handles: no contact
            for body in ("hand", "left_finger", "right_finger", "link7"):
                builder.spec.add_exclude(bodyname1="panel", bodyname2=prefix + body)
        lift = np.array([0.0, 0.0, PANEL_THICKNESS / 2 + 0.002])  # just above the plate
        goal = builder.worldbody.add_body(  # outline of the panel at the goal angle
            name="panel_goal", mocap=True, pos=PANEL_CENTRE + lift)
        add_outline_marker(goal, "panel_goal", max(TRAIN_WIDTHS) / 2, PANEL_DEPTH / 2)
        builder.add_camera("task", pos=(1.8, -1.0, 1.25), lookat=(0.34, 0.0, 0.33), fovy=40)
        scene = builder.compile()
        model = scene.model
        self._goal_edges = outline_geoms(model, "panel_goal")
        self._goal_mocap = int(model.body("panel_goal").mocapid[0])
        self.grasps.bind(model)
        self._panel_body = model.body("panel").id
        self._panel_qadr = int(model.jnt_qposadr[model.joint("panel_free").id])
        self._geom = {
            n: model.geom(f"panel_{n}").id for n in ("plate", "handle_left", "handle_right")
        }
        self._sites = [model.site(s).id for s in self.grasps.grasp_sites]
        return scene

    def _set_width(self, width: float) -> None:
        m, off = self.model, grasp_offset(width)
        set_outline(m, self._goal_edges, width / 2, PANEL_DEPTH / 2)
        m.geom_size[self._geom["plate"], 0] = width / 2
        m.geom_rbound[self._geom["plate"]] = np.linalg.norm(m.geom_size[self._geom["plate"]])
        sides = ((1.0, "handle_left", self._sites[0]), (-1.0, "handle_right", self._sites[1]))
        for sign, side, site in sides:
            m.geom_pos[self._geom[side], 0] = sign * off
            m.site_pos[site] = (sign * off, 0.0, PANEL_THICKNESS / 2 + 0.75 * HANDLE_HEIGHT)

    # ------------------------------------------------------------------ hooks
    def _sample_context(self) -> np.ndarray:
        rng = self.np_random
        width = self.widths[int(rng.integers(len(self.widths)))]
        angle = rng.uniform(self.context_low[1], self.context_high[1])
        return np.array([width, angle, 1.0 if rng.integers(2) else -1.0])

    def _reset_task(self) -> None:
        width, _, direction = self.context
        if direction not in (-1.0, 1.0):
            raise ValueError(f"context `direction` must be -1 (cw) or +1 (ccw); got {direction}")
        self._set_width(width)
        turn = direction * self.context[1]
        self.data.mocap_quat[self._goal_mocap] = mat_to_quat(_PANEL_ROT0 @ np.array(
            [[np.cos(turn), -np.sin(turn), 0.0], [np.sin(turn), np.cos(turn), 0.0], [0, 0, 1]]))
        poses = _panel_pose0() @ panel_grasp_frames(width, GRASP_YAW)
        for k in range(2):
            arm = self.arms[k]
            q, _ = solve_ik(self.controller, k, poses[k, :3, 3], poses[k, :3, :3],
                            np.asarray(arm.home_qpos))
            self.data.qpos[arm.qpos_adr] = q
            self.data.ctrl[arm.actuator_ids] = q
        adr = self._panel_qadr
        self.data.qpos[adr : adr + 3] = PANEL_CENTRE
        self.data.qpos[adr + 3 : adr + 7] = mat_to_quat(_PANEL_ROT0)
        self.data.eq_active[self.grasps.eq_ids] = 1
        self._force, self._peak_force, self._broken = 0.0, 0.0, False

    def _panel_state(self) -> tuple[np.ndarray, float]:
        """Panel centre (3,) and rotation angle about the initial normal (rad)."""
        rot = self.data.xmat[self._panel_body].reshape(3, 3)
        rel = _PANEL_ROT0.T @ rot
        return self.data.xpos[self._panel_body].copy(), float(np.arctan2(rel[1, 0], rel[0, 0]))

    def _after_observe(self) -> None:
        # after every physics step (and at reset): measure the grasp force, break the welds
        # above the limit, and cache the errors used by success, rewards and metrics
        self._force, broke = self.grasps.enforce_limit(self.data)
        self._broken = self._broken or broke or not self.grasps.attached(self.data)
        self._peak_force = max(self._peak_force, self._force)
        centre, angle = self._panel_state()
        goal = self.context[1] * self.context[2]
        self._err = (float(np.linalg.norm(centre - PANEL_CENTRE)), float(abs(angle - goal)))

    def success_tolerances(self) -> dict[str, float]:
        """Terminal metric -> tolerance of this env's success criterion."""
        return {"angle_error": float(ANGLE_TOL), "position_error": CENTRE_TOL,
                "peak_internal_force": float(self.grasps.limit)}

    def _success(self) -> bool:
        moved, angle_err = self._err
        return (not self._broken) and angle_err < ANGLE_TOL and moved < CENTRE_TOL

    def _task_reward_terms(self) -> tuple[dict[str, float], dict[str, float]]:
        moved, angle_err = self._err
        force = float(rewards.tolerance(self._force, (0.0, 0.5 * FORCE_LIMIT), FORCE_LIMIT))
        dense = {
            "angle": float(rewards.tolerance(angle_err, (0.0, ANGLE_TOL), 0.5)),
            "centre": float(rewards.tolerance(moved, (0.0, CENTRE_TOL), 0.05)),
            "force": force - 1.0,
            "dropped": -1.0 if self._broken else 0.0,
        }
        terminal = {
            "angle": float(rewards.tolerance(angle_err, (0.0, ANGLE_TOL), 0.5)),
            "centre": float(rewards.tolerance(moved, (0.0, CENTRE_TOL), 0.05)),
            "peak_force": float(
                rewards.tolerance(self._peak_force, (0.0, FORCE_LIMIT), FORCE_LIMIT)
            ) - 1.0,
            "dropped": -1.0 if self._broken else 0.0,
        }
        return dense, terminal

    def _task_obs(self) -> np.ndarray:
        """Panel pose: position (3) and quaternion wxyz (4)."""
        adr = self._panel_qadr
        return self.data.qpos[adr : adr + 7].copy()

    def _metrics(self) -> dict[str, float]:
        moved, angle_err = self._err
        return {
            "angle_error": angle_err,
            "position_error": moved,
            "internal_force": self._force,
            "peak_internal_force": self._peak_force,
            "weld_broken": self._broken,
        }

    def __getstate__(self) -> dict[str, Any]:
        state = super().__getstate__()
        state["grasp"] = (self._force, self._peak_force, self._broken, self._err)
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        super().__setstate__(state)
        self._force, self._peak_force, self._broken, self._err = state["grasp"]
        self._set_width(float(self.context[0]))
        mujoco.mj_forward(self.model, self.data)


def demonstration(
    context: np.ndarray, dt: float = 0.02, duration: float = 4.5,
    rotation_time: float = ROTATION_TIME,
) -> np.ndarray:
    """Scripted demonstration for ``context = (width, angle, direction)``.

    Returns the TCP poses of both arms, shape (n, 2, 7) (position, quaternion wxyz), one per
    control step after reset (``n = round(duration / dt)``).
    """
    width, angle, direction = np.asarray(context, dtype=float)
    times = dt * np.arange(1, round(duration / dt) + 1)
    poses, _, _ = panel_rotation_trajectory(
        _panel_pose0(), panel_grasp_frames(width, GRASP_YAW), direction * angle, rotation_time,
        times,
    )
    out = np.zeros((len(times), 2, 7))
    out[..., :3] = poses[..., :3, 3]
    for i in range(len(times)):
        for k in range(2):
            out[i, k, 3:] = mat_to_quat(poses[i, k, :3, :3])
    return out


def demo_actions(env: MPGymEnv, poses: np.ndarray) -> np.ndarray:
    """Delta actions (n, action_dim) that make ``env``'s targets follow ``poses`` (n, narm, 7)."""
    n_arms = poses.shape[1]
    actions = np.zeros((len(poses), env.action_space.shape[0]))
    previous = [env.target_pose(k) for k in range(n_arms)]
    for i in range(len(poses)):
        col = 0
        for k in range(n_arms):
            actions[i, col : col + 3] = poses[i, k, :3] - previous[k][0]
            actions[i, col + 3 : col + 6] = world_rotvec(previous[k][1], poses[i, k, 3:])
            col += 6
            if env.arms[k].gripper_actuator_id >= 0:
                actions[i, col] = 1.0
                col += 1
            previous[k] = (poses[i, k, :3], poses[i, k, 3:])
    return actions


def run_demonstrator(env: DualPandaPanelRotate, seed: int) -> dict[str, Any]:
    """Reset with ``seed``, execute the demonstration and return the last step's info."""
    env = env.unwrapped
    env.reset(seed=seed)
    info: dict[str, Any] = {}
    for action in demo_actions(env, demonstration(env.context, env.dt)):
        _, _, _, truncated, info = env.step(action)
        if truncated:
            break
    return info


def make_demo_set(demos_per_context: int = 3, seed: int = 0) -> dict[str, np.ndarray]:
    """The recorded demonstration set ``assets/demos/dual_panda_panel_rotate.npz``.

    Contexts: every training width, both directions, 75°; each demo rotates by the context
    angle plus N(0, 0.5°) over 3 s × (1 + N(0, 0.03)) (seeded, deterministic). Arrays: ``T``
    (n,), ``Y`` (N, n, 2, 7) commanded TCP poses of both arms (left, right; position and
    quaternion wxyz), ``Y_measured`` (N, n, 2, 7) executed TCP poses, ``contexts`` (N, 3),
    ``context_index`` (N,), ``success`` (N,).
    """
    rng = np.random.default_rng(seed)
    env = DualPandaPanelRotate()
    keys = ("Y", "Y_measured", "contexts", "context_index", "success")
    arrays: dict[str, list] = {k: [] for k in keys}
    index = 0
    for width in TRAIN_WIDTHS:
        for direction in (-1.0, 1.0):
            context = np.array([width, np.deg2rad(75.0), direction])
            for _ in range(demos_per_context):
                env.reset(seed=0, options={"context": context})
                noisy = context.copy()
                noisy[1] += np.deg2rad(0.5) * rng.standard_normal()
                scale = 1.0 + 0.03 * rng.standard_normal()
                poses = demonstration(noisy, env.dt, 4.5, rotation_time=ROTATION_TIME * scale)
                measured = np.zeros_like(poses)
                for i, action in enumerate(demo_actions(env, poses)):
                    _, _, _, _, info = env.step(action)
                    measured[i] = [env.tcp_state(k)[:7] for k in range(2)]
                for k in range(2):
                    poses[:, k, 3:] = canonical_quaternions(poses[:, k, 3:])
                    measured[:, k, 3:] = canonical_quaternions(measured[:, k, 3:], poses[:, k, 3:])
                arrays["Y"].append(poses)
                arrays["Y_measured"].append(measured)
                arrays["contexts"].append(context)
                arrays["context_index"].append(index)
                arrays["success"].append(bool(info["is_success"]))
            index += 1
    env.close()
    times = env.dt * np.arange(1, env.episode_steps + 1)
    return {"T": times, **{k: np.array(v) for k, v in arrays.items()}}
