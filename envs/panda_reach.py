"""PandaReach: move the TCP of one Panda to a goal pose and hold it there.

Context (4,): goal position ``(x, y, z)`` in the box x ∈ [0.40, 0.70], y ∈ [−0.20, 0.20],
z ∈ [0.15, 0.45] m (0.30 × 0.40 × 0.30 m, in front of the robot, above the table) and the goal
yaw ∈ [−π/4, π/4] about the world z axis, relative to the TCP orientation at home (pointing
down).

Success (at the end, held for the last 0.5 s): position error < 1 cm, rotation error
< 0.1 rad, TCP speed < 5 cm/s. Episodes last 3 s (150 steps at 50 Hz).

Reward terms: dense ``reach`` = tolerance(‖Δp‖, (0, 1 cm), margin 0.2 m) and ``orientation``
= 0.5 · tolerance(angle, (0, 0.1 rad), margin 1 rad); temporal_sparse: ``final_reach`` and
``final_orientation`` (10× the dense shapes) on the last step, and ``final_speed``
= −10 · max(0, speed − 5 cm/s); plus the common safety terms (see :mod:`mp_gym.envs._base`).

Task observation (7,): goal position and goal quaternion (wxyz).

Scripted demonstrator (:func:`demonstrate`): minimum-jerk position (Flash & Hogan 1985) and
slerp orientation with the same minimum-jerk phase from the home TCP pose to the goal in 1.8 s,
then holding. Measured success rate over 100 seeded contexts
(``python -m mp_gym.envs.demonstrator_success``): 100/100.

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
from mp_gym.envs._scene import RobotConfig, Scene, SceneBuilder, panda

__all__ = [
    "PandaReach",
    "demonstrate",
    "execute",
    "make_demo_set",
    "minimum_jerk",
    "poses_to_actions",
    "run_demonstrator",
]

MOVE_DURATION = 1.8


class PandaReach(MPGymEnv):
    """Reach a goal pose with one arm (see the module docstring for context, success, rewards).

    Parameters
    ----------
    position_tolerance, angle_tolerance, speed_tolerance : float
        Success thresholds (m, rad, m/s).
    robot : RobotConfig or None
        The arm; default the shipped Panda.
    **kwargs
        Options of :class:`~mp_gym.envs._base.MPGymEnv` (``reward_variant``, ``action_mode``,
        ``render_mode``, ...).
    """

    context_low = np.array([0.40, -0.20, 0.15, -math.pi / 4])
    context_high = np.array([0.70, 0.20, 0.45, math.pi / 4])
    context_names = ("goal_x", "goal_y", "goal_z", "goal_yaw")
    default_episode_duration = 3.0
    static_task_obs = True
    workspace_low = (0.15, -0.5, 0.05)
    workspace_high = (0.85, 0.5, 0.8)

    def __init__(
        self,
        *,
        position_tolerance: float = 0.01,
        angle_tolerance: float = 0.1,
        speed_tolerance: float = 0.05,
        robot: RobotConfig | None = None,
        **kwargs: Any,
    ) -> None:
        self.position_tolerance = check_positive(position_tolerance, "position_tolerance")
        self.angle_tolerance = check_positive(angle_tolerance, "angle_tolerance")
        self.speed_tolerance = check_positive(speed_tolerance, "speed_tolerance")
        self.robot = panda() if robot is None else robot
        self._goal = [0.0] * 7
        self._errors = (0.0, 0.0, 0.0)
        super().__init__(**kwargs)
        pos, quat = self.controller.target(0)  # FK of the home configuration
        self.home_tcp_pos, self.home_tcp_quat = pos, quat

    def _build_scene(self) -> Scene:
        builder = SceneBuilder()
        builder.add_arm(self.robot)
        goal = builder.worldbody.add_body(name="goal", mocap=True, pos=[0.55, 0.0, 0.3])
        goal.add_geom(
            type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[0.012, 0, 0], rgba=[0.1, 0.8, 0.1, 0.6],
            contype=0, conaffinity=0,
        )
        for axis, rgba in ((0, [1, 0, 0, 0.7]), (1, [0, 1, 0, 0.7]), (2, [0, 0, 1, 0.7])):
            end = [0.0, 0.0, 0.0]
            end[axis] = 0.06
            goal.add_geom(
                type=mujoco.mjtGeom.mjGEOM_CAPSULE, fromto=[0, 0, 0, *end], size=[0.004, 0, 0],
                rgba=rgba, contype=0, conaffinity=0,
            )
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

    def _reset_task(self) -> None:
        pos, quat = self.goal_pose()
        self.data.mocap_pos[0] = pos
        self.data.mocap_quat[0] = quat
        self._goal = [*pos.tolist(), *quat.tolist()]

    def _task_obs(self) -> np.ndarray:
        return np.array(self._goal)

    def _after_observe(self) -> None:
        tcp = self._tcp[0].tolist()
        g = self._goal
        d0, d1, d2 = tcp[0] - g[0], tcp[1] - g[1], tcp[2] - g[2]
        distance = math.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
        angle = rewards.quat_angle(tcp[3:7], g[3:7])
        speed = math.sqrt(tcp[7] * tcp[7] + tcp[8] * tcp[8] + tcp[9] * tcp[9])
        self._errors = (distance, angle, speed)

    def _batch_terms(self, record: EpisodeRecord) -> BatchTerms:
        """The per-step terms vectorised over an episode (same operations, same order)."""
        tcp, g = record.tcp[:, 0], self._goal
        d0, d1, d2 = tcp[:, 0] - g[0], tcp[:, 1] - g[1], tcp[:, 2] - g[2]
        distance = np.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
        angle = rewards.quat_angle(tcp[:, 3:7], np.array(g[3:7]))
        speed = np.sqrt(tcp[:, 7] * tcp[:, 7] + tcp[:, 8] * tcp[:, 8] + tcp[:, 9] * tcp[:, 9])
        success = ((distance < self.position_tolerance) & (angle < self.angle_tolerance)
                   & (speed < self.speed_tolerance))
        reach = rewards.tolerance(distance, (0.0, self.position_tolerance), 0.2)
        orient = 0.5 * rewards.tolerance(angle, (0.0, self.angle_tolerance), 1.0)
        terminal = {"final_reach": 10.0 * reach, "final_orientation": 10.0 * orient,
                    "final_speed": -10.0 * np.maximum(0.0, speed - self.speed_tolerance)}
        metrics = {"position_error": distance, "angle_error": angle, "tcp_speed": speed}
        return BatchTerms(success, {"reach": reach, "orientation": orient}, terminal, metrics)

    # ------------------------------------------------------------------ success and reward
    def _success(self) -> bool:
        distance, angle, speed = self._errors
        return (
            distance < self.position_tolerance
            and angle < self.angle_tolerance
            and speed < self.speed_tolerance
        )

    def _task_reward_terms(self) -> tuple[dict[str, float], dict[str, float]]:
        distance, angle, speed = self._errors
        reach = rewards.tolerance(distance, (0.0, self.position_tolerance), 0.2)
        orient = 0.5 * rewards.tolerance(angle, (0.0, self.angle_tolerance), 1.0)
        dense = {"reach": reach, "orientation": orient}
        terminal = {
            "final_reach": 10.0 * reach,
            "final_orientation": 10.0 * orient,
            "final_speed": -10.0 * max(0.0, speed - self.speed_tolerance),
        }
        return dense, terminal

    def _metrics(self) -> dict[str, float]:
        distance, angle, speed = self._errors
        return {"position_error": distance, "angle_error": angle, "tcp_speed": speed}


# ---------------------------------------------------------------------- demonstrator
def minimum_jerk(tau: np.ndarray) -> np.ndarray:
    """Minimum-jerk phase s(τ) = 10τ³ − 15τ⁴ + 6τ⁵ for τ clipped to [0, 1]."""
    tau = np.clip(tau, 0.0, 1.0)
    return tau**3 * (10.0 - 15.0 * tau + 6.0 * tau**2)


def _slerp(q0: np.ndarray, q1: np.ndarray, s: np.ndarray) -> np.ndarray:
    """Quaternion slerp (wxyz) along the shorter arc for phases ``s`` (n,) -> (n, 4)."""
    q1 = q1 if np.dot(q0, q1) >= 0 else -q1
    dot = min(float(np.dot(q0, q1)), 1.0)
    theta = math.acos(dot)
    if theta < 1e-9:
        return np.tile(q0, (len(s), 1))
    w0, w1 = np.sin((1 - s) * theta), np.sin(s * theta)
    out = (w0[:, None] * q0 + w1[:, None] * q1) / math.sin(theta)
    return out / np.linalg.norm(out, axis=1, keepdims=True)


def demonstrate(
    env: PandaReach,
    context: np.ndarray | None = None,
    *,
    duration: float = MOVE_DURATION,
    rng: np.random.Generator | None = None,
    noise: float = 0.0,
) -> tuple[np.ndarray, np.ndarray]:
    """Scripted demonstration for a context, sampled at the env's control rate.

    Returns times ``T`` (n,) from 0 to the episode end and poses ``Y`` (n, 7) (position, quat
    wxyz); ``Y[0]`` is the home TCP pose. With ``noise > 0`` and ``rng`` the move duration is
    scaled by 1 ± noise and a smooth lateral bump of about ``noise`` × 5 cm is added (several
    distinct demonstrations per context).
    """
    env = env.unwrapped
    goal_pos, goal_quat = env.goal_pose(context)
    n = env.episode_steps + 1
    times = np.arange(n) * env.dt
    bump = np.zeros(3)
    if noise > 0:
        rng = rng if rng is not None else np.random.default_rng(0)
        duration = duration * (1.0 + noise * rng.uniform(-1.0, 1.0))
        bump = noise * 0.05 * rng.standard_normal(3)
    s = minimum_jerk(times / duration)
    pos = env.home_tcp_pos + s[:, None] * (goal_pos - env.home_tcp_pos)
    pos += np.sin(np.pi * s)[:, None] ** 2 * bump
    quat = _slerp(env.home_tcp_quat, goal_quat, s)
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


def run_demonstrator(env: PandaReach, seed: int, *, noise: float = 0.0) -> dict[str, Any]:
    """Reset with ``seed``, execute the demonstration and return the last step's info."""
    env = env.unwrapped
    env.reset(seed=seed)
    rng = np.random.default_rng(seed) if noise > 0 else None
    _, poses = demonstrate(env, rng=rng, noise=noise)
    info, _ = execute(env, poses)
    return info


