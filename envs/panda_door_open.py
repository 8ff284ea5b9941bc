"""``PandaDoorOpen``: one Panda turns a lever handle to unlatch a hinged door and pulls it open.

The door (:mod:`mp_gym.envs._door`) stands on the table facing the robot: a 0.25 m high leaf
of width ``w`` on a vertical hinge that opens towards the robot, a lever handle 5 cm from the
free edge on a spring-loaded joint, and a **contact latch**: a tongue on the handle reaches
behind a catch block of the frame, so the door cannot open until the lever is lifted by
about 0.34 rad (``UNLATCH_ANGLE``). The hand pinches the 1.5 cm deep lever by friction from
above (finger pads of :mod:`mp_gym.envs._grasp`; ctrl 0: 800 N/m × 1.5 cm = 12 N per pad);
pulling, the far finger also pushes on the lever's back face.

Context (4,): ``door_x`` ∈ [0.55, 0.65] m (the leaf's robot-side plane; 0.60 ± 5 cm),
``door_y`` ∈ [−0.05, 0.05] m (the leaf's centre), ``side`` ∈ {−1, +1} (+1: hinge on the +y
side, the handle on the −y side; −1 mirrored) and ``width`` ∈ [0.25, 0.40] m. Both doors
are in the compiled scene; the inactive one is parked 3 m away and the active one is
moved and resized in the compiled model at reset (no rebuild).

Randomised physics (:mod:`mp_gym.envs._randomise`, on by default): ``hinge_damping`` ∈
[0.05, 0.5] N·m·s/rad (nominal 0.2), ``hinge_friction`` ∈ [0.0, 0.3] N·m (dry friction,
MuJoCo ``frictionloss``; nominal 0.1), ``pad_friction`` ∈ [0.7, 1.2], ``joint_noise`` ∈
[0, 0.003] rad (start configuration noise).

Success (held for the last 0.5 s): hinge angle ≥ 0.3 rad. ``info`` reports ``hinge_angle``,
``handle_angle``, ``unlatched`` (the lever has been beyond ``UNLATCH_ANGLE`` while the door
was closed), ``hinge_shortfall`` = max(0, 0.3 − angle), ``grasp_closed``, ``slip_position``,
``slip_angle``.

Reward terms (dense): ``reach`` (0.2 · tolerance of the TCP's distance to the lever grasp
point), ``handle`` (0.2 · tolerance of the lever angle short of ``UNLATCH_ANGLE``), ``door``
(tolerance of the shortfall, margin 0.3 rad); temporal_sparse: ``door`` and ``success`` on the
last step; plus the common safety terms (the lever is an allowed contact).

Demonstrator (:func:`demonstration`): approach above the lever with the hand pointing down
and the gripper opened to 3.5 cm (1.0 s), descend around it (0.4 s), close (0.3 s), lift the
lever to 0.55 rad about its spindle (0.5 s), then follow the arc about the hinge to 0.45 rad
(1.2 s), the grasp fixed in the handle frame (:func:`~mp_gym.envs._door.grasp_pose`);
minimum-jerk phases, open loop; episodes last 3.9 s. Measured success over 100 seeded contexts
(seeds 0..99, randomised physics): 100/100 (``DEMO_SUCCESS_RATE``).
"""

from __future__ import annotations

from typing import Any, ClassVar

import mujoco
import numpy as np

from mp_gym.envs import rewards
from mp_gym.envs._base import MPGymEnv
from mp_gym.envs._demo_tools import (
    canonical_quaternions,
    demo_actions,
    demo_times,
    home_pose,
    mat_to_quat,
    record_demo_set,
    run_open_loop,
)
from mp_gym.envs._door import (
    DOOR_HEIGHT,
    GRASP_HEIGHT,
    GRIPPER_PREOPEN,
    HANDLE_HEIGHT,
    LEAF_MASS,
    LEVER_GRASP,
    THICKNESS,
    UNLATCH_ANGLE,
    add_door,
    door_geometry,
    grasp_pose,
)
from mp_gym.envs._grasp import (
    GraspMonitor,
    grasping_panda_builder,
    pad_geom_ids,
)
from mp_gym.envs._randomise import PhysicsRanges
from mp_gym.envs._randomised_task import RandomisedTask
from mp_gym.envs._scene import Scene
from mp_gym.policies._rotations import minimum_jerk, quaternion_slerp

