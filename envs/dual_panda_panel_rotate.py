"""``DualPandaPanelRotate``: two Pandas pinch a panel by friction, lift it and rotate it.

The panel (width ``w`` along its x axis, 0.2 m deep, 12 mm thick; mass and inertia follow the
width, :func:`~mp_gym.envs._panel.panel_inertial`) rests on a support column under its centre,
``PANEL_CENTRE``. Each hand starts open around one handle block. Nothing but friction holds
the panel: the finger pads (:mod:`mp_gym.envs._grasp`, condim 4, μ = 1.0 nominal) squeeze the
5 cm handles with the gripper actuator's force (ctrl 0: 800 N/m × 5 cm = 40 N per pad, inside
the Franka Hand's 70 N). The task: close both grippers, lift the panel by ``LIFT`` (3 cm), and
rotate it by ``direction * angle`` about its normal without moving its centre, without
squeezing, stretching or twisting it between the hands and without letting it slip.

Context ``(width, angle, direction)``: width (m) from ``widths`` (training set 0.30/0.40/0.50;
``widths="test"`` gives 0.35/0.45), angle uniform in [60°, 90°] (rad), direction −1 (cw) or +1
(ccw). The panel geometry, mass and inertia follow the width at reset (written into the
compiled model).

Randomised physics (:mod:`mp_gym.envs._randomise`, on by default, ``randomise=False`` or
``reset(options={"physics": ...})`` to fix): ``panel_mass_scale`` ∈ [0.8, 1.25] (plate mass),
``pad_friction`` ∈ [0.7, 1.2] (sliding μ of the pads), ``joint_noise`` ∈ [0, 0.003] rad
(standard deviation of the start-configuration noise of every arm joint, bounded to ±2σ).

Success (held for 0.5 s at the end): angle error < 3°, panel centre < 2 cm from the lifted goal
``PANEL_CENTRE + (0, 0, LIFT)``, both grasps closed and never lost since they closed, slip of
the panel relative to each TCP < 1 cm and < 0.1 rad, internal force ≤ 40 N and internal torque
≤ 2.5 N·m at **every physics step** from ``GRASP_SETTLE`` (0.1 s) after both grasps closed.
The internal wrench is read from a force and a torque sensor at the panel's mid-section
(:func:`~mp_gym.envs._panel.add_panel`: the load the panel carries between the hands, the
internal force of the Uchiyama–Dauchez decomposition); the base env records each sensor's
per-physics-step peak (``sensor_peaks``), and the norm of the component peaks is checked (an
upper bound of the true peak norm). ``info`` also reports the contact-based Uchiyama–Dauchez
wrench of the control step (``internal_force`` / ``internal_torque``,
:func:`~mp_gym.envs._grasp.internal_wrench`). The limits were tightened from 50 N / 3 N·m,
which the contextual imitation met on 97 % of the held-out contexts; the demonstrator stays
below 15 N / 1.5 N·m (``docs/envs.md``). ``info`` reports ``grasp_failed`` when a hand has not
closed on its handle ``GRASP_DEADLINE`` s after the start or lost it later (a drop): the episode
then fails; it never raises.

Demonstrator (:mod:`mp_gym.envs._panel_demo`, re-exported here: :func:`demonstration`,
replayed with :func:`demo_actions`): hold still for
``CLOSE_TIME`` while the grippers close, lift with a minimum-jerk profile over ``LIFT_TIME``,
then rotate the panel frame about its normal with a minimum-jerk angle over
``ROTATION_TIME``; both grasp poses are constant in the panel frame. Measured success rate:
99 % on 100 held-out contexts with randomised physics (``DEMO_SUCCESS_RATE``).
"""

from __future__ import annotations

from typing import Any, ClassVar

import mujoco
import numpy as np

