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
from mp_gym.envs._demo_tools import canonical_quaternions, mul_quat, world_rotvec
from mp_gym.envs._push_planner import dubins_path
from mp_gym.envs._randomise import PhysicsRanges, refresh_constants
from mp_gym.envs._randomised_task import RandomisedTask
from mp_gym.envs._scene import Scene, SceneBuilder, panda

__all__ = [
    "DEMO_SEEDS",
    "DEMO_SUCCESS_RATE",
    "BoxPushDemonstrator",
    "PandaBoxPush",
    "make_demo_set",
    "run_demonstrator",
    "yaw_error",
]

BOX_START = np.array([0.45, 0.0])
BOX_HALF, BOX_HEIGHT, BOX_MASS = 0.05, 0.05, 0.5
ROD_RADIUS, ROD_LENGTH = 0.01, 0.12
TIP_HEIGHT = 0.015  # rod tip above the table while pushing
POS_TOL, YAW_TOL, MIN_DISTANCE = 0.05, 0.25, 0.3
START_SHIFT, START_YAW = 0.05, np.pi / 6  # box start offset ranges (m, rad)
DEMO_SUCCESS_RATE = 0.98
"""Demonstrator success rate on the 100 held-out contexts of ``benchmarks/bench_success.py``
(evaluation seeds 10000…, randomised physics); 28/30 on the training seeds 0..29."""


def wrap(angle: float) -> float:
    """Angle wrapped to [−π, π)."""
    return float((angle + np.pi) % (2.0 * np.pi) - np.pi)


def yaw_error(yaw: float, target: float) -> float:
    """Yaw error (rad, in [0, π/4]) of the square box: modulo a quarter turn."""
    quarter = np.pi / 2
    return float(abs((yaw - target + quarter / 2) % quarter - quarter / 2))


def _yaw(quat: np.ndarray) -> float:
    w, x, y, z = quat
    return float(np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z)))


def add_closed_box(parent: mujoco.MjsBody, name: str = "box") -> mujoco.MjsBody:
    """Closed box (free body ``<name>``, geom ``<name>_geom``), 10 × 10 × 5 cm, 0.5 kg."""
    body = parent.add_body(name=name, pos=[*BOX_START, BOX_HEIGHT / 2])
    body.add_freejoint(name=f"{name}_free")
    body.add_geom(
        name=f"{name}_geom", type=mujoco.mjtGeom.mjGEOM_BOX,
        size=[BOX_HALF, BOX_HALF, BOX_HEIGHT / 2], mass=BOX_MASS, friction=[0.4, 0.005, 1e-4],
        priority=1, rgba=[0.85, 0.45, 0.2, 1.0],
    )
    return body


def add_rod(hand: mujoco.MjsBody, tcp_offset: float = 0.1034) -> None:
    """A rod along the hand's z axis ending ``ROD_LENGTH`` beyond the TCP (site ``rod_tip``)."""
    tip = tcp_offset + ROD_LENGTH
    hand.add_geom(
        name="rod", type=mujoco.mjtGeom.mjGEOM_CAPSULE,
        fromto=[0, 0, 0.06, 0, 0, tip - ROD_RADIUS],
        size=[ROD_RADIUS, 0, 0], mass=0.05, friction=[0.1, 0.005, 1e-4], priority=2,
        rgba=[0.7, 0.7, 0.75, 1.0],
    )
    hand.add_site(name="rod_tip", pos=[0, 0, tip], size=[0.005], group=4)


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
        return q[:2].copy(), _yaw(q[3:])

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


def _unit(angle: float) -> np.ndarray:
    return np.array([np.cos(angle), np.sin(angle)])


def _min_jerk(u: float) -> float:
    u = min(max(u, 0.0), 1.0)
    return u**3 * (10 - 15 * u + 6 * u * u)