__all__ = [
    "DEMO_SUCCESS_RATE",
    "PandaDoorOpen",
    "demo_actions",
    "demonstration",
    "gripper_schedule",
    "make_demo_set",
    "run_demonstrator",
]

ANGLE_GOAL = 0.3
TURN_ANGLE = 0.55
OPEN_ANGLE = 0.45
STANDOFF = 0.06
PHASES = {"approach": 1.0, "insert": 1.4, "close": 1.7, "turn": 2.2, "open": 3.4}
CLOSE_TIME = PHASES["insert"]
MOVE_TIME = PHASES["open"]
PARK = 3.0  # y distance (m) of the inactive door
DEMO_SUCCESS_RATE = 1.0
"""Demonstrator success rate over 100 seeded contexts (seeds 0..99, randomised physics):
100/100 (``python -m mp_gym.envs.demonstrator_success``)."""
SIDES = {1.0: "door_l", -1.0: "door_r"}
PREOPEN_ACTION = 2.0 * GRIPPER_PREOPEN / 0.08 - 1.0
"""Gripper action of the approach (linear in the opening; 0.08 m is fully open)."""


class PandaDoorOpen(RandomisedTask, MPGymEnv):
    """Unlatch a door by its lever handle and pull it open (see the module docstring).

    Parameters: those of :class:`~mp_gym.envs._randomised_task.RandomisedTask`.
    """

    default_episode_duration: ClassVar[float] = 3.9
    context_low: ClassVar[np.ndarray] = np.array([0.55, -0.05, -1.0, 0.25])
    context_high: ClassVar[np.ndarray] = np.array([0.65, 0.05, 1.0, 0.40])
    context_names: ClassVar[tuple[str, ...]] = ("door_x", "door_y", "side", "width")
    workspace_low: ClassVar[tuple[float, float, float]] = (0.15, -0.5, 0.05)
    workspace_high: ClassVar[tuple[float, float, float]] = (0.8, 0.5, 0.7)
    physics_ranges = PhysicsRanges({
        "hinge_damping": (0.05, 0.5, 0.2),
        "hinge_friction": (0.0, 0.3, 0.1),
        "pad_friction": (0.7, 1.2, 1.0),
        "joint_noise": (0.0, 0.003, 0.0),
    })

    def __init__(self, *, randomise: bool = True, **kwargs: Any) -> None:
        self._clear_metrics()
        self.context = 0.5 * (self.context_low + self.context_high)  # before the first reset
        super().__init__(randomise=randomise, **kwargs)

    def _clear_metrics(self) -> None:
        self._angles = (0.0, 0.0)
        self._unlatched = False
        self._closed = False
        self._slip = (0.0, 0.0)

    # ------------------------------------------------------------------ scene
    def _build_scene(self) -> Scene:
        builder = grasping_panda_builder()
        for side, name in SIDES.items():
            add_door(builder.worldbody, name, side)
        scene = builder.compile()
        m = scene.model
        self._ids = {}
        for side, name in SIDES.items():
            self._ids[side] = {
                "frame": m.body(name).id, "leaf_body": m.body(f"{name}_leaf_body").id,
                "handle_body": m.body(f"{name}_handle").id, "leaf": m.geom(f"{name}_leaf").id,
                "catch": m.geom(f"{name}_catch").id, "lever": m.geom(f"{name}_lever").id,
                "hinge_q": int(m.jnt_qposadr[m.joint(f"{name}_hinge").id]),
                "handle_q": int(m.jnt_qposadr[m.joint(f"{name}_handle_joint").id]),
                "hinge_dof": int(m.jnt_dofadr[m.joint(f"{name}_hinge").id]),
                "monitor": GraspMonitor(m, "", f"{name}_handle", wrench=False),
            }
        self._pads = np.array(pad_geom_ids(m, ""))
        self._state_buf = np.zeros(mujoco.mj_stateSize(m, mujoco.mjtState.mjSTATE_INTEGRATION))
        return scene

    @property
    def side(self) -> float:
        """Hinge side of the current context (+1 or −1)."""
        return 1.0 if self.context[2] > 0 else -1.0

    @property
    def monitor(self) -> GraspMonitor:
        """The grasp monitor of the active door's handle."""
        return self._ids[self.side]["monitor"]

    def _place_doors(self) -> None:
        m = self.model
        x, y, _, width = self.context
        for side, ids in self._ids.items():
            active = side == self.side
            m.body_pos[ids["frame"]] = (x, y if active else PARK * side, HANDLE_HEIGHT)
            geo = door_geometry(width, side)
            m.body_pos[ids["leaf_body"]] = geo["hinge"]
            m.body_pos[ids["handle_body"]] = geo["handle"]
            m.geom_pos[ids["catch"]] = geo["catch"]
            leaf = ids["leaf"]
            m.geom_size[leaf, 1] = width / 2
            m.geom_pos[leaf] = geo["leaf"]
            m.geom_aabb[leaf, 4] = width / 2
            m.geom_rbound[leaf] = np.linalg.norm(m.geom_size[leaf])
            b = ids["leaf_body"]
            a, c = THICKNESS, DOOR_HEIGHT
            m.body_ipos[b] = geo["leaf"]
            m.body_iquat[b] = (1.0, 0.0, 0.0, 0.0)
            m.body_inertia[b] = LEAF_MASS / 12.0 * np.array(
                [width**2 + c**2, a**2 + c**2, a**2 + width**2])

    def _apply_physics(self, params: dict[str, float]) -> None:
        self._place_doors()
        for ids in self._ids.values():
            self.model.dof_damping[ids["hinge_dof"]] = params["hinge_damping"]
            self.model.dof_frictionloss[ids["hinge_dof"]] = params["hinge_friction"]
        self.model.geom_friction[self._pads, 0] = params["pad_friction"]
        kind = mujoco.mjtState.mjSTATE_INTEGRATION  # mj_setConst uses the data as scratch
        mujoco.mj_getState(self.model, self.data, self._state_buf, kind)
        mujoco.mj_setConst(self.model, self.data)
        mujoco.mj_setState(self.model, self.data, self._state_buf, kind)

    # ------------------------------------------------------------------ hooks
    def _sample_context(self) -> np.ndarray:
        rng = self.np_random
        x, y = rng.uniform(self.context_low[:2], self.context_high[:2])
        side = 1.0 if rng.integers(2) else -1.0
        return np.array([x, y, side, rng.uniform(self.context_low[3], self.context_high[3])])

    def _reset_task(self) -> None:
        if self.context[2] not in (-1.0, 1.0):
            raise ValueError(f"context `side` must be -1 or +1; got {self.context[2]}")
        arm = self.arms[0]
        physics = self._draw_physics(arm.n_joints)
        q = np.asarray(arm.home_qpos) + physics["joint_noise"] * self.start_noise
        self.data.qpos[arm.qpos_adr] = q
        self.data.ctrl[arm.actuator_ids] = q
        for ids in self._ids.values():
            self.data.qpos[ids["hinge_q"]] = 0.0
            self.data.qpos[ids["handle_q"]] = 0.0
            ids["monitor"].reset()
        self._clear_metrics()

    def door_angles(self) -> tuple[float, float]:
        """Measured hinge angle and lever angle (rad) of the active door."""
        ids = self._ids[self.side]
        return float(self.data.qpos[ids["hinge_q"]]), float(self.data.qpos[ids["handle_q"]])

    def _after_observe(self) -> None:
        _, _, closed, slip = self.monitor.update(self.model, self.data)
        self._closed = closed
        if closed:  # slip while held (after a release the hand moves away on purpose)
            self._slip = (max(self._slip[0], slip[0]), max(self._slip[1], slip[1]))
        self._angles = self.door_angles()
        if self._angles[1] >= UNLATCH_ANGLE and self._angles[0] < 0.02:
            self._unlatched = True

    def _success(self) -> bool:
        return self._angles[0] >= ANGLE_GOAL

    def _shortfall(self) -> float:
        return max(0.0, ANGLE_GOAL - self._angles[0])

    def _task_reward_terms(self) -> tuple[dict[str, float], dict[str, float]]:
        handle = self._angles[1]
        body = self._ids[self.side]["handle_body"]  # the lever grasp point, as grasp_pose
        pos = self.data.xpos[body] + self.data.xmat[body].reshape(3, 3) @ (
            0.0, self.side * LEVER_GRASP, GRASP_HEIGHT)
        reach = float(rewards.tolerance(float(np.linalg.norm(self._tcp[0, :3] - pos)),
                                        (0.0, 0.01), 0.3))
        turned = float(rewards.tolerance(max(0.0, UNLATCH_ANGLE - handle), (0.0, 0.0), 0.3))
        door = float(rewards.tolerance(self._shortfall(), (0.0, 0.0), ANGLE_GOAL))
        dense = {"reach": 0.2 * reach, "handle": 0.2 * (1.0 if self._unlatched else turned),
                 "door": door}
        terminal = {"door": door, "success": 1.0 if self._success() else 0.0}
        return dense, terminal

    def _allowed_contact_geoms(self) -> set[int]:
        return {self._ids[self.side]["lever"]}

    def _task_obs(self) -> np.ndarray:
        """Hinge angle and lever angle of the active door (2,)."""
        return np.array(self.door_angles())

    def success_tolerances(self) -> dict[str, float]:
        """Terminal metric -> tolerance of this env's success criterion (the shortfall of the
        hinge angle from the goal, whose tolerance is the goal itself)."""
        return {"hinge_shortfall": ANGLE_GOAL}

    def _metrics(self) -> dict[str, Any]:
        return {
            "hinge_angle": self._angles[0],
            "handle_angle": self._angles[1],
            "hinge_shortfall": self._shortfall(),
            "unlatched": self._unlatched,
            "grasp_closed": self._closed,
            "slip_position": self._slip[0],
            "slip_angle": self._slip[1],
        }

    # ------------------------------------------------------------------ pickling
    def __getstate__(self) -> dict[str, Any]:
        state = super().__getstate__()
        state["door"] = (self._angles, self._unlatched, self._closed, self._slip,
                         {s: ids["monitor"].state() for s, ids in self._ids.items()})
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        super().__setstate__(state)
        self._angles, self._unlatched, self._closed, self._slip, monitors = state["door"]
        for s, ids in self._ids.items():
            ids["monitor"].set_state(monitors[s])


