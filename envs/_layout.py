"""Action and observation layout of :class:`~mp_gym.envs._base.MPGymEnv` and its env kernel.

Kept apart from the base class (one concept: which entry of the action and observation vectors
means what, and the buffers the compiled env kernel writes into), and the renderer set-up.

Conventions (TASKS.md)
----------------------
Observation, per arm: joint positions (nj), joint velocities (nj), TCP position (3),
TCP quaternion wxyz (4; its sign puts it in the hemisphere of the home TCP orientation, so it
is continuous for every orientation within 180° of home), gripper opening (1, arms with a
gripper); then the task observation, then the context vector. ``observation_layout`` maps
names (``q``, ``qd``, ``tcp_pos``, ``tcp_quat``, ``gripper`` with the arm prefix, ``task``,
``context``) to slices.

Action, per arm: 6 pose entries then 1 gripper entry for arms with a gripper (−1 closed … +1
open, linear in the opening width).

- ``action_mode="delta"`` (default): ``(dx, dy, dz)`` in m and a world-frame rotation vector in
  rad applied to the previous *target* pose; the Box bounds are the per-step limits
  ``max_delta_pos`` / ``max_delta_rot`` (per component).
- ``action_mode="absolute"``: target position (within the task workspace) and orientation as a
  rotation vector (|r| ≤ π); the target moves at most ``max_delta_pos`` (m) and
  ``max_delta_rot`` (rad) per step towards it.

Out-of-bounds actions are clipped to the Box (``info["action_clipped"]`` is then True); target
positions are clipped to the workspace. NaN/inf or a wrong shape raise ``ValueError``. Within a
step the controller moves the target linearly (slerp) over ``frame_skip`` physics steps.
"""

from __future__ import annotations

import math
from typing import Any

import mujoco
import numpy as np
from gymnasium import spaces

from mp_gym.envs._env_kernel import EnvKernel

__all__ = ["IK_ANGLE_THRESHOLD", "IK_POSITION_THRESHOLD", "PENALTY_BAND", "VELOCITY_FRACTION",
           "arm_geom_mask", "make_renderer", "render_image", "setup_layout"]

PENALTY_BAND = 0.1
"""Joint-limit penalty band (rad) inside the joint ranges (the controller's own reference margin
is ``CartesianController.limit_margin``, a different quantity)."""
VELOCITY_FRACTION = 0.9
"""Joint speeds above this fraction of the limits are penalised."""
IK_POSITION_THRESHOLD = 0.005
"""``info["ik_unreachable"]`` when FK(q_ref) ends a control step farther than this (m) ..."""
IK_ANGLE_THRESHOLD = 0.05
"""... or than this angle (rad) from the target pose."""


def arm_geom_mask(model: mujoco.MjModel, arms: Any) -> np.ndarray:
    """uint8 mask (ngeom,): 1 for the geoms of the arms' body subtrees."""
    mask = np.zeros(model.ngeom, dtype=np.uint8)
    for arm in arms:
        root = arm.root_body_id
        for g in range(model.ngeom):
            body = model.geom_bodyid[g]
            while body not in (0, root):
                body = model.body_parentid[body]
            if body == root:
                mask[g] = 1
    return mask


def _action_box(env: Any) -> None:
    lows, highs = [], []
    env._pose_index, env._grip_index = [], []
    start = 0
    for arm in env.arms:
        if env.action_mode == "delta":
            low = [-env.max_delta_pos] * 3 + [-env.max_delta_rot] * 3
            high = [env.max_delta_pos] * 3 + [env.max_delta_rot] * 3
        else:
            low = [*env.workspace_low, -math.pi, -math.pi, -math.pi]
            high = [*env.workspace_high, math.pi, math.pi, math.pi]
        env._pose_index.append(slice(start, start + 6))
        start += 6
        if arm.gripper_actuator_id >= 0:
            low, high = [*low, -1.0], [*high, 1.0]
            env._grip_index.append((start, arm.gripper_actuator_id, arm.robot.gripper_open))
            start += 1
        lows += low
        highs += high
    env._act_low = np.array(lows)
    env._act_high = np.array(highs)
    env.action_space = spaces.Box(env._act_low, env._act_high, dtype=np.float64)