class BoxPushDemonstrator:
    """Scripted state-feedback pusher of :class:`PandaBoxPush` (delta actions).

    Phases: ``approach`` (above a point 2 cm behind the pushed face, ``APPROACH`` s, then down
    to the pushing height, ``DESCENT`` s), ``push`` (steered push through the pre-goal to the
    target), ``done`` (the rod backs off 2 cm and holds). Call :meth:`reset` after
    ``env.reset`` and :meth:`act` before every step.

    Parameters
    ----------
    speed : float
        Push speed (m/s), reduced near the target.
    gain : float
        Rod offset along the face per rad of steering error (m/rad).
    """

    APPROACH, DESCENT = 0.45, 0.3
    LOOKAHEAD = 0.08

    def __init__(self, env: PandaBoxPush, speed: float = 0.3, gain: float = 0.05,
                 damping: float = 0.01, radius: float = 0.12, heading_gain: float = 1.0) -> None:
        self.env, self.speed, self.gain, self.damping = env, speed, gain, damping
        self.radius, self.heading_gain = radius, heading_gain

    def reset(self) -> None:
        env = self.env.unwrapped
        xy, yaw = env.box_pose()
        goal, target_yaw = env.context[:2].copy(), float(env.context[2])
        # the shortest Dubins path over the 4 pushed faces (start heading: the push direction
        # of the face) and the 4 final headings that give the target yaw modulo 90°
        best = None
        for j in range(4):
            start_heading = yaw + j * np.pi / 2 + np.pi
            for k in range(4):
                final = target_yaw + k * np.pi / 2
                path = dubins_path(xy, start_heading, goal, final, radius=self.radius)
                if best is None or path.arclength[-1] < best[0].arclength[-1]:
                    best = (path, j * np.pi / 2, final)
        self.path, self.face, final = best
        self.final_direction = _unit(final)
        self.phase, self.t, self.index = "approach", 0.0, 0
        pos, self.quat = env.target_pose(0)
        self.start = pos.copy()

    def _aim(self, xy: np.ndarray) -> tuple[np.ndarray, float]:
        """Pure-pursuit aim ``LOOKAHEAD`` beyond the box's nearest path point (the path is
        extended straight beyond the goal) and the remaining path length."""
        points, arc = self.path.points, self.path.arclength
        window = slice(self.index, min(self.index + 100, len(points)))
        self.index += int(np.argmin(np.linalg.norm(points[window] - xy, axis=1)))
        target = arc[self.index] + self.LOOKAHEAD
        remaining = float(arc[-1] - arc[self.index])
        if target <= arc[-1]:
            return points[int(np.searchsorted(arc, target))], remaining
        return points[-1] + (target - arc[-1]) * self.final_direction, remaining

    def _rod_point(self, xy: np.ndarray, yaw: float, offset: float, gap: float) -> np.ndarray:
        n = _unit(yaw + self.face)
        t = _unit(yaw + self.face + np.pi / 2)
        return xy + (BOX_HALF + ROD_RADIUS + gap) * n + offset * t

    def act(self) -> np.ndarray:
        env = self.env.unwrapped
        dt = env.dt
        self.t += dt
        xy, yaw = env.box_pose()
        z = TIP_HEIGHT + ROD_LENGTH
        if self.phase == "approach":
            behind = self._rod_point(xy, yaw, 0.0, 0.02)
            s = _min_jerk(self.t / self.APPROACH)
            tcp = self.start + s * (np.array([*behind, z + 0.06]) - self.start)
            tcp[2] -= 0.06 * _min_jerk((self.t - self.APPROACH) / self.DESCENT)
            if self.t >= self.APPROACH + self.DESCENT:
                self.phase = "push"
        else:
            goal = self.path.points[-1]
            to_goal = goal - xy
            aim, remaining = self._aim(xy)
            if self.phase == "push":
                ahead = float(np.dot(to_goal, self.final_direction))
                if remaining < 0.01 and (ahead < 0.004 or np.linalg.norm(to_goal) < 0.004):
                    self.phase = "done"
            if self.phase == "done":
                rod = self._rod_point(xy, yaw, 0.0, 0.02)
            else:
                sight = aim - xy
                push = -_unit(yaw + self.face)
                angle = np.arctan2(push[1], push[0])
                error = wrap(np.arctan2(sight[1], sight[0]) - angle) + self.heading_gain * wrap(
                    self.path.headings[self.index] - angle)
                rate = float(env.data.qvel[env._box_dofadr + 5])
                offset = float(np.clip(self.gain * error - self.damping * rate,
                                       -0.7 * BOX_HALF, 0.7 * BOX_HALF))
                speed = min(self.speed, 0.05 + 2.0 * remaining, 0.1 + 1.0 * self.t)
                rod = self._rod_point(xy, yaw, offset, -speed * dt)
            tcp = np.array([*rod, z])
        # the rod is symmetric: turn the hand with the base direction to stay far from the
        # wrist limits
        heading = np.arctan2(tcp[1], tcp[0])
        quat = mul_quat(np.array([np.cos(heading / 2), 0.0, 0.0, np.sin(heading / 2)]), self.quat)
        target, target_quat = env.target_pose(0)
        action = np.zeros(env.action_space.shape)
        action[:3] = np.clip(tcp - target, -env.max_delta_pos, env.max_delta_pos)
        action[3:6] = np.clip(world_rotvec(target_quat, quat), -env.max_delta_rot,
                              env.max_delta_rot)
        action[6] = -1.0  # gripper closed on the rod
        return action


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