from mp_gym._checks import check_choice, check_positive
from mp_gym.envs import rewards
from mp_gym.envs._base import MPGymEnv
from mp_gym.envs._demo_tools import mat_to_quat, solve_ik
from mp_gym.envs._grasp import (
    GraspMonitor,
    configure_friction_solver,
    configure_pads,
    internal_wrench,
    pad_geom_ids,
)
from mp_gym.envs._markers import add_outline_marker, outline_geoms, set_outline
from mp_gym.envs._panel import (
    MID_SENSORS,
    PANEL_DEPTH,
    PANEL_THICKNESS,
    add_panel,
    panel_grasp_frames,
    panel_inertial,
)
from mp_gym.envs._panel_demo import (
    CLOSE_TIME,
    GRASP_YAW,
    LIFT,
    LIFT_TIME,
    MOVE_TIME,
    PANEL_CENTRE,
    PANEL_ROT0,
    ROTATION_TIME,
    TEST_WIDTHS,
    TRAIN_WIDTHS,
    demo_actions,
    demonstration,
    grasp_pose_trajectory,
    make_demo_set,
    panel_pose0,
    run_demonstrator,
)
from mp_gym.envs._randomise import PhysicsRanges
from mp_gym.envs._randomised_task import RandomisedTask
from mp_gym.envs._scene import DUAL_ARM_Y, Scene, SceneBuilder, panda

__all__ = [
    "CLOSE_TIME",
    "DEMO_SUCCESS_RATE",
    "LIFT",
    "LIFT_TIME",
    "MOVE_TIME",
    "PANEL_CENTRE",
    "ROTATION_TIME",
    "DualPandaPanelRotate",
    "demo_actions",
    "demonstration",
    "grasp_pose_trajectory",
    "make_demo_set",
    "run_demonstrator",
]

FORCE_LIMIT = 40.0
TORQUE_LIMIT = 2.5
SLIP_POSITION_TOL = 0.01
SLIP_ANGLE_TOL = 0.1
ANGLE_TOL = np.deg2rad(3.0)
CENTRE_TOL = 0.02
GRASP_DEADLINE = 0.5
GRASP_SETTLE = 0.1
"""The wrench limits apply from this long (s) after both grasps first closed."""
DEMO_SUCCESS_RATE = 0.99
"""Demonstrator success rate on the 100 held-out contexts of ``benchmarks/bench_success.py``
(unseen widths 0.35 / 0.45 m, randomised physics)."""


