"""Kinematic feasibility of a single- or dual-arm TCP pose trajectory.

The trajectory is resampled to the physics rate (500 Hz; linear position, slerp orientation),
its twist is taken by finite differences, and the controller's kinematic reference
(:meth:`~mp_gym.envs._controller.CartesianController.track` with ``physics=False``) follows it
from a configuration that first converges to the initial pose. Per step the report gives:

- the IK residual (position in m, angle in rad) between FK(q_ref) and the desired pose: large
  values mean the pose is out of reach or the joint velocity limits were binding;
- the joint-limit margin (rad, the smallest distance of any joint to its nearer limit);
- the velocity-limit use (largest ``|q̇_j| / v_max,j``; 1 means saturated);
- the manipulability ``sqrt(det(J Jᵀ))`` (Yoshikawa 1985).

The default robots are the shipped Panda (single) or two Pandas at y = ±0.37 m (dual).
"""

from __future__ import annotations

from typing import NamedTuple

import mujoco
import numpy as np
import numpy.typing as npt

from mp_gym._checks import check_array, check_positive
from mp_gym.envs._controller import CartesianController
from mp_gym.envs._scene import DUAL_ARM_Y, RobotConfig, SceneBuilder, panda

__all__ = ["FeasibilityReport", "check_trajectory", "resample_poses"]

POSITION_RESIDUAL_LIMIT = 2e-3
ANGLE_RESIDUAL_LIMIT = 0.02


class FeasibilityReport(NamedTuple):
    """Per-step feasibility figures (n steps at the physics rate, narm arms)."""

    times: np.ndarray  # (n,)
    position_residual: np.ndarray  # (n, narm) m
    angle_residual: np.ndarray  # (n, narm) rad
    limit_margin: np.ndarray  # (n, narm) rad, min over joints
    velocity_use: np.ndarray  # (n, narm) max over joints of |qd| / vmax
    manipulability: np.ndarray  # (n, narm)
    q: np.ndarray  # (n, narm, nj) joint reference
    start_residual: np.ndarray  # (narm, 2) residual after converging to the first pose

    @property
    def feasible(self) -> bool:
        """Residuals below 2 mm / 0.02 rad, joints inside their ranges, speeds within limits."""
        return bool(
            self.position_residual.max() < POSITION_RESIDUAL_LIMIT
            and self.angle_residual.max() < ANGLE_RESIDUAL_LIMIT
            and self.limit_margin.min() > 0.0
            and self.velocity_use.max() < 1.0 - 1e-9
        )

    def summary(self) -> str:
        """A short text summary (one line per arm)."""
        lines = [f"{len(self.times)} steps, {self.times[-1]:.3f} s; feasible: {self.feasible}"]
        for a in range(self.position_residual.shape[1]):
            k_manip = int(np.argmin(self.manipulability[:, a]))
            lines.append(
                f"arm {a}: max IK residual {1e3 * self.position_residual[:, a].max():.3f} mm / "
                f"{np.degrees(self.angle_residual[:, a].max()):.3f} deg, "
                f"min joint-limit margin {self.limit_margin[:, a].min():.3f} rad, "
                f"max velocity-limit use {100 * self.velocity_use[:, a].max():.1f} %, "
                f"min manipulability {self.manipulability[k_manip, a]:.4f} "
                f"at t = {self.times[k_manip]:.3f} s"
            )
        return "\n".join(lines)


def _slerp(q0: np.ndarray, q1: np.ndarray, s: np.ndarray) -> np.ndarray:
    dot = np.sum(q0 * q1, axis=-1)
    q1 = np.where(dot[:, None] < 0, -q1, q1)
    dot = np.clip(np.abs(dot), -1.0, 1.0)
    theta = np.arccos(dot)
    small = theta < 1e-9
    sin = np.where(small, 1.0, np.sin(theta))
    w0 = np.where(small, 1.0 - s, np.sin((1 - s) * theta) / sin)
    w1 = np.where(small, s, np.sin(s * theta) / sin)
    out = w0[:, None] * q0 + w1[:, None] * q1
    return out / np.linalg.norm(out, axis=-1, keepdims=True)


def resample_poses(
    times: np.ndarray, poses: np.ndarray, dt: float
) -> tuple[np.ndarray, np.ndarray]:
    """Resample poses (n, narm, 7) given at ``times`` to a uniform grid of step ``dt``."""
    grid = np.arange(0.0, times[-1] - times[0] + 0.5 * dt, dt) + times[0]
    idx = np.clip(np.searchsorted(times, grid, side="right") - 1, 0, len(times) - 2)
    span = times[idx + 1] - times[idx]
    s = np.clip((grid - times[idx]) / span, 0.0, 1.0)
    out = np.zeros((len(grid), *poses.shape[1:]))
    for a in range(poses.shape[1]):
        p0, p1 = poses[idx, a, :3], poses[idx + 1, a, :3]
        out[:, a, :3] = p0 + s[:, None] * (p1 - p0)
        out[:, a, 3:] = _slerp(poses[idx, a, 3:], poses[idx + 1, a, 3:], s)
    return grid, out


