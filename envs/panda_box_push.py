"""``PandaBoxPush``: one Panda with a rod drags an open box to a target pose on the table.

An open-top box (inner 0.10 × 0.10 m, walls 5 cm high, 0.5 kg nominal) starts at
``BOX_START + (dx, dy)`` with yaw ``dyaw``. A rod (radius 1 cm) is mounted in the hand; its tip is
``ROD_LENGTH`` beyond the TCP site.
Context (6,): target ``(x, y, yaw)`` with x ∈ [0.3, 0.6], y ∈ [−0.45, 0.45], yaw ∈ [0, 2π), at
least 0.3 m from the box start, then the box start offset ``(dx, dy, dyaw)`` with dx, dy ∈
[−5, 5] cm and dyaw ∈ [−30°, 30°].

Randomised physics (:mod:`mp_gym.envs._randomise`, on by default; ``randomise=False`` or
``reset(options={"physics": ...})`` to fix): ``box_mass_scale`` ∈ [0.7, 1.4] (mass and inertia),
``box_friction`` ∈ [0.3, 0.5] (sliding μ of the box on the table), ``joint_noise`` ∈
[0, 0.01] rad (standard deviation of the start-configuration noise, bounded to ±2σ).

Not yet as fancy_gym's BoxPushing (issue #11, open): the box is open and dragged by a rod
inside it, and an episode simulates 14 s (fancy_gym: a closed box pushed from the outside in
2 s). Success (fancy_gym's BoxPushing criterion, held for 0.5 s at the end): box
centre within 5 cm and yaw within 0.5 rad of the target. The scene uses elliptic friction cones
(the pyramidal default is anisotropic and biased the dragged box towards 45° yaw).

Demonstrator (:class:`BoxPushDemonstrator`, a scripted state-feedback policy): lower the rod into
an inner corner, drag the box by that corner along a Dubins path (a box pulled by an inner
corner turns like a trailer, so the drag rotates it against the corner) to a pre-goal where it
has the target yaw, move the rod through the box to the corner whose diagonal points at the
target, and pull straight in; pure pursuit on the measured box pose turns the paths into rod
positions (:mod:`mp_gym.envs._push_planner`); if the result is off, replan (at most 3 drags).
Measured success rate: 100 % on 100 seeded contexts (seeds 0..99; 98 needed one drag, 2 two;
finished after 7.2 s median, 12.3 s at most), ``DEMO_SUCCESS_RATE``.
"""

from __future__ import annotations

from typing import Any, ClassVar

import mujoco
import numpy as np

from mp_gym.envs import rewards
from mp_gym.envs._base import MPGymEnv
from mp_gym.envs._demo_tools import canonical_quaternions, mul_quat, world_rotvec
from mp_gym.envs._push_planner import corner_heading, plan_drag, pursuit_rod_target, wrap
from mp_gym.envs._randomise import PhysicsRanges, RandomisedPhysics, refresh_constants
from mp_gym.envs._scene import Scene, SceneBuilder, panda

__all__ = [
    "DEMO_SEEDS",
    "DEMO_SUCCESS_RATE",
    "BoxPushDemonstrator",
    "PandaBoxPush",
    "make_demo_set",
    "run_demonstrator",
]

BOX_START = np.array([0.45, 0.0])
INNER_HALF, WALL, WALL_HEIGHT, FLOOR = 0.05, 0.01, 0.05, 0.01
ROD_RADIUS, ROD_LENGTH = 0.01, 0.12
HITCH = (INNER_HALF - ROD_RADIUS) * np.sqrt(2.0)  # box centre to rod axis in a corner
TIP_HEIGHT = FLOOR + 0.006  # rod tip above the table while dragging
POS_TOL, YAW_TOL, MIN_DISTANCE = 0.05, 0.5, 0.3
START_SHIFT, START_YAW = 0.05, np.pi / 6  # box start offset ranges (m, rad)
TURN_RADIUS = 0.12  # Dubins radius of the planned box path (m)
TRAILER_LENGTH = 0.15  # measured: a corner-dragged box turns like a trailer of this length (m)
DEMO_SUCCESS_RATE = 1.0
"""Demonstrator success rate measured over 100 seeded contexts (seeds 0..99)."""


def _yaw(quat: np.ndarray) -> float:
    w, x, y, z = quat
    return float(np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z)))


