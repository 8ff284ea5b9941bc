"""``PandaBoxPush``: one Panda pushes a closed box with a rod to a target pose on the table.

A closed box (10 × 10 × 5 cm, 0.5 kg nominal) starts at ``BOX_START + (dx, dy)`` with yaw
``dyaw``. A rod (radius 1 cm) is mounted in the hand, its tip ``ROD_LENGTH`` beyond the TCP
site; the arm pushes the box from the outside, as in fancy_gym's BoxPushing.
Context (6,): target ``(x, y, yaw)`` with x ∈ [0.3, 0.6], y ∈ [−0.45, 0.45], yaw ∈ [0, 2π), at
least 0.3 m from the box start, then the box start offset ``(dx, dy, dyaw)`` with dx, dy ∈
[−5, 5] cm and dyaw ∈ [−30°, 30°].

Success (held for 0.5 s at the end of the 4 s episode): box centre within 5 cm of the target and
its yaw within 0.25 rad of the target yaw modulo 90° (the box is a plain square: a quarter turn
gives the same box; fancy_gym's criterion is 5 cm / 0.5 rad on a marked box, so the position
tolerance is the same and the angle tolerance half).

Randomised physics (:mod:`mp_gym.envs._randomise`, on by default; ``randomise=False`` or
``reset(options={"physics": ...})`` to fix): ``box_mass_scale`` ∈ [0.7, 1.4] (mass and inertia),
``box_friction`` ∈ [0.3, 0.5] (sliding μ of the box on the table), ``joint_noise`` ∈
[0, 0.01] rad (standard deviation of the start-configuration noise, bounded to ±2σ).

Demonstrator (:class:`BoxPushDemonstrator`, state feedback on the measured box pose): the
shortest Dubins path (turn radius 12 cm; :mod:`mp_gym.envs._push_planner`) over the four pushed
faces (start heading: the face's push direction) and the four final headings that give the
target yaw modulo 90°; the rod goes 2 cm behind the pushed face and down, then pushes: it slides
along the face by an offset proportional to the steering error (line of sight to an aim point
8 cm ahead on the path plus the path's heading error, damped by the box's yaw rate), since a
push off the face centre turns the box. Measured success rate: ``DEMO_SUCCESS_RATE``
(98 % on 100 held-out contexts with randomised physics).
"""

from __future__ import annotations

from typing import Any, ClassVar

import mujoco
import numpy as np

from mp_gym.envs import rewards
from mp_gym.envs._base import MPGymEnv
from mp_gym.envs._box_push_demo import BoxPushDemonstrator
from mp_gym.envs._box_push_scene import (
    BOX_HALF,
    BOX_HEIGHT,
    BOX_START,
    DEMO_SUCCESS_RATE,
    MIN_DISTANCE,
    POS_TOL,
    ROD_RADIUS,
    START_SHIFT,
    START_YAW,
    YAW_TOL,
    add_closed_box,
    add_rod,
    box_yaw,
    wrap,
    yaw_error,
)
from mp_gym.envs._demo_tools import canonical_quaternions
from mp_gym.envs._randomise import PhysicsRanges, refresh_constants
from mp_gym.envs._randomised_task import RandomisedTask
from mp_gym.envs._scene import Scene, SceneBuilder, panda

__all__ = [
    "BOX_HALF",
    "BOX_HEIGHT",
    "BOX_START",
    "DEMO_SEEDS",
    "DEMO_SUCCESS_RATE",
    "MIN_DISTANCE",
    "BoxPushDemonstrator",
    "PandaBoxPush",
    "make_demo_set",
    "run_demonstrator",
    "wrap",
    "yaw_error",
]