def _twist(poses: np.ndarray, dt: float) -> np.ndarray:
    """Finite-difference twist (n, narm, 6): linear velocity and world angular velocity."""
    vel = np.zeros((*poses.shape[:2], 6))
    vel[:, :, :3] = np.gradient(poses[:, :, :3], dt, axis=0)
    for a in range(poses.shape[1]):
        q = poses[:, a, 3:]
        for k in range(len(q) - 1):
            d, inv = np.zeros(4), np.array([q[k, 0], -q[k, 1], -q[k, 2], -q[k, 3]])
            mujoco.mju_mulQuat(d, q[k + 1], inv)
            r = np.zeros(3)
            mujoco.mju_quat2Vel(r, d if d[0] >= 0 else -d, dt)
            vel[k, a, 3:] = r
        if len(q) > 1:
            vel[-1, a, 3:] = vel[-2, a, 3:]
    return vel


def check_trajectory(
    poses: npt.ArrayLike,
    times: npt.ArrayLike | None = None,
    *,
    dt: float | None = None,
    robots: list[RobotConfig] | None = None,
    settle_time: float = 3.0,
) -> FeasibilityReport:
    """Kinematic feasibility of a TCP pose trajectory for one or two arms.

    Parameters
    ----------
    poses : array-like, shape (n, 7), (n, 1, 7) or (n, 2, 7)
        Positions and unit quaternions (w, x, y, z) of each arm's TCP in the world frame.
    times : array-like, shape (n,), optional
        Strictly increasing sample times; default ``dt * arange(n)``.
    dt : float, optional
        Sample period when ``times`` is omitted (default the physics step, 0.002 s).
    robots : list of RobotConfig, optional
        One or two arms (default the shipped Panda, twice for a dual-arm trajectory).
    settle_time : float
        Kinematic time (s) given to the reference to converge to the first pose from home.
    """
    array = check_array(poses, "poses", ndim=None)
    if array.ndim == 2:
        array = array[:, None, :]
    if array.ndim != 3 or array.shape[2] != 7 or array.shape[1] not in (1, 2) or len(array) < 2:
        raise ValueError(
            "`poses` must have shape (n, 7), (n, 1, 7) or (n, 2, 7) with n >= 2 "
            f"(x, y, z, qw, qx, qy, qz per arm); got {np.shape(poses)}"
        )
    narm = array.shape[1]
    norms = np.linalg.norm(array[:, :, 3:], axis=-1)
    if np.any(norms < 1e-9):
        raise ValueError("`poses` contain a zero quaternion")
    array[:, :, 3:] /= norms[..., None]
    if times is None:
        step = 0.002 if dt is None else check_positive(dt, "dt")
        times = np.arange(len(array)) * step
    times = check_array(times, "times", (len(array),))
    if np.any(np.diff(times) <= 0):
        raise ValueError("`times` must be strictly increasing")
    robots = robots or [panda()] * narm
    if len(robots) != narm:
        raise ValueError(f"`robots` must hold {narm} arm(s); got {len(robots)}")
    builder = SceneBuilder()
    if narm == 1:
        builder.add_arm(robots[0])
    else:
        builder.add_arm(robots[0], prefix="left_", pos=(0.0, DUAL_ARM_Y, 0.0))
        builder.add_arm(robots[1], prefix="right_", pos=(0.0, -DUAL_ARM_Y, 0.0))
    scene = builder.compile()
    data = mujoco.MjData(scene.model)
    mujoco.mj_resetDataKeyframe(scene.model, data, scene.home_key)
    mujoco.mj_forward(scene.model, data)
    ctrl = CartesianController(scene.model, data, scene.arms)
    physics_dt = float(scene.model.opt.timestep)
    grid, samples = resample_poses(times, array, physics_dt)
    vel = _twist(samples, physics_dt)
    n_settle = max(1, round(check_positive(settle_time, "settle_time") / physics_dt))
    settle = ctrl.track(
        np.repeat(samples[:1, :, :3], n_settle, 0), np.repeat(samples[:1, :, 3:], n_settle, 0),
        physics=False,
    )
    plan = ctrl.track(samples[:, :, :3], samples[:, :, 3:], vel, physics=False)
    margin = np.zeros((len(grid), narm))
    use = np.zeros((len(grid), narm))
    manip = np.zeros((len(grid), narm))
    for a, arm in enumerate(scene.arms):
        n = arm.n_joints
        q = plan.q[:, a, :n]
        margin[:, a] = np.minimum(q - arm.joint_range[:, 0], arm.joint_range[:, 1] - q).min(axis=1)
        use[:, a] = (np.abs(plan.qd[:, a, :n]) / arm.velocity_limits).max(axis=1)
        for k in range(len(grid)):
            _, _, jac = ctrl.forward_kinematics(a, q[k])
            manip[k, a] = np.sqrt(max(np.linalg.det(jac @ jac.T), 0.0))
    return FeasibilityReport(
        times=grid - grid[0],
        position_residual=plan.residual[:, :, 0],
        angle_residual=plan.residual[:, :, 1],
        limit_margin=margin,
        velocity_use=use,
        manipulability=manip,
        q=plan.q,
        start_residual=settle.residual[-1],
    )