class DualPandaPanelRotate(RandomisedTask, MPGymEnv):
    """Two Pandas lift and rotate a panel held by friction grasps (see the module docstring).

    Parameters
    ----------
    widths : {"train", "test"} or sequence of float
        Panel widths sampled at reset.
    force_limit, torque_limit : float
        Limits of the internal force (N) and torque (N·m) of the grasp.
    randomise : bool
        Draw the physics parameters at every reset (default); ``False`` uses the nominal ones.
    **kwargs
        Passed to :class:`~mp_gym.envs._base.MPGymEnv`.
    """

    default_episode_duration: ClassVar[float] = 4.0
    context_low: ClassVar[np.ndarray] = np.array([0.30, np.deg2rad(60.0), -1.0])
    context_high: ClassVar[np.ndarray] = np.array([0.50, np.deg2rad(90.0), 1.0])
    context_names: ClassVar[tuple[str, ...]] = ("width", "angle", "direction")
    physics_ranges = PhysicsRanges({
        "panel_mass_scale": (0.8, 1.25, 1.0),
        "pad_friction": (0.7, 1.2, 1.0),
        "joint_noise": (0.0, 0.003, 0.0),
    })

    def __init__(self, *, widths: Any = "train", force_limit: float = FORCE_LIMIT,
                 torque_limit: float = TORQUE_LIMIT, randomise: bool = True, **kwargs: Any):
        if isinstance(widths, str):
            check_choice(widths, "widths", ("train", "test"))
            widths = TRAIN_WIDTHS if widths == "train" else TEST_WIDTHS
        self.widths = tuple(float(w) for w in np.atleast_1d(np.asarray(widths, dtype=float)))
        if not self.widths or any(
            not (self.context_low[0] <= w <= self.context_high[0]) for w in self.widths
        ):
            raise ValueError(f"`widths` must lie in [0.30, 0.50] m; got {widths!r}")
        self.force_limit = check_positive(force_limit, "force_limit")
        self.torque_limit = check_positive(torque_limit, "torque_limit")
        self._clear_grasp_metrics()
        self._err = (0.0, 0.0)
        super().__init__(randomise=randomise, **kwargs)
        self._init_kwargs.update(widths=self.widths, force_limit=self.force_limit,
                                 torque_limit=self.torque_limit)

    def _clear_grasp_metrics(self) -> None:
        self._wrench = (0.0, 0.0)
        self._peak = [0.0, 0.0]
        self._slip = (0.0, 0.0)
        self._closed = False
        self._held: float | None = None  # time both grasps first closed
        self._failed = False

    # ------------------------------------------------------------------ scene
    def _build_scene(self) -> Scene:
        builder = SceneBuilder()
        builder.add_arm(panda(), prefix="left_", pos=(0.0, DUAL_ARM_Y, 0.0))
        builder.add_arm(panda(), prefix="right_", pos=(0.0, -DUAL_ARM_Y, 0.0))
        add_panel(builder.worldbody, max(TRAIN_WIDTHS), pos=PANEL_CENTRE,
                  quat=mat_to_quat(PANEL_ROT0), grasp_yaw=GRASP_YAW, spec=builder.spec)
        for prefix in ("left_", "right_"):
            configure_pads(builder.spec, prefix)
        configure_friction_solver(builder.spec)
        lift = np.array([0.0, 0.0, LIFT + PANEL_THICKNESS / 2 + 0.002])  # above the lifted plate
        goal = builder.worldbody.add_body(  # outline of the panel at the goal angle
            name="panel_goal", mocap=True, pos=PANEL_CENTRE + lift)
        add_outline_marker(goal, "panel_goal", max(TRAIN_WIDTHS) / 2, PANEL_DEPTH / 2)
        builder.add_camera("task", pos=(1.8, -1.0, 1.25), lookat=(0.34, 0.0, 0.33), fovy=40)
        scene = builder.compile()
        model = scene.model
        self._goal_edges = outline_geoms(model, "panel_goal")
        self._goal_mocap = int(model.body("panel_goal").mocapid[0])
        self._panel_body = model.body("panel").id
        self._halves = (self._panel_body, model.body("panel_right").id)
        self._mid = [int(model.sensor_adr[model.sensor(f"panel_mid_{k}").id])
                     for k in MID_SENSORS]
        self._panel_qadr = int(model.jnt_qposadr[model.joint("panel_free").id])
        self._geom = {
            n: model.geom(f"panel_{n}").id
            for n in ("plate", "plate_right", "handle_left", "handle_right")
        }
        self._sites = [model.site(f"panel_grasp_{s}").id for s in ("left", "right")]
        self.monitors = (GraspMonitor(model, "left_", "panel"),
                         GraspMonitor(model, "right_", "panel_right"))
        self._pads = np.array([pad_geom_ids(model, p) for p in ("left_", "right_")]).ravel()
        self._state_buf = np.zeros(
            mujoco.mj_stateSize(model, mujoco.mjtState.mjSTATE_INTEGRATION))
        return scene

    def _set_width(self, width: float, mass_scale: float = 1.0) -> None:
        """Write the panel of ``width`` (geometry, mass, inertia) into the compiled model."""
        m = self.model
        set_outline(m, self._goal_edges, width / 2, PANEL_DEPTH / 2)
        frames = panel_grasp_frames(width, GRASP_YAW)
        for k, (half, sign) in enumerate((("left", 1.0), ("right", -1.0))):
            plate = self._geom["plate" if half == "left" else "plate_right"]
            m.geom_size[plate, 0] = width / 4
            m.geom_pos[plate, 0] = sign * width / 4
            m.geom_aabb[plate, 3] = width / 4
            m.geom_rbound[plate] = np.linalg.norm(m.geom_size[plate])
            m.geom_pos[self._geom[f"handle_{half}"], :2] = frames[k, :2, 3]
            m.site_pos[self._sites[k]] = frames[k, :3, 3]
            mass, com, inertia = panel_inertial(width, GRASP_YAW, mass_scale, side=half)
            values, vectors = np.linalg.eigh(inertia)
            if np.linalg.det(vectors) < 0:
                vectors[:, 0] *= -1.0
            quat = np.zeros(4)
            mujoco.mju_mat2Quat(quat, vectors.ravel())
            b = self._halves[k]
            m.body_mass[b], m.body_ipos[b], m.body_inertia[b], m.body_iquat[b] = (
                mass, com, values, quat)

    def _apply_physics(self, params: dict[str, float]) -> None:
        self._set_width(float(self.context[0]), params["panel_mass_scale"])
        self.model.geom_friction[self._pads, 0] = params["pad_friction"]
        # masses changed: refresh the model's derived constants (mj_setConst uses the data as
        # scratch, so the state is saved around it); no rebuild
        kind = mujoco.mjtState.mjSTATE_INTEGRATION
        mujoco.mj_getState(self.model, self.data, self._state_buf, kind)
        mujoco.mj_setConst(self.model, self.data)
        mujoco.mj_setState(self.model, self.data, self._state_buf, kind)

    # ------------------------------------------------------------------ hooks
    def _sample_context(self) -> np.ndarray:
        rng = self.np_random
        width = self.widths[int(rng.integers(len(self.widths)))]
        angle = rng.uniform(self.context_low[1], self.context_high[1])
        return np.array([width, angle, 1.0 if rng.integers(2) else -1.0])

    def _reset_task(self) -> None:
        width, _, direction = self.context
        if direction not in (-1.0, 1.0):
            raise ValueError(
                f"context `direction` must be -1 (cw) or +1 (ccw); got {direction}")
        n_joints = sum(arm.n_joints for arm in self.arms)
        physics = self._draw_physics(n_joints)
        turn = direction * self.context[1]
        self.data.mocap_quat[self._goal_mocap] = mat_to_quat(PANEL_ROT0 @ np.array(
            [[np.cos(turn), -np.sin(turn), 0.0], [np.sin(turn), np.cos(turn), 0.0], [0, 0, 1]]))
        poses = panel_pose0() @ panel_grasp_frames(width, GRASP_YAW)
        start = 0
        for k in range(2):
            arm = self.arms[k]
            q, _ = solve_ik(self.controller, k, poses[k, :3, 3], poses[k, :3, :3],
                            np.asarray(arm.home_qpos))
            q = q + physics["joint_noise"] * self.start_noise[start : start + arm.n_joints]
            start += arm.n_joints
            self.data.qpos[arm.qpos_adr] = q
            self.data.ctrl[arm.actuator_ids] = q
        adr = self._panel_qadr
        self.data.qpos[adr : adr + 3] = PANEL_CENTRE
        self.data.qpos[adr + 3 : adr + 7] = mat_to_quat(PANEL_ROT0)
        for monitor in self.monitors:
            monitor.reset()
        self._clear_grasp_metrics()

    def _allowed_contact_geoms(self) -> set[int]:
        return {self._geom["handle_left"], self._geom["handle_right"]}

    def _panel_state(self) -> tuple[np.ndarray, float]:
        """Panel centre (3,) and rotation angle about the initial normal (rad)."""
        rot = self.data.xmat[self._panel_body].reshape(3, 3)
        rel = PANEL_ROT0.T @ rot
        centre = self.data.xpos[self._panel_body]  # body frame origin: the plate centre
        return centre.copy(), float(np.arctan2(rel[1, 0], rel[0, 0]))

    def _after_observe(self) -> None:
        # the grasp wrench (contacts, this control step), closure and slip of both hands
        (f_l, t_l, closed_l, slip_l), (f_r, t_r, closed_r, slip_r) = (
            m.update(self.model, self.data) for m in self.monitors)
        self._wrench = internal_wrench(f_l, t_l, f_r, t_r)
        # the limits: the mid-section sensors' peaks over this control step's physics steps
        # (the norm of the per-component peaks, never below the true peak norm), from the
        # time GRASP_SETTLE after both grasps first closed (the fingers' closing impact and
        # the panel resting on its support come before)
        if self._held is not None and self.data.time > self._held + GRASP_SETTLE - 1e-9:
            peaks = self.sensor_peaks
            force, torque = (float(np.sqrt(np.sum(peaks[a : a + 3] ** 2))) for a in self._mid)
            self._peak = [max(self._peak[0], force), max(self._peak[1], torque)]
        if self._held is None and all(m.reference is not None for m in self.monitors):
            self._held = float(self.data.time)
        self._closed = closed_l and closed_r
        self._slip = (max(slip_l[0], slip_r[0]), max(slip_l[1], slip_r[1]))
        lost = any(m.lost for m in self.monitors)
        late = self.data.time >= GRASP_DEADLINE and any(
            m.reference is None for m in self.monitors)
        self._failed = self._failed or lost or late
        centre, angle = self._panel_state()
        goal = self.context[1] * self.context[2]
        target = PANEL_CENTRE + np.array([0.0, 0.0, LIFT])
        self._err = (float(np.linalg.norm(centre - target)), float(abs(angle - goal)))

    def _slip_ok(self) -> bool:
        return max(m.max_slip[0] for m in self.monitors) < SLIP_POSITION_TOL and max(
            m.max_slip[1] for m in self.monitors) < SLIP_ANGLE_TOL

    def success_tolerances(self) -> dict[str, float]:
        """Terminal metric -> tolerance of this env's success criterion."""
        return {"angle_error": float(ANGLE_TOL), "position_error": CENTRE_TOL,
                "peak_internal_force": float(self.force_limit),
                "peak_internal_torque": float(self.torque_limit),
                "slip_position": SLIP_POSITION_TOL}

    def _success(self) -> bool:
        moved, angle_err = self._err
        return (not self._failed and self._closed and self._slip_ok()
                and self._peak[0] <= self.force_limit and self._peak[1] <= self.torque_limit
                and angle_err < ANGLE_TOL and moved < CENTRE_TOL)

    def _task_reward_terms(self) -> tuple[dict[str, float], dict[str, float]]:
        moved, angle_err = self._err
        force, torque = self._wrench
        slip = float(rewards.tolerance(self._slip[0], (0.0, SLIP_POSITION_TOL), 0.02))
        angle = float(rewards.tolerance(angle_err, (0.0, ANGLE_TOL), 0.5))
        centre = float(rewards.tolerance(moved, (0.0, CENTRE_TOL), 0.05))
        dense = {
            "angle": angle,
            "centre": centre,
            "force": float(rewards.tolerance(force, (0.0, 0.5 * self.force_limit),
                                             self.force_limit)) - 1.0,
            "torque": float(rewards.tolerance(torque, (0.0, 0.5 * self.torque_limit),
                                              self.torque_limit)) - 1.0,
            "slip": slip - 1.0,
            "grasp_failed": -1.0 if self._failed else 0.0,
        }
        terminal = {
            "angle": angle,
            "centre": centre,
            "peak_force": float(rewards.tolerance(self._peak[0], (0.0, self.force_limit),
                                                  self.force_limit)) - 1.0,
            "peak_torque": float(rewards.tolerance(self._peak[1], (0.0, self.torque_limit),
                                                   self.torque_limit)) - 1.0,
            "slip": slip - 1.0,
            "grasp_failed": -1.0 if self._failed else 0.0,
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
            "internal_force": self._wrench[0],
            "internal_torque": self._wrench[1],
            "peak_internal_force": self._peak[0],
            "peak_internal_torque": self._peak[1],
            "slip_position": max(m.max_slip[0] for m in self.monitors),
            "slip_angle": max(m.max_slip[1] for m in self.monitors),
            "grasp_closed": self._closed,
            "grasp_failed": self._failed,
        }

    def __getstate__(self) -> dict[str, Any]:
        state = super().__getstate__()
        state["grasp"] = (self._wrench, list(self._peak), self._slip, self._closed,
                          self._held, self._failed, self._err,
                          [m.state() for m in self.monitors])
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        super().__setstate__(state)
        (self._wrench, self._peak, self._slip, self._closed, self._held, self._failed,
         self._err, monitors) = state["grasp"]
        self._peak = list(self._peak)
        for m, s in zip(self.monitors, monitors, strict=True):
            m.set_state(s)
