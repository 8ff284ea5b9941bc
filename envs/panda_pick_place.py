"""``PandaPickPlace``: one Panda picks a 5 cm cube by friction and places it at a goal.

Context (6,): cube start ``(cube_x, cube_y, cube_yaw)`` with x ∈ 0.50 ± 0.15 m,
y ∈ 0.00 ± 0.15 m, yaw ∈ [−π, π] (any yaw), and the goal of the cube centre
``(goal_x, goal_y, goal_z)`` with x ∈ 0.50 ± 0.15 m, y ∈ 0.00 ± 0.15 m. Half of the sampled
goals lie on the table (``goal_z`` = 0.025 m, the cube's half side: the cube must be put down
and **released**), half in the air (``goal_z`` ∈ [0.10, 0.25] m: the cube must be **held**
there). A given context with ``goal_z`` ≤ 0.03 m is a table goal. Table goals must lie at
least :data:`MIN_DISTANCE` (5 cm) from the start in x–y (otherwise doing nothing succeeds).

Nothing but friction holds the cube: the finger pads (:mod:`mp_gym.envs._grasp`, condim 4)
squeeze it with the gripper servo (gripper action −1: ctrl 0, 800 N/m × 5 cm = 40 N per pad).

Randomised physics (:mod:`mp_gym.envs._randomise`, on by default): ``cube_mass`` ∈
[0.05, 0.30] kg (nominal 0.10: a wooden cube; 0.30 kg is about aluminium), ``cube_friction``
∈ [0.4, 1.0] (sliding μ of the cube on the table), ``pad_friction`` ∈ [0.7, 1.2] (the pads'
μ, which wins over the cube's at the pads), ``joint_noise`` ∈ [0, 0.003] rad (start
configuration noise, standard deviation, bounded to ±2σ).

Success (held for the last 0.5 s): the cube centre within 2 cm of the goal
(:data:`POS_TOL`; the option ``position_tolerance`` sets another radius, e.g. the 1 cm
precision setting of ``docs/envs.md``), and on table goals released (neither pad touches the
cube), on air goals held (both pads press on it). ``info`` also reports ``success_5cm`` and
``success_7cm`` (the same rule with 5 and 7 cm, held as long, as robosuite and Fetch report),
the cube's ``position_error``, ``slip_position`` / ``slip_angle`` (the cube's motion relative
to the TCP since the grasp closed; :class:`~mp_gym.envs._grasp.GraspMonitor`),
``grasp_closed`` and ``dropped`` (the pads lost the cube while the gripper was commanded
closed).

Gripper in the primitive: a **timed open/close event** (:mod:`mp_gym.envs._pick_planner`):
close at 1.3 s, open at 3.3 s on table goals, both stretched with θ's duration scale, see
:class:`~mp_gym._specs.panda_pick_place.PandaPickPlaceAdapter`.

Reward terms (dense): ``reach`` (0.2 · tolerance of the TCP–cube distance until the grasp
closes, then 0.2), ``lift`` (0.2 while the cube is held above the table), ``place``
(tolerance(error, (0, 2 cm), 0.3 m)), ``gripper_state`` (0.2 when released on a table goal
/ held on an air goal and within 5 cm), ``dropped`` (−1 after a drop); temporal_sparse: on the
last step ``place``, ``gripper_state`` and ``success`` (1 on success), plus the safety terms of
:mod:`mp_gym.envs._base` (the cube is an allowed contact of the arm).

Demonstrator: the waypoint sequence with gripper timing of :mod:`mp_gym.envs._pick_planner`
(open loop, 3.9 s); episodes last 4.4 s. Measured success over 100 seeded contexts (seeds
0..99, randomised physics): 100/100 within 2 cm (``DEMO_SUCCESS_RATE``).
"""

from __future__ import annotations

import math
from typing import Any, ClassVar

import mujoco
import numpy as np

from mp_gym._checks import check_positive
from mp_gym.envs import rewards
from mp_gym.envs._base import MPGymEnv
from mp_gym.envs._demo_tools import (
    canonical_quaternions,
    demo_actions,  # noqa: F401 (re-exported: the tests replay with it)
    demo_times,
    home_pose,
    record_demo_set,
    run_open_loop,
)
from mp_gym.envs._grasp import (
    GraspMonitor,
    grasping_panda_builder,
    pad_geom_ids,
)
from mp_gym.envs._pick_planner import (
    CUBE_HALF,
    gripper_schedule,
    is_table_goal,
    pick_place_poses,
)
from mp_gym.envs._randomise import PhysicsRanges
from mp_gym.envs._randomised_task import RandomisedTask
from mp_gym.envs._scene import Scene

__all__ = [
    "DEMO_SUCCESS_RATE",
    "PandaPickPlace",
    "demonstration",
    "make_demo_set",
    "run_demonstrator",
]