def add_open_box(parent: mujoco.MjsBody, name: str = "box") -> mujoco.MjsBody:
    """Open-top box (free body ``<name>``): a floor and four walls with inner corners."""
    body = parent.add_body(name=name, pos=[*BOX_START, 0.0])
    body.add_freejoint(name=f"{name}_free")
    out = INNER_HALF + WALL
    common = {
        "type": mujoco.mjtGeom.mjGEOM_BOX, "friction": [0.4, 0.005, 1e-4], "priority": 1,
        "rgba": [0.85, 0.45, 0.2, 1.0],
    }
    body.add_geom(name=f"{name}_floor", size=[out, out, FLOOR / 2], pos=[0, 0, FLOOR / 2],
                  mass=0.2, **common)
    walls = (
        (WALL / 2, out, out - WALL / 2, 0.0), (WALL / 2, out, -out + WALL / 2, 0.0),
        (INNER_HALF, WALL / 2, 0.0, out - WALL / 2), (INNER_HALF, WALL / 2, 0.0, -out + WALL / 2),
    )
    for k, (sx, sy, px, py) in enumerate(walls):
        body.add_geom(name=f"{name}_wall{k}", size=[sx, sy, WALL_HEIGHT / 2],
                      pos=[px, py, WALL_HEIGHT / 2 + 0.001], mass=0.075, **common)
    # marker on the +x wall so that the yaw is visible
    body.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.003, 0.02, 0.01],
                  pos=[out + 0.003, 0, WALL_HEIGHT / 2], contype=0, conaffinity=0,
                  rgba=[0.1, 0.1, 0.1, 1], mass=0.001)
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


class PandaBoxPush(RandomisedPhysics, MPGymEnv):
    """One Panda drags an open box to a target pose with a rod (see the module docstring).

    Parameters
    ----------
    randomise : bool
        Draw the physics parameters at every reset (default); ``False`` uses the nominal ones.
    **kwargs
        Passed to :class:`~mp_gym.envs._base.MPGymEnv`.
    """

    default_episode_duration: ClassVar[float] = 14.0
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
        self._init_physics(randomise)
        super().__init__(**kwargs)
        self._init_kwargs.update(randomise=self.randomise)
        b = self._box
        self._box_mass0 = float(self.model.body_mass[b])
        self._box_inertia0 = self.model.body_inertia[b].copy()
        self._box_geoms = np.flatnonzero(
            (self.model.geom_bodyid == b) & (self.model.geom_contype > 0))

    def _build_scene(self) -> Scene:
        builder = SceneBuilder()
        # Elliptic friction cones: the default pyramidal cone is anisotropic and made the
        # dragged box settle at 45° to the world axes whatever the pull direction.
        builder.spec.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
        builder.add_arm(panda())
        add_rod(builder.spec.body("hand"))
        add_open_box(builder.worldbody)
        target = builder.worldbody.add_body(name="target", mocap=True, pos=[*BOX_START, 0.0])
        target.add_geom(
            type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.06, 0.06, 0.002], pos=[0, 0, 0.002],
            contype=0, conaffinity=0, rgba=[0.2, 0.8, 0.3, 0.4],
        )
        target.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.005, 0.02, 0.003],
                        pos=[0.065, 0, 0.003], contype=0, conaffinity=0, rgba=[0.1, 0.5, 0.1, 0.8])
        scene = builder.compile()
        model = scene.model
        self._box = model.body("box").id
        self._box_qadr = int(model.jnt_qposadr[model.joint("box_free").id])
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
        start = BOX_START + (dx, dy)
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
        self.data.qpos[adr : adr + 3] = (*start, 0.0)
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
            float(abs(wrap(yaw - self.context[2]))),
        )

    def _success(self) -> bool:
        pos_err, yaw_err = self._err
        return pos_err < POS_TOL and yaw_err < YAW_TOL

    def _task_reward_terms(self) -> tuple[dict[str, float], dict[str, float]]:
        pos_err, yaw_err = self._err
        xy, _ = self.box_pose()
        rod_gap = float(np.linalg.norm(self.data.site_xpos[self._tip, :2] - xy))
        position = float(rewards.tolerance(pos_err, (0.0, POS_TOL), 0.3))
        rotation = float(rewards.tolerance(yaw_err, (0.0, YAW_TOL), np.pi))
        dense = {"position": position, "rotation": rotation,
                 "rod_in_box": 0.1 * float(rewards.tolerance(rod_gap, (0.0, HITCH + 0.01), 0.2))}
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

    def __getstate__(self) -> dict[str, Any]:
        state = super().__getstate__()
        state["physics"] = self._physics_state()
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        super().__setstate__(state)
        self._restore_physics(state["physics"])
        mujoco.mj_forward(self.model, self.data)


def _unit(angle: float) -> np.ndarray:
    return np.array([np.cos(angle), np.sin(angle)])