def _observation_layout(env: Any) -> None:
    layout, start = {}, 0
    for arm in env.arms:
        name = arm.prefix
        n = arm.n_joints
        for key, size in (("q", n), ("qd", n), ("tcp_pos", 3), ("tcp_quat", 4)):
            layout[f"{name}{key}"] = slice(start, start + size)
            start += size
        if arm.gripper_actuator_id >= 0:
            layout[f"{name}gripper"] = slice(start, start + 1)
            start += 1
    env._n_robot_obs = start
    task = env._task_obs()
    layout["task"] = env._task_slice = slice(start, start + task.size)
    start += task.size
    layout["context"] = env._context_slice = slice(start, start + len(env.context_low))
    start += len(env.context_low)
    env.observation_layout = layout
    env._obs = np.zeros(start)
    env._last_obs = np.zeros(start)
    env.observation_space = spaces.Box(-np.inf, np.inf, shape=(start,), dtype=np.float64)


def setup_layout(env: Any) -> None:
    """Action Box, observation layout, the env's buffers and its :class:`EnvKernel`."""
    env.context_low = np.asarray(env.context_low, dtype=float)
    env.context_high = np.asarray(env.context_high, dtype=float)
    _action_box(env)
    env._ws_lo = np.tile(np.array(env.workspace_low, dtype=float), (env.n_arms, 1))
    env._ws_hi = np.tile(np.array(env.workspace_high, dtype=float), (env.n_arms, 1))
    env._tcp = np.zeros((env.n_arms, 13))
    env._safety = np.zeros(4)  # joint-limit, velocity-limit, action-rate penalties; contacts
    env._clipped = np.zeros(len(env._act_low))
    env._prev_action = np.zeros(len(env._act_low))
    nsensor = env.model.nsensordata
    env._peaks = np.zeros(max(nsensor, 1))
    env.sensor_peaks = env._peaks[:nsensor]
    env._arm_geoms = arm_geom_mask(env.model, env.arms)
    env._allowed = np.zeros(env.model.ngeom, dtype=np.uint8)
    _observation_layout(env)
    grip_offsets = [-1] * env.n_arms
    grip_widths = [0.0] * env.n_arms
    k = 0
    for a, arm in enumerate(env.arms):
        if arm.gripper_actuator_id >= 0:
            grip_offsets[a], _, grip_widths[a] = env._grip_index[k]
            k += 1
    timestep = float(env.model.opt.timestep)
    env._kernel = EnvKernel(
        env.controller._kernel, env._act_low, env._act_high,
        [ix.start for ix in env._pose_index], grip_offsets, grip_widths, env._ws_lo, env._ws_hi,
        [arm.joint_range.tolist() for arm in env.arms], env.max_delta_pos, env.max_delta_rot,
        env.frame_skip, env.action_mode == "absolute", PENALTY_BAND, VELOCITY_FRACTION,
        IK_POSITION_THRESHOLD, IK_ANGLE_THRESHOLD, (env.frame_skip - 0.5) * timestep,
        env._clipped, env._prev_action, env._obs, env._tcp, env._safety, env._peaks,
        env._arm_geoms, env._allowed,
    )


def make_renderer(env: Any) -> mujoco.Renderer:
    """The offscreen renderer of ``env`` (``render_quality="fast"``: no antialiasing)."""
    if env.render_quality == "fast":
        env.model.vis.quality.offsamples = 0
    from mp_gym._gl import open_renderer  # one clear error without OpenGL

    renderer = open_renderer(env.model, env.height, env.width)
    if env.render_mode == "depth_array":
        renderer.enable_depth_rendering()
    return renderer


def render_image(env: Any, renderer: mujoco.Renderer) -> np.ndarray:
    """Image of ``env``'s current state from its camera (``fast``: no shadows, reflections)."""
    renderer.update_scene(env.data, camera=env.camera)
    if env.render_quality == "fast":
        renderer.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = False
        renderer.scene.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = False
    return renderer.render().copy()
