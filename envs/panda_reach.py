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
the dense shapes) on the last step, and ``final_speed`` = −10 · max(0, speed − 2 cm/s); plus
the common safety terms (see :mod:`mp_gym.envs._base`).

Task observation (7,): goal position and goal quaternion (wxyz).

Scripted demonstrator (:func:`demonstrate`, in :mod:`mp_gym.envs._reach_demo`): minimum-jerk
position (Flash & Hogan 1985) and slerp orientation with the same minimum-jerk phase from the
start TCP pose (home, or the perturbed start of the episode) to the goal in
:func:`move_duration` (peak speed 80 % of the limit, at least 0.8 s), then holding. Its success
rate is measured by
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
from mp_gym.envs import _reach_demo, rewards
from mp_gym.envs._base import MPGymEnv
from mp_gym.envs._episode import BatchTerms, EpisodeRecord
from mp_gym.envs._markers import add_goal_marker
from mp_gym.envs._randomise import PhysicsRanges, RandomisedPhysics
from mp_gym.envs._reach_demo import (  # noqa: F401  (re-exported: __all__)
    MIN_JERK_PEAK_SPEED,
    MIN_MOVE_DURATION,
    MOVE_DURATION,
    PLAN_SPEED_FRACTION,
    demonstrate,
    execute,
    make_demo_set,
    minimum_jerk,
    move_duration,
    poses_to_actions,
    run_demonstrator,
)
from mp_gym.envs._scene import RobotConfig, Scene, SceneBuilder, panda

__all__ = ["PandaReach", *_reach_demo.__all__]  # the demonstrator is re-exported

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