class BoxPushDemonstrator:
    """Scripted state-feedback policy of :class:`PandaBoxPush` (delta actions).

    Phases: ``approach`` (above the first corner, then down into the box), ``drag`` (pure
    pursuit of the planned path with the first corner), ``switch`` (the rod crosses the box
    interior through its centre to the final corner), ``pull`` (straight final pull into the
    target), ``done`` (hold). Call :meth:`reset` after ``env.reset`` and :meth:`act` before
    every step.
    """

    def __init__(self, env: PandaBoxPush, speed: float = 0.2, max_attempts: int = 3) -> None:
        self.env, self.speed, self.max_attempts = env, speed, max_attempts

    def reset(self) -> None:
        env = self.env.unwrapped
        xy, yaw = env.box_pose()
        self.plan = plan_drag(
            xy, yaw, env.context[:2], env.context[2], radius=TURN_RADIUS, hitch=HITCH
        )
        self.phase, self.index, self.t, self.t_phase = "approach", 0, 0.0, 0.0
        self.attempts = 1
        self.switch = (self.plan.corner, self.plan.final_corner, "pull")
        pos, self.quat = env.target_pose(0)
        self.rod = pos[:2].copy()
        self.start = pos.copy()

    def _next(self, phase: str) -> None:
        self.phase, self.index, self.t_phase = phase, 0, 0.0

    def _pursue(self, path, corner: int, xy: np.ndarray, yaw: float) -> None:
        dt = self.env.unwrapped.dt
        speed = min(self.speed, 0.03 + 0.1 * self.t_phase)
        self.rod, self.index, remaining = pursuit_rod_target(
            path, self.index, xy, corner_heading(yaw, corner), HITCH, self.rod, speed * dt,
            trailer_length=TRAILER_LENGTH,
        )
        if remaining < 0.003 and self.index > len(path.points) - 60:
            if self.phase == "drag":
                self.switch = (self.plan.corner, self.plan.final_corner, "pull")
                self._next("switch")
                return
            env = self.env.unwrapped
            pos_err, yaw_err = env._errors()
            if self.attempts >= self.max_attempts or (pos_err < 0.02 and yaw_err < 0.2):
                self._next("done")
                return
            # replan from the measured pose; the rod crosses to the new first corner
            self.attempts += 1
            previous = self.plan.final_corner
            self.plan = plan_drag(
                xy, yaw, env.context[:2], env.context[2], radius=TURN_RADIUS, hitch=HITCH
            )
            self.switch = (previous, self.plan.corner, "drag")
            self._next("switch")

    def act(self) -> np.ndarray:
        env = self.env.unwrapped
        dt = env.dt
        self.t += dt
        self.t_phase += dt
        xy, yaw = env.box_pose()
        plan = self.plan
        z = TIP_HEIGHT + ROD_LENGTH
        if self.phase == "approach":  # above the corner (2 s), then down into the box (0.5 s)
            corner = xy + (HITCH - 0.004) * _unit(corner_heading(yaw, plan.corner))
            s = np.clip(self.t_phase / 2.0, 0, 1)
            s = s**3 * (10 - 15 * s + 6 * s * s)
            tcp = self.start + s * (np.array([*corner, z + 0.08]) - self.start)
            tcp[2] -= 0.08 * np.clip((self.t_phase - 2.0) / 0.5, 0.0, 1.0)
            self.rod = tcp[:2].copy()
            if self.t_phase >= 2.5:
                self._next("drag")
        else:
            if self.phase == "drag":
                self._pursue(plan.path, plan.corner, xy, yaw)
            elif self.phase == "switch":  # corner -> centre -> corner, in the box frame
                first, second, after = self.switch
                dist = 2 * (HITCH - 0.006)
                s = 1.0 if first == second else min(1.0, 0.15 * self.t_phase / dist)
                a = corner_heading(yaw, first if s < 0.5 else second)
                self.rod = xy + (HITCH - 0.006) * abs(1.0 - 2.0 * s) * _unit(a)
                if s >= 1.0:
                    self._next(after)
            elif self.phase == "pull":
                self._pursue(plan.final_path, plan.final_corner, xy, yaw)
            tcp = np.array([*self.rod, z])
        # the rod is symmetric: turn the hand with the base direction to stay far from the
        # wrist limits (reachable annulus 0.3-0.8 m at this height, measured by IK)
        heading = np.arctan2(tcp[1], tcp[0])
        quat = mul_quat(np.array([np.cos(heading / 2), 0.0, 0.0, np.sin(heading / 2)]), self.quat)
        target, target_quat = env.target_pose(0)
        action = np.zeros(env.action_space.shape)
        action[:3] = tcp - target
        action[3:6] = world_rotvec(target_quat, quat)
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


DEMO_SEEDS = (0, 1, 2, 3, 4)
"""Training seeds (:mod:`mp_gym.envs.protocol`) of the contexts of the recorded demo set."""


def make_demo_set(demos_per_context: int = 3, seed: int = 0) -> dict[str, np.ndarray]:
    """The recorded demonstration set ``assets/demos/panda_box_push.npz`` (deterministic).

    Training seeds only: the contexts of ``reset(seed=s)`` for s in :data:`DEMO_SEEDS`; each
    demo resets at its context with its own training seed (100 + its index: randomised
    physics) and drags at 0.2 m/s × (1 + N(0, 0.05)) (seeded). Arrays: ``T`` (n,), ``Y``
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
            demo = BoxPushDemonstrator(env, speed=0.2 * (1.0 + 0.05 * rng.standard_normal()))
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