WORK_CENTRE = np.array([0.5, 0.0])
SPAN = 0.15
AIR_Z = (0.10, 0.25)
MIN_DISTANCE = 0.05
POS_TOL = 0.02
REPORT_TOLS = (0.05, 0.07)
CUBE_DENSITY_MASS = 0.10
DEMO_SUCCESS_RATE = 1.0
"""Demonstrator success rate over 100 seeded contexts (seeds 0..99, randomised physics):
100/100 at 2 cm (and at 5 and 7 cm), ``python -m mp_gym.envs.demonstrator_success``."""


class PandaPickPlace(RandomisedTask, MPGymEnv):
    """Pick a cube by friction and place it on the table or hold it in the air (module doc).

    Parameters
    ----------
    position_tolerance : float
        Success radius of the cube centre about the goal (m; default :data:`POS_TOL`, 2 cm,
        the issue's criterion); the dense ``place`` term and the episodic success objective
        use the same value. ``0.01`` is the precision setting of ``docs/envs.md`` (the learned
        imitation's error is 4-5 mm median, up to 1.7 cm: at 2 cm it succeeds everywhere).
    randomise, **kwargs
        Those of :class:`~mp_gym.envs._randomised_task.RandomisedTask`.
    """

    default_episode_duration: ClassVar[float] = 4.4
    context_low: ClassVar[np.ndarray] = np.array(
        [*(WORK_CENTRE - SPAN), -np.pi, *(WORK_CENTRE - SPAN), CUBE_HALF])
    context_high: ClassVar[np.ndarray] = np.array(
        [*(WORK_CENTRE + SPAN), np.pi, *(WORK_CENTRE + SPAN), AIR_Z[1]])
    context_names: ClassVar[tuple[str, ...]] = (
        "cube_x", "cube_y", "cube_yaw", "goal_x", "goal_y", "goal_z")
    workspace_low: ClassVar[tuple[float, float, float]] = (0.2, -0.4, 0.0)
    workspace_high: ClassVar[tuple[float, float, float]] = (0.8, 0.4, 0.6)
    physics_ranges = PhysicsRanges({
        "cube_mass": (0.05, 0.30, CUBE_DENSITY_MASS),
        "cube_friction": (0.4, 1.0, 0.7),
        "pad_friction": (0.7, 1.2, 1.0),
        "joint_noise": (0.0, 0.003, 0.0),
    })

    def __init__(self, *, position_tolerance: float = POS_TOL, randomise: bool = True,
                 **kwargs: Any) -> None:
        self.position_tolerance = check_positive(position_tolerance, "position_tolerance")
        self._clear_metrics()
        self._goal = (0.0, 0.0, 0.0)  # the context's goal and kind (set at reset)
        self._table = True
        super().__init__(randomise=randomise, **kwargs)
        self._init_kwargs.update(position_tolerance=self.position_tolerance)

    def _clear_metrics(self) -> None:
        self._err = 0.0
        self._closed = False
        self._touch = False
        self._dropped = False
        self._holds = [0, 0]
        self._slip = (0.0, 0.0)

    # ------------------------------------------------------------------ scene
    def _build_scene(self) -> Scene:
        builder = grasping_panda_builder()
        cube = builder.worldbody.add_body(name="cube", pos=[*WORK_CENTRE, CUBE_HALF])
        cube.add_freejoint(name="cube_free")
        cube.add_geom(name="cube_geom", type=mujoco.mjtGeom.mjGEOM_BOX, size=[CUBE_HALF] * 3,
                      mass=CUBE_DENSITY_MASS, friction=[0.7, 0.005, 1e-4], condim=4,
                      rgba=[0.85, 0.25, 0.2, 1.0])
        goal = builder.worldbody.add_body(name="goal", mocap=True, pos=[*WORK_CENTRE, 0.2])
        goal.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, size=[CUBE_HALF] * 3, contype=0,
                      conaffinity=0, rgba=[0.2, 0.8, 0.3, 0.3])
        scene = builder.compile()
        model = scene.model
        self._cube = model.body("cube").id
        self._cube_geom = model.geom("cube_geom").id
        self._cube_qadr = int(model.jnt_qposadr[model.joint("cube_free").id])
        self._marker = int(model.body("goal").mocapid[0])
        self._pads = np.array(pad_geom_ids(model, ""))
        self.monitor = GraspMonitor(model, "", "cube", wrench=False)
        self._state_buf = np.zeros(
            mujoco.mj_stateSize(model, mujoco.mjtState.mjSTATE_INTEGRATION))
        return scene

    def _apply_physics(self, params: dict[str, float]) -> None:
        m = self.model
        mass = params["cube_mass"]
        m.body_mass[self._cube] = mass
        m.body_inertia[self._cube] = mass * (2 * CUBE_HALF) ** 2 / 6.0  # solid cube
        m.geom_friction[self._cube_geom, 0] = params["cube_friction"]
        m.geom_friction[self._pads, 0] = params["pad_friction"]
        kind = mujoco.mjtState.mjSTATE_INTEGRATION  # mj_setConst uses the data as scratch
        mujoco.mj_getState(m, self.data, self._state_buf, kind)
        mujoco.mj_setConst(m, self.data)
        mujoco.mj_setState(m, self.data, self._state_buf, kind)

    # ------------------------------------------------------------------ hooks
    def _sample_context(self) -> np.ndarray:
        rng = self.np_random
        cube = rng.uniform(WORK_CENTRE - SPAN, WORK_CENTRE + SPAN)
        yaw = rng.uniform(-np.pi, np.pi)
        air = bool(rng.integers(2))
        while True:
            goal = rng.uniform(WORK_CENTRE - SPAN, WORK_CENTRE + SPAN)
            if air or np.linalg.norm(goal - cube) >= MIN_DISTANCE:
                break
        z = rng.uniform(*AIR_Z) if air else CUBE_HALF
        return np.array([*cube, yaw, *goal, z])

    @property
    def table_goal(self) -> bool:
        """Whether the current goal is on the table (release) or in the air (hold)."""
        return is_table_goal(self.context[5])

    def _reset_task(self) -> None:
        cx, cy, cyaw, gx, gy, gz = self.context
        if is_table_goal(gz) and np.hypot(gx - cx, gy - cy) < MIN_DISTANCE:
            raise ValueError(f"a table goal must be at least {MIN_DISTANCE} m from the cube "
                             f"start; got context {self.context}")
        arm = self.arms[0]
        physics = self._draw_physics(arm.n_joints)
        q = np.asarray(arm.home_qpos) + physics["joint_noise"] * self.start_noise
        self.data.qpos[arm.qpos_adr] = q
        self.data.ctrl[arm.actuator_ids] = q
        adr = self._cube_qadr
        self.data.qpos[adr : adr + 3] = (cx, cy, CUBE_HALF)
        self.data.qpos[adr + 3 : adr + 7] = (np.cos(cyaw / 2), 0.0, 0.0, np.sin(cyaw / 2))
        self.data.mocap_pos[self._marker] = (gx, gy, gz)
        self._goal = (float(gx), float(gy), float(gz))
        self._table = is_table_goal(gz)
        self.monitor.reset()
        self._clear_metrics()

    def cube_pose(self) -> np.ndarray:
        """Measured cube pose: position (3) and quaternion wxyz (4)."""
        return self.data.qpos[self._cube_qadr : self._cube_qadr + 7].copy()

    def _after_observe(self) -> None:
        _, _, closed, slip = self.monitor.update(self.model, self.data)
        self._closed = closed
        if closed:  # slip while held (after a release the hand moves away on purpose)
            self._slip = (max(self._slip[0], slip[0]), max(self._slip[1], slip[1]))
        normal = self.monitor.normal
        self._touch = normal[0] > 0.0 or normal[1] > 0.0
        squeezing = self.data.ctrl[self.arms[0].gripper_actuator_id] < 2 * CUBE_HALF
        if self.monitor.reference is not None and not closed and squeezing:
            self._dropped = True
        x, y, z = self.data.qpos[self._cube_qadr : self._cube_qadr + 3].tolist()
        gx, gy, gz = self._goal
        self._err = math.sqrt((x - gx) ** 2 + (y - gy) ** 2 + (z - gz) ** 2)
        ok = (not self._touch) if self._table else self._closed
        for k, tol in enumerate(REPORT_TOLS):
            self._holds[k] = self._holds[k] + 1 if (ok and self._err < tol) else 0

    def _gripper_ok(self) -> bool:
        return (not self._touch) if self._table else self._closed

    def _placed(self, tol: float) -> bool:
        return self._err < tol and self._gripper_ok()

    def _success(self) -> bool:
        return self._placed(self.position_tolerance)

    def _task_reward_terms(self) -> tuple[dict[str, float], dict[str, float]]:
        grasped = self.monitor.reference is not None
        cube = self.data.qpos[self._cube_qadr : self._cube_qadr + 3]
        reach = 1.0 if grasped else float(rewards.tolerance(
            float(np.linalg.norm(self._tcp[0, :3] - cube)), (0.0, 0.01), 0.3))
        lifted = self._closed and cube[2] > CUBE_HALF + 0.01
        place = float(rewards.tolerance(self._err, (0.0, self.position_tolerance), 0.3))
        state = 0.2 if (self._gripper_ok() and self._err < REPORT_TOLS[0]) else 0.0
        dense = {"reach": 0.2 * reach, "lift": 0.2 if lifted else 0.0, "place": place,
                 "gripper_state": state, "dropped": -1.0 if self._dropped else 0.0}
        terminal = {"place": place, "gripper_state": state,
                    "success": 1.0 if self._success() else 0.0}
        return dense, terminal

    def _allowed_contact_geoms(self) -> set[int]:
        return {self._cube_geom}

    def _task_obs(self) -> np.ndarray:
        """Cube pose: position (3) and quaternion wxyz (4)."""
        return self.data.qpos[self._cube_qadr : self._cube_qadr + 7].copy()

    def success_tolerances(self) -> dict[str, float]:
        """Terminal metric -> tolerance of this env's success criterion."""
        return {"position_error": self.position_tolerance}

    def _metrics(self) -> dict[str, Any]:
        need = self.hold_steps
        return {
            "position_error": self._err,
            "success_5cm": self._holds[0] >= need,
            "success_7cm": self._holds[1] >= need,
            "slip_position": self._slip[0],
            "slip_angle": self._slip[1],
            "grasp_closed": self._closed,
            "dropped": self._dropped,
            "table_goal": self.table_goal,
        }

    # ------------------------------------------------------------------ pickling
    def __getstate__(self) -> dict[str, Any]:
        state = super().__getstate__()
        state["pick"] = (self._err, self._closed, self._touch, self._dropped,
                         list(self._holds), self._slip, self.monitor.state())
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        super().__setstate__(state)
        (self._err, self._closed, self._touch, self._dropped, holds, self._slip,
         monitor) = state["pick"]
        self._holds = list(holds)
        self._goal = tuple(float(v) for v in self.context[3:6])
        self._table = is_table_goal(self.context[5])
        self.monitor.set_state(monitor)

    # ------------------------------------------------------------------ demonstrator helpers