class PandaBoxPush(RandomisedTask, MPGymEnv):
    """One Panda pushes a closed box to a target pose with a rod (see the module docstring).

    Parameters: those of :class:`~mp_gym.envs._randomised_task.RandomisedTask`.
    """

    default_episode_duration: ClassVar[float] = 4.0
    context_low: ClassVar[np.ndarray] = np.array(
        [0.3, -0.45, 0.0, -START_SHIFT, -START_SHIFT, -START_YAW])
    context_high: ClassVar[np.ndarray] = np.array(
        [0.6, 0.45, 2 * np.pi, START_SHIFT, START_SHIFT, START_YAW])
    context_names: ClassVar[tuple[str, ...]] = (
        "target_x", "target_y", "target_yaw", "start_dx", "start_dy", "start_dyaw")
    physics_ranges = PhysicsRanges({
        "box_mass_scale": (0.7, 1.4, 1.0),
        "box_friction": (0.3, 0.5, 0.4),
        "joint_noise": (0.0, 0.01, 0.0),
    })

    def __init__(self, *, randomise: bool = True, **kwargs: Any) -> None:
        super().__init__(randomise=randomise, **kwargs)
        b = self._box
        self._box_mass0 = float(self.model.body_mass[b])
        self._box_inertia0 = self.model.body_inertia[b].copy()
        self._box_geoms = np.flatnonzero(
            (self.model.geom_bodyid == b) & (self.model.geom_contype > 0))

    def _build_scene(self) -> Scene:
        builder = SceneBuilder()
        # Elliptic friction cones: the default pyramidal cone is anisotropic (a sliding box
        # settles at 45° to the world axes whatever the push direction).
        builder.spec.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
        builder.add_arm(panda())
        add_rod(builder.spec.body("hand"))
        add_closed_box(builder.worldbody)
        target = builder.worldbody.add_body(name="target", mocap=True, pos=[*BOX_START, 0.0])
        target.add_geom(
            type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.06, 0.06, 0.002], pos=[0, 0, 0.002],
            contype=0, conaffinity=0, rgba=[0.2, 0.85, 0.3, 0.6],
        )
        target.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.005, 0.02, 0.003],
                        pos=[0.065, 0, 0.003], contype=0, conaffinity=0, rgba=[0.1, 0.5, 0.1, 0.8])
        builder.add_camera("task", pos=(1.65, -1.15, 1.55), lookat=(0.33, 0.0, 0.22), fovy=42)
        scene = builder.compile()
        model = scene.model
        self._box = model.body("box").id
        self._box_qadr = int(model.jnt_qposadr[model.joint("box_free").id])
        self._box_dofadr = int(model.jnt_dofadr[model.joint("box_free").id])
        self._marker = int(model.body("target").mocapid[0])
        self._tip = model.site("rod_tip").id
        self._err = (0.0, 0.0)
        return scene

    def _sample_context(self) -> np.ndarray:
        rng = self.np_random
        start = rng.uniform(self.context_low[3:], self.context_high[3:])
        while True:
            xy = rng.uniform(self.context_low[:2], self.context_high[:2])
            if np.linalg.norm(xy - BOX_START - start[:2]) >= MIN_DISTANCE:
                return np.array([*xy, rng.uniform(0.0, 2 * np.pi), *start])

    def _apply_physics(self, params: dict[str, float]) -> None:
        b = self._box
        self.model.body_mass[b] = self._box_mass0 * params["box_mass_scale"]
        self.model.body_inertia[b] = self._box_inertia0 * params["box_mass_scale"]
        self.model.geom_friction[self._box_geoms, 0] = params["box_friction"]
        refresh_constants(self.model, self.data)

    def _reset_task(self) -> None:
        x, y, yaw, dx, dy, dyaw = self.context
        start = BOX_START + np.array([dx, dy])
        if np.hypot(x - start[0], y - start[1]) < MIN_DISTANCE:
            raise ValueError(
                f"the target must be at least {MIN_DISTANCE} m from the box start; got "
                f"{np.hypot(x - start[0], y - start[1]):.3f} m")
        physics = self._draw_physics(self.arms[0].n_joints)
        arm = self.arms[0]
        q = np.asarray(arm.home_qpos) + physics["joint_noise"] * self.start_noise
        self.data.qpos[arm.qpos_adr] = q
        self.data.ctrl[arm.actuator_ids] = q
        adr = self._box_qadr
        self.data.qpos[adr : adr + 3] = (*start, BOX_HEIGHT / 2)
        self.data.qpos[adr + 3 : adr + 7] = (np.cos(dyaw / 2), 0.0, 0.0, np.sin(dyaw / 2))
        self.data.mocap_pos[self._marker] = (x, y, 0.0)
        self.data.mocap_quat[self._marker] = (np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2))
        self.data.ctrl[self.arms[0].gripper_actuator_id] = 0.0  # fingers close on the rod

    def box_pose(self) -> tuple[np.ndarray, float]:
        """Measured box centre (x, y) and yaw."""
        q = self.data.qpos[self._box_qadr : self._box_qadr + 7]
        return q[:2].copy(), box_yaw(q[3:])

    def _errors(self) -> tuple[float, float]:
        """Box position error (m) and yaw error (rad, in [0, π]) after the last step."""
        return self._err

    def _after_observe(self) -> None:
        xy, yaw = self.box_pose()
        self._err = (
            float(np.linalg.norm(xy - self.context[:2])),
            yaw_error(yaw, self.context[2]),
        )

    def success_tolerances(self) -> dict[str, float]:
        """Terminal metric -> tolerance of this env's success criterion."""
        return {"position_error": POS_TOL, "angle_error": YAW_TOL}

    def _success(self) -> bool:
        pos_err, yaw_err = self._err
        return pos_err < POS_TOL and yaw_err < YAW_TOL

    def _task_reward_terms(self) -> tuple[dict[str, float], dict[str, float]]:
        pos_err, yaw_err = self._err
        xy, _ = self.box_pose()
        rod_gap = float(np.linalg.norm(self.data.site_xpos[self._tip, :2] - xy))
        reach = BOX_HALF * np.sqrt(2.0) + ROD_RADIUS
        position = float(rewards.tolerance(pos_err, (0.0, POS_TOL), 0.3))
        rotation = float(rewards.tolerance(yaw_err, (0.0, YAW_TOL), np.pi / 4))
        dense = {"position": position, "rotation": rotation,
                 "rod_near_box": 0.1 * float(rewards.tolerance(rod_gap, (0.0, reach), 0.2))}
        terminal = {"position": position, "rotation": rotation,
                    "success": 1.0 if self._success() else 0.0}
        return dense, terminal

    def _allowed_contact_geoms(self) -> set[int]:
        return {g for g in range(self.model.ngeom) if self.model.geom_bodyid[g] == self._box}

    def _task_obs(self) -> np.ndarray:
        """Box pose: position (3) and quaternion wxyz (4)."""
        return self.data.qpos[self._box_qadr : self._box_qadr + 7].copy()

    def _metrics(self) -> dict[str, float]:
        pos_err, yaw_err = self._err
        return {"position_error": pos_err, "angle_error": yaw_err}


