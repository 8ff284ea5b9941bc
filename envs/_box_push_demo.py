"""The scripted state-feedback pusher of :class:`~mp_gym.envs.panda_box_push.PandaBoxPush`."""

from __future__ import annotations

from typing import Any

import numpy as np

from mp_gym.envs._box_push_scene import BOX_HALF, ROD_LENGTH, ROD_RADIUS, TIP_HEIGHT, wrap
from mp_gym.envs._demo_tools import mul_quat, world_rotvec
from mp_gym.envs._push_planner import dubins_path

__all__ = ["BoxPushDemonstrator"]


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

    def __init__(self, env: Any, speed: float = 0.3, gain: float = 0.05,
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