HOME_AXIS_YAW = 0.0
"""World yaw of the fingers' closing axis at the home pose: the fingers sit at ±4 cm along
world x (tests/envs/test_pick_place.py checks it)."""


def demonstration(env: PandaPickPlace, context: np.ndarray | None = None,
                  duration: float | None = None, from_zero: bool = False
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The scripted demonstration of ``context`` (default the env's current one).

    Returns times (n,) of the control steps after reset (``dt``, ``2 dt``, …; with
    ``from_zero`` from 0, the start pose, to ``duration``), TCP poses (n, 7) (position,
    quaternion wxyz with canonical signs) and gripper actions (n,).
    """
    env = env.unwrapped
    context = env.context if context is None else np.asarray(context, dtype=float)
    times = demo_times(env, duration, from_zero)
    start_pos, start_quat = home_pose(env)
    poses = pick_place_poses(context, times, start_pos, start_quat, HOME_AXIS_YAW)
    poses[:, 3:] = canonical_quaternions(poses[:, 3:])
    return times, poses, gripper_schedule(context, times)


def run_demonstrator(env: PandaPickPlace, seed: int, options: dict | None = None, *,
                     context: np.ndarray | None = None
                     ) -> dict[str, Any]:
    """Reset with ``seed``, execute the demonstration and return the last step's info."""
    return run_open_loop(env, seed, options, context, demonstration)


def _noisy_demo(env: PandaPickPlace, context: np.ndarray, rng: np.random.Generator
                ) -> tuple[np.ndarray, np.ndarray]:
    """Poses and gripper of the demonstration with every waypoint moved by N(0, 2 mm)."""
    noisy = context.copy()
    noisy[[0, 1, 3, 4]] += 0.002 * rng.standard_normal(4)
    noisy[5] = max(noisy[5] + (0.0 if env.table_goal else 0.002 * rng.standard_normal()),
                   CUBE_HALF)
    _, poses, gripper = demonstration(env, noisy)
    return poses, gripper


def make_demo_set(n_contexts: int = 30, demos_per_context: int = 1, seed: int = 0
                  ) -> dict[str, np.ndarray]:
    """The recorded demonstration set ``assets/demos/panda_pick_place.npz`` (deterministic).

    Training contexts only (:mod:`mp_gym.envs.protocol`): the contexts of
    ``reset(seed=s)`` for the first ``n_contexts`` training seeds; each demo resets with its
    own training seed (randomised physics and start noise) and moves every waypoint by
    N(0, 2 mm) (seeded). Arrays: ``T`` (n,), ``Y`` (N, n, 7) commanded TCP poses, ``gripper``
    (N, n) gripper actions, ``Y_measured`` (N, n, 7) executed TCP poses, ``cube`` (N, n, 7)
    cube poses, ``contexts`` (N, 6), ``context_index`` (N,), ``seeds`` (N,), ``success`` (N,).
    """
    return record_demo_set(PandaPickPlace(), n_contexts, demos_per_context, seed, "cube",
                           _noisy_demo, PandaPickPlace.cube_pose)