def door_pose_trajectory(context: np.ndarray, times: np.ndarray, start_pos: np.ndarray,
                         start_quat: np.ndarray, turn_angle: float = TURN_ANGLE,
                         open_angle: float = OPEN_ANGLE) -> np.ndarray:
    """TCP poses (n, 7) (position, quaternion wxyz) of the demonstration at ``times`` (s):
    the lever is lifted to ``turn_angle`` and the door pulled to ``open_angle`` (rad)."""
    x, y, side, width = (float(v) for v in context)
    side = 1.0 if side > 0 else -1.0
    frame = np.array([x, y, HANDLE_HEIGHT])
    times = np.asarray(times, dtype=float)
    out = np.zeros((len(times), 7))
    pre, rot = grasp_pose(frame, width, side, 0.0, 0.0, standoff=STANDOFF)
    q_grasp = mat_to_quat(rot)
    s_app = minimum_jerk(times / PHASES["approach"])[0]
    s_in = minimum_jerk((times - PHASES["approach"]) / (PHASES["insert"] - PHASES["approach"]))[0]
    s_turn = minimum_jerk((times - PHASES["close"]) / (PHASES["turn"] - PHASES["close"]))[0]
    s_open = minimum_jerk((times - PHASES["turn"]) / (PHASES["open"] - PHASES["turn"]))[0]
    q_app = quaternion_slerp(np.asarray(start_quat), q_grasp, s_app)
    for i, t in enumerate(times):
        if t <= PHASES["approach"]:
            out[i, :3] = start_pos + s_app[i] * (pre - start_pos)
            out[i, 3:] = q_app[i]
            continue
        pos, rot = grasp_pose(frame, width, side, open_angle * s_open[i],
                              turn_angle * s_turn[i], standoff=STANDOFF * (1.0 - s_in[i]))
        out[i, :3] = pos
        out[i, 3:] = mat_to_quat(rot)
    out[:, 3:] = canonical_quaternions(out[:, 3:])
    return out


