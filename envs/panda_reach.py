"""PandaReach: move the TCP of one Panda to a goal pose and hold it there.

Context (4,): goal position ``(x, y, z)`` in the box x ∈ [0.40, 0.70], y ∈ [−0.20, 0.20],
z ∈ [0.15, 0.45] m (0.30 × 0.40 × 0.30 m, in front of the robot, above the table) and the goal
yaw ∈ [−π/4, π/4] about the world z axis, relative to the TCP orientation at home (pointing
down).

Success (at the end, held for the last 0.5 s): position error < 5 mm, rotation error
< 0.05 rad, TCP speed < 2 cm/s (tightened from 1 cm / 0.1 rad / 5 cm/s, which left 10–25×
slack), and the measured TCP speed never above the speed limit of 1.0 m/s during the whole
episode (a collaborative-robot speed limit, checked at every control step). Episodes last
2.0 s (100 steps at 50 Hz): the goal must be held from 1.5 s on (the cycle time).

Why the speed limit and the cycle time: a reach to a goal drawn from a box is solved by the
imitation alone (its final error was 0.09 of the tolerance on every held-out context), so the
benchmark could not fail. With a speed limit *and* a cycle time the move duration must fit
the distance: the demonstrator plans it per context (:func:`move_duration`, peak speed 80 % of
the limit, Fitts-like), while the contextual imitation keeps the duration of its one reference
demonstration (the box centre, 0.22 m from home), so it is too fast for the far goals and
breaks the limit there (measured: see ``docs/envs.md``); one duration scale (θ) must trade the
limit on the farthest goal against the cycle time.

Randomised physics (:mod:`mp_gym.envs._randomise`, on by default; ``randomise=False`` or
``reset(options={"physics": ...})`` to fix): ``joint_noise`` ∈ [0, 0.02] rad, the standard
deviation of a normal perturbation (bounded to ±2σ) of every joint of the start configuration
around home (a TCP offset of up to a few cm). There is no object, so nothing else varies.

Reward terms: dense ``reach`` = tolerance(‖Δp‖, (0, 5 mm), margin 0.2 m), ``orientation``
= 0.5 · tolerance(angle, (0, 0.05 rad), margin 1 rad) and ``overspeed`` = −10 · max(0,
speed − limit) at every step; temporal_sparse: ``final_reach`` and ``final_orientation`` (10×
the dense shapes) on the last step, and ``final_speed`` = −10 · max(0, speed − 2 cm/s); plus the common safety terms (see :mod:`mp_gym.envs._base`).

Task observation (7,): goal position and goal quaternion (wxyz).

Scripted demonstrator (:func:`demonstrate`): minimum-jerk position (Flash & Hogan 1985) and
slerp orientation with the same minimum-jerk phase from the start TCP pose (home, or the
perturbed start of the episode) to the goal in :func:`move_duration` (peak speed 80 % of the
limit, at least 0.8 s), then holding. Its success rate is measured by
``benchmarks/bench_success.py`` on the held-out contexts (randomised start noise).

Any arm plugs in with ``robot=robot_from_mjcf(...)`` (bring-your-own-robot); it must reach the
context box.
"""

from __future__ import annotations

import math
from typing import Any

import mujoco
import numpy as np

from mp_gym._checks import check_positive
from mp_gym.envs import rewards
from mp_gym.envs._base import MPGymEnv
from mp_gym.envs._episode import BatchTerms, EpisodeRecord
from mp_gym.envs._markers import add_goal_marker
from mp_gym.envs._randomise import PhysicsRanges, RandomisedPhysics
from mp_gym.envs._scene import RobotConfig, Scene, SceneBuilder, panda
from mp_gym.policies._rotations import quaternion_slerp

__all__ = [
    "PandaReach",
    "demonstrate",
    "execute",
    "make_demo_set",
    "minimum_jerk",
    "move_duration",
    "poses_to_actions",
    "run_demonstrator",
]