def make_demo_set(n_contexts: int = 10, demos_per_context: int = 3) -> dict[str, np.ndarray]:
    """The recorded demonstration set ``assets/demos/panda_reach.npz`` (deterministic).

    Arrays: ``T`` (n,), ``Y`` (N, n, 7) commanded poses, ``Y_measured`` (N, n, 7) executed TCP
    poses, ``contexts`` (N, 4), ``context_index`` (N,), ``success`` (N,), with
    N = n_contexts × demos_per_context; contexts are those of ``reset(seed=1000 + c)``; demo 0 of
    each context is noise-free, the others have noise 0.1 (duration ±10 %, bump ~5 mm).
    """
    env = PandaReach()
    keys = ("Y", "Y_measured", "contexts", "context_index", "success")
    arrays: dict[str, list] = {k: [] for k in keys}
    times = None
    for c in range(n_contexts):
        for k in range(demos_per_context):
            env.reset(seed=1000 + c)
            rng = np.random.default_rng(10_000 * c + k)
            times, poses = demonstrate(env, rng=rng, noise=0.0 if k == 0 else 0.1)
            info, measured = execute(env, poses)
            arrays["Y"].append(poses)
            arrays["Y_measured"].append(measured)
            arrays["contexts"].append(env.context.copy())
            arrays["context_index"].append(c)
            arrays["success"].append(bool(info["is_success"]))
    env.close()
    return {"T": times, **{k: np.array(v) for k, v in arrays.items()}}