def gripper_schedule(times: np.ndarray, time_scale: float = 1.0) -> np.ndarray:
    """Gripper actions (n,): opened to ``GRIPPER_PREOPEN`` (3.5 cm), closed (−1) from
    ``CLOSE_TIME`` × ``time_scale``."""
    times = np.asarray(times, dtype=float)
    return np.where(times >= CLOSE_TIME * time_scale, -1.0, PREOPEN_ACTION)


def demonstration(env: PandaDoorOpen, context: np.ndarray | None = None,
                  duration: float | None = None, from_zero: bool = False,
                  turn_angle: float = TURN_ANGLE, open_angle: float = OPEN_ANGLE
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Times (n,), TCP poses (n, 7) and gripper actions (n,) of the scripted demonstration
    (one per control step after reset; with ``from_zero`` from t = 0, the start pose)."""
    env = env.unwrapped
    context = env.context if context is None else np.asarray(context, dtype=float)
    times = demo_times(env, duration, from_zero)
    pos, quat = home_pose(env)
    poses = door_pose_trajectory(context, times, pos, quat, turn_angle, open_angle)
    return times, poses, gripper_schedule(times)


def run_demonstrator(env: PandaDoorOpen, seed: int, options: dict | None = None, *,
                     context: np.ndarray | None = None,
                     turn_angle: float = TURN_ANGLE) -> dict[str, Any]:
    """Reset with ``seed``, execute the demonstration and return the last step's info."""
    return run_open_loop(env, seed, options, context,
                         lambda e: demonstration(e, turn_angle=turn_angle))


def _varied_demo(env: PandaDoorOpen, context: np.ndarray, rng: np.random.Generator
                 ) -> tuple[np.ndarray, np.ndarray]:
    """Poses and gripper of the demonstration opening to 0.45 rad × (1 + N(0, 0.05))."""
    opening = OPEN_ANGLE * (1.0 + 0.05 * rng.standard_normal())
    _, poses, gripper = demonstration(env, open_angle=opening)
    return poses, gripper


def make_demo_set(n_contexts: int = 30, demos_per_context: int = 1, seed: int = 0
                  ) -> dict[str, np.ndarray]:
    """The recorded demonstration set ``assets/demos/panda_door_open.npz`` (deterministic).

    Training contexts only (:mod:`mp_gym.envs.protocol`): the contexts of ``reset(seed=s)``
    for the first ``n_contexts`` training seeds; each demo resets with its own training seed
    (randomised physics, start noise) and opens to 0.45 rad × (1 + N(0, 0.05)) (seeded).
    Arrays: ``T`` (n,), ``Y`` (N, n, 7) commanded TCP poses, ``gripper`` (N, n),
    ``Y_measured`` (N, n, 7), ``angles`` (N, n, 2) hinge and lever angles, ``contexts``
    (N, 4), ``context_index`` (N,), ``seeds`` (N,), ``success`` (N,).
    """
    return record_demo_set(PandaDoorOpen(), n_contexts, demos_per_context, seed, "angles",
                           _varied_demo, PandaDoorOpen.door_angles)