MOVE_DURATION = 1.5
"""The demonstrator's move duration before the speed limit (s); kept for callers that pass
``duration=`` explicitly."""
MIN_MOVE_DURATION = 0.8
"""Shortest planned move (s)."""
PLAN_SPEED_FRACTION = 0.8
"""The demonstrator plans its peak TCP speed at this fraction of the speed limit."""
MIN_JERK_PEAK_SPEED = 1.875
"""Peak of ds/dτ of the minimum-jerk phase (at τ = 1/2): peak speed = 1.875 · distance / T."""


class PandaReach(RandomisedPhysics, MPGymEnv):
    """Reach a goal pose with one arm (see the module docstring for context, success, rewards).

    Parameters
    ----------
    position_tolerance, angle_tolerance, speed_tolerance : float
        Success thresholds (m, rad, m/s) at the end.
    speed_limit : float
        Highest TCP speed (m/s) allowed at any control step of the episode.
    robot : RobotConfig or None
        The arm; default the shipped Panda.
    randomise : bool
        Draw the physics parameters (start noise) at every reset (default).
    **kwargs
        Options of :class:`~mp_gym.envs._base.MPGymEnv` (``reward_variant``, ``action_mode``,
        ``render_mode``, ...).
    """

    context_low = np.array([0.40, -0.20, 0.15, -math.pi / 4])
    context_high = np.array([0.70, 0.20, 0.45, math.pi / 4])
    context_names = ("goal_x", "goal_y", "goal_z", "goal_yaw")
    default_episode_duration = 2.0
    physics_ranges = PhysicsRanges({"joint_noise": (0.0, 0.02, 0.0)})
    static_task_obs = True
    workspace_low = (0.15, -0.5, 0.05)
    workspace_high = (0.85, 0.5, 0.8)

    def __init__(
        self,
        *,
        position_tolerance: float = 0.005,
        angle_tolerance: float = 0.05,
        speed_tolerance: float = 0.02,
        speed_limit: float = 1.0,
        robot: RobotConfig | None = None,
        randomise: bool = True,
        **kwargs: Any,
    ) -> None:
        self._init_physics(randomise)
        self.position_tolerance = check_positive(position_tolerance, "position_tolerance")
        self.angle_tolerance = check_positive(angle_tolerance, "angle_tolerance")
        self.speed_tolerance = check_positive(speed_tolerance, "speed_tolerance")
        self.speed_limit = check_positive(speed_limit, "speed_limit")
        self._peak_speed = 0.0
        self.robot = panda() if robot is None else robot
        self._goal = [0.0] * 7
        self._errors = (0.0, 0.0, 0.0)
        super().__init__(**kwargs)
        pos, quat = self.controller.target(0)  # FK of the home configuration
        self.home_tcp_pos, self.home_tcp_quat = pos, quat
        self._init_kwargs.update(randomise=self.randomise)

    def _build_scene(self) -> Scene:
        builder = SceneBuilder()
        builder.add_arm(self.robot)
        goal = builder.worldbody.add_body(name="goal", mocap=True, pos=[0.55, 0.0, 0.3])
        add_goal_marker(goal, pin_sign=1.0)  # the goal's z axis points down (TCP at home)
        builder.add_camera("task", pos=(1.7, -1.15, 1.05), lookat=(0.36, 0.0, 0.4), fovy=34)
        return builder.compile()

    # ------------------------------------------------------------------ context and goal
    def _sample_context(self) -> np.ndarray:
        return self.np_random.uniform(self.context_low, self.context_high)

    def goal_pose(self, context: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Goal position and quaternion (wxyz) of a context (default: the current one)."""
        c = self.context if context is None else np.asarray(context, dtype=float)
        yaw = np.array([math.cos(c[3] / 2), 0.0, 0.0, math.sin(c[3] / 2)])
        quat = np.zeros(4)
        mujoco.mju_mulQuat(quat, yaw, self.home_tcp_quat)
        return c[:3].copy(), quat

    def _apply_physics(self, params: dict[str, float]) -> None:
        arm = self.arms[0]
        q = np.asarray(arm.home_qpos) + params["joint_noise"] * self.start_noise
        lo, hi = arm.joint_range[:, 0] + 0.05, arm.joint_range[:, 1] - 0.05
        q = np.clip(q, lo, hi)
        self.data.qpos[arm.qpos_adr] = q
        self.data.ctrl[arm.actuator_ids] = q

    def _reset_task(self) -> None:
        self._draw_physics(self.arms[0].n_joints)
        pos, quat = self.goal_pose()
        self.data.mocap_pos[0] = pos
        self.data.mocap_quat[0] = quat
        self._goal = [*pos.tolist(), *quat.tolist()]
        self._peak_speed = 0.0

    def _task_obs(self) -> np.ndarray:
        return np.array(self._goal)

    def _after_observe(self) -> None:
        tcp = self._tcp[0].tolist()
        g = self._goal
        d0, d1, d2 = tcp[0] - g[0], tcp[1] - g[1], tcp[2] - g[2]
        distance = math.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
        angle = rewards.quat_angle(tcp[3:7], g[3:7])
        speed = math.sqrt(tcp[7] * tcp[7] + tcp[8] * tcp[8] + tcp[9] * tcp[9])
        self._peak_speed = max(self._peak_speed, speed)
        self._errors = (distance, angle, speed)

    def _batch_terms(self, record: EpisodeRecord) -> BatchTerms:
        """The per-step terms vectorised over an episode (same operations, same order)."""
        tcp, g = record.tcp[:, 0], self._goal
        d0, d1, d2 = tcp[:, 0] - g[0], tcp[:, 1] - g[1], tcp[:, 2] - g[2]
        distance = np.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
        angle = rewards.quat_angle(tcp[:, 3:7], np.array(g[3:7]))
        speed = np.sqrt(tcp[:, 7] * tcp[:, 7] + tcp[:, 8] * tcp[:, 8] + tcp[:, 9] * tcp[:, 9])
        peak = np.maximum(np.maximum.accumulate(speed), self._peak_speed)
        self._peak_speed = float(peak[-1])
        success = ((distance < self.position_tolerance) & (angle < self.angle_tolerance)
                   & (speed < self.speed_tolerance) & (peak <= self.speed_limit))
        reach = rewards.tolerance(distance, (0.0, self.position_tolerance), 0.2)
        orient = 0.5 * rewards.tolerance(angle, (0.0, self.angle_tolerance), 1.0)
        over = -10.0 * np.maximum(0.0, speed - self.speed_limit)
        terminal = {"final_reach": 10.0 * reach, "final_orientation": 10.0 * orient,
                    "final_speed": -10.0 * np.maximum(0.0, speed - self.speed_tolerance)}
        metrics = {"position_error": distance, "angle_error": angle, "tcp_speed": speed,
                   "peak_tcp_speed": peak}
        return BatchTerms(success, {"reach": reach, "orientation": orient, "overspeed": over},
                          terminal, metrics)

    # ------------------------------------------------------------------ success and reward
    def success_tolerances(self) -> dict[str, float]:
        """Terminal metric -> tolerance of this env's success criterion."""
        return {"position_error": self.position_tolerance, "angle_error": self.angle_tolerance,
                "tcp_speed": self.speed_tolerance, "peak_tcp_speed": self.speed_limit}

    def _success(self) -> bool:
        distance, angle, speed = self._errors
        return (
            distance < self.position_tolerance
            and angle < self.angle_tolerance
            and speed < self.speed_tolerance
            and self._peak_speed <= self.speed_limit
        )

    def _task_reward_terms(self) -> tuple[dict[str, float], dict[str, float]]:
        distance, angle, speed = self._errors
        reach = rewards.tolerance(distance, (0.0, self.position_tolerance), 0.2)
        orient = 0.5 * rewards.tolerance(angle, (0.0, self.angle_tolerance), 1.0)
        dense = {"reach": reach, "orientation": orient,
                 "overspeed": -10.0 * max(0.0, speed - self.speed_limit)}
        terminal = {
            "final_reach": 10.0 * reach,
            "final_orientation": 10.0 * orient,
            "final_speed": -10.0 * max(0.0, speed - self.speed_tolerance),
        }
        return dense, terminal

    def _metrics(self) -> dict[str, float]:
        distance, angle, speed = self._errors
        return {"position_error": distance, "angle_error": angle, "tcp_speed": speed,
                "peak_tcp_speed": self._peak_speed}

    def __getstate__(self) -> dict[str, Any]:
        state = super().__getstate__()
        state["physics"] = self._physics_state()
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        physics = state["physics"]
        super().__setstate__(state)
        self.physics, self.start_noise = dict(physics[0]), np.array(physics[1])


# ---------------------------------------------------------------------- demonstrator
def minimum_jerk(tau: np.ndarray) -> np.ndarray:
    """Minimum-jerk phase s(τ) = 10τ³ − 15τ⁴ + 6τ⁵ for τ clipped to [0, 1] (Flash & Hogan
    1985; :func:`mp_gym.policies._rotations.minimum_jerk`)."""
    from mp_gym.policies._rotations import minimum_jerk as polynomial

    return polynomial(tau)[0]


def move_duration(env: PandaReach, start: np.ndarray, goal: np.ndarray) -> float:
    """The demonstrator's move duration (s) from ``start`` to ``goal`` (3,) positions.

    A minimum-jerk move of distance d in T peaks at 1.875 d / T (Flash & Hogan 1985); T is
    chosen so that the peak is :data:`PLAN_SPEED_FRACTION` of ``env.speed_limit``, and at
    least :data:`MIN_MOVE_DURATION` (a Fitts-like law: farther goals take longer).
    """
    distance = float(np.linalg.norm(np.asarray(goal, dtype=float) - np.asarray(start)))
    peak = PLAN_SPEED_FRACTION * env.unwrapped.speed_limit
    return max(MIN_MOVE_DURATION, MIN_JERK_PEAK_SPEED * distance / peak)


def demonstrate(
    env: PandaReach,
    context: np.ndarray | None = None,
    *,
    duration: float | None = None,
    rng: np.random.Generator | None = None,
    noise: float = 0.0,
    start: tuple[np.ndarray, np.ndarray] | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Scripted demonstration for a context, sampled at the env's control rate.

    Returns times ``T`` (n,) from 0 to the episode end and poses ``Y`` (n, 7) (position, quat
    wxyz); ``Y[0]`` is ``start`` (position, quaternion), default the home TCP pose (pass
    ``env.target_pose(0)`` after a reset with start noise). The move lasts ``duration``
    (default :func:`move_duration` of the start and goal). With ``noise > 0`` and ``rng`` the
    move duration is
    scaled by 1 ± noise and a smooth lateral bump of about ``noise`` × 5 cm is added (several
    distinct demonstrations per context).
    """
    env = env.unwrapped
    goal_pos, goal_quat = env.goal_pose(context)
    n = env.episode_steps + 1
    times = np.arange(n) * env.dt
    bump = np.zeros(3)
    p0, q0 = (env.home_tcp_pos, env.home_tcp_quat) if start is None else start
    if duration is None:
        duration = move_duration(env, p0, goal_pos)
    if noise > 0:
        rng = rng if rng is not None else np.random.default_rng(0)
        duration = duration * (1.0 + noise * rng.uniform(-1.0, 1.0))
        bump = noise * 0.05 * rng.standard_normal(3)
    s = minimum_jerk(times / duration)
    pos = p0 + s[:, None] * (goal_pos - p0)
    pos += np.sin(np.pi * s)[:, None] ** 2 * bump
    quat = quaternion_slerp(q0, goal_quat, s)  # along the shorter arc
    return times, np.hstack([pos, quat])


def poses_to_actions(env: PandaReach, poses: np.ndarray) -> np.ndarray:
    """Env actions that make the controller target follow ``poses`` (n, 7) from ``poses[0]``.

    Delta mode: position differences and world-frame rotation vectors between consecutive poses;
    absolute mode: the poses themselves as (position, rotation vector). Gripper stays open.
    """
    env = env.unwrapped
    n = len(poses) - 1
    actions = np.zeros((n, env.action_space.shape[0]))
    if env.arms[0].gripper_actuator_id >= 0:
        actions[:, 6] = 1.0
    for i in range(n):
        q_prev, q_next = poses[i, 3:], poses[i + 1, 3:]
        if env.action_mode == "delta":
            actions[i, :3] = poses[i + 1, :3] - poses[i, :3]
            actions[i, 3:6] = _rotvec_between(q_next, q_prev)
        else:
            actions[i, :3] = poses[i + 1, :3]
            actions[i, 3:6] = _rotvec_between(q_next, np.array([1.0, 0.0, 0.0, 0.0]))
    return actions


def _rotvec_between(q1: np.ndarray, q0: np.ndarray) -> np.ndarray:
    """Rotation vector r with exp(r) q0 = q1 (world frame)."""
    inv = np.array([q0[0], -q0[1], -q0[2], -q0[3]])
    d = np.zeros(4)
    mujoco.mju_mulQuat(d, q1, inv)
    if d[0] < 0:
        d = -d
    r = np.zeros(3)
    mujoco.mju_quat2Vel(r, d, 1.0)
    return r


def execute(env: PandaReach, poses: np.ndarray) -> tuple[dict[str, Any], np.ndarray]:
    """Step the (already reset) env through ``poses``; return the last info and measured poses."""
    env = env.unwrapped
    measured = [env.tcp_state(0)[:7]]
    info: dict[str, Any] = {}
    for action in poses_to_actions(env, poses):
        _, _, terminated, truncated, info = env.step(action)
        measured.append(env.tcp_state(0)[:7])
        if terminated or truncated:
            break
    return info, np.array(measured)


def run_demonstrator(env: PandaReach, seed: int, *, noise: float = 0.0,
                     context: np.ndarray | None = None) -> dict[str, Any]:
    """Reset with ``seed`` (and ``context`` if given), execute the demonstration, return the
    last step's info."""
    env = env.unwrapped
    env.reset(seed=seed, options=None if context is None else {"context": context})
    rng = np.random.default_rng(seed) if noise > 0 else None
    _, poses = demonstrate(env, rng=rng, noise=noise, start=env.target_pose(0))
    info, _ = execute(env, poses)
    return info


def make_demo_set(n_contexts: int = 10, demos_per_context: int = 3) -> dict[str, np.ndarray]:
    """The recorded demonstration set ``assets/demos/panda_reach.npz`` (deterministic).

    Arrays: ``T`` (n,), ``Y`` (N, n, 7) commanded poses, ``Y_measured`` (N, n, 7) executed TCP
    poses, ``contexts`` (N, 4), ``context_index`` (N,), ``seeds`` (N,), ``success`` (N,), with
    N = n_contexts × demos_per_context; training seeds only (:mod:`mp_gym.envs.protocol`): the
    contexts are those of ``reset(seed=c)`` for c < n_contexts, and every demo resets with its
    own training seed (randomised start noise) at its context; demo 0 of each context is
    noise-free, the others have noise 0.1 (duration ±10 %, bump ~5 mm).
    """
    from mp_gym.envs._demo_tools import canonical_quaternions
    from mp_gym.envs.protocol import train_seeds

    env = PandaReach()
    keys = ("Y", "Y_measured", "contexts", "context_index", "seeds", "success")
    arrays: dict[str, list] = {k: [] for k in keys}
    times = None
    seeds = iter(train_seeds(n_contexts * (demos_per_context + 1)))
    for c in range(n_contexts):
        env.reset(seed=next(seeds))
        context = env.context.copy()
        for k in range(demos_per_context):
            episode_seed = next(seeds)
            env.reset(seed=episode_seed, options={"context": context})
            rng = np.random.default_rng(10_000 * c + k)
            times, poses = demonstrate(env, rng=rng, noise=0.0 if k == 0 else 0.1,
                                       start=env.target_pose(0))
            info, measured = execute(env, poses)
            poses = poses.copy()  # the sign convention of every shipped set
            poses[:, 3:] = canonical_quaternions(poses[:, 3:])
            arrays["Y"].append(poses)
            arrays["Y_measured"].append(measured)
            arrays["contexts"].append(context)
            arrays["context_index"].append(c)
            arrays["seeds"].append(episode_seed)
            arrays["success"].append(bool(info["is_success"]))
    env.close()
    return {"T": times, **{k: np.array(v) for k, v in arrays.items()}}