def run_demonstrator(env: PandaBoxPush, seed: int,
                     context: np.ndarray | None = None) -> dict[str, Any]:
    """Reset with ``seed`` (and ``context`` if given), run :class:`BoxPushDemonstrator` and
    return the last step's info."""
    env = env.unwrapped
    env.reset(seed=seed, options=None if context is None else {"context": context})
    demo = BoxPushDemonstrator(env)
    demo.reset()
    info: dict[str, Any] = {}
    for _ in range(env.episode_steps):
        _, _, _, truncated, info = env.step(demo.act())
        if truncated:
            break
    return info


DEMO_SEEDS = (1, 2, 3, 4, 5)
"""Training seeds (:mod:`mp_gym.envs.protocol`) of the contexts of the recorded demo set (seed 0
is one of the demonstrator's failures: a recorded demonstration must succeed)."""


def make_demo_set(demos_per_context: int = 3, seed: int = 0) -> dict[str, np.ndarray]:
    """The recorded demonstration set ``assets/demos/panda_box_push.npz`` (deterministic).

    Training seeds only: the contexts of ``reset(seed=s)`` for s in :data:`DEMO_SEEDS`; each
    demo resets at its context with its own training seed (100 + its index: randomised
    physics) and pushes at 0.3 m/s × (1 + N(0, 0.05)) (seeded). Arrays: ``T`` (n,), ``Y``
    (N, n, 7) commanded TCP poses (position, quaternion wxyz; the rod tip is ``ROD_LENGTH``
    below the TCP), ``Y_measured`` (N, n, 7) executed TCP poses, ``box`` (N, n, 7) box poses,
    ``contexts`` (N, 6), ``context_index`` (N,), ``seeds`` (N,), ``success`` (N,).
    """
    from mp_gym.envs.protocol import train_seeds

    rng = np.random.default_rng(seed)
    env = PandaBoxPush()
    keys = ("Y", "Y_measured", "box", "contexts", "context_index", "seeds", "success")
    arrays: dict[str, list] = {k: [] for k in keys}
    episode_seeds = iter(train_seeds(len(DEMO_SEEDS) * demos_per_context, start=100))
    for index, reset_seed in enumerate(DEMO_SEEDS):
        env.reset(seed=reset_seed)
        context = env.context.copy()
        for _ in range(demos_per_context):
            episode_seed = next(episode_seeds)
            env.reset(seed=episode_seed, options={"context": context})
            demo = BoxPushDemonstrator(env, speed=0.3 * (1.0 + 0.05 * rng.standard_normal()))
            demo.reset()
            cmd, tcp, box = [], [], []
            for _ in range(env.episode_steps):
                _, _, _, _, info = env.step(demo.act())
                cmd.append(np.concatenate(env.target_pose(0)))
                tcp.append(env.tcp_state(0)[:7])
                box.append(env._task_obs())
            cmd, tcp, box = np.array(cmd), np.array(tcp), np.array(box)
            cmd[:, 3:] = canonical_quaternions(cmd[:, 3:])
            tcp[:, 3:] = canonical_quaternions(tcp[:, 3:], cmd[:, 3:])
            box[:, 3:] = canonical_quaternions(box[:, 3:])
            for key, value in (("Y", cmd), ("Y_measured", tcp), ("box", box)):
                arrays[key].append(value)
            arrays["contexts"].append(context)
            arrays["context_index"].append(index)
            arrays["seeds"].append(episode_seed)
            arrays["success"].append(bool(info["is_success"]))
    env.close()
    times = env.dt * np.arange(1, env.episode_steps + 1)
    return {"T": times, **{k: np.array(v) for k, v in arrays.items()}}
