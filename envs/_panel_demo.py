"""The panel's motion and the scripted demonstrator of ``DualPandaPanelRotate``.

Constants of the motion (panel start pose, grasp yaw, lift, phase durations, the training and
test widths) and the demonstrator: hold still for ``CLOSE_TIME`` while the grippers close, lift
by ``LIFT`` with a minimum-jerk profile over ``LIFT_TIME``, then rotate the panel frame about
its normal with a minimum-jerk angle over ``ROTATION_TIME``; both grasp poses are constant in
the panel frame (:func:`grasp_pose_trajectory`). The task itself is
:mod:`mp_gym.envs.dual_panda_panel_rotate` (which re-exports these names).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from mp_gym.envs._demo_tools import append_demo, canonical_quaternions, mat_to_quat, world_rotvec
from mp_gym.envs._panel import panel_grasp_frames
from mp_gym.policies._rotations import minimum_jerk

if TYPE_CHECKING:
    from mp_gym.envs._base import MPGymEnv
    from mp_gym.envs.dual_panda_panel_rotate import DualPandaPanelRotate

__all__ = [
    "CLOSE_TIME",
    "GRASP_YAW",
    "LIFT",
    "LIFT_TIME",
    "MOVE_TIME",
    "PANEL_CENTRE",
    "PANEL_ROT0",
    "ROTATION_TIME",
    "TEST_WIDTHS",
    "TRAIN_WIDTHS",
    "demo_actions",
    "demonstration",
    "grasp_pose_trajectory",
    "make_demo_set",
    "panel_pose0",
    "run_demonstrator",
]

TRAIN_WIDTHS = (0.30, 0.40, 0.50)
TEST_WIDTHS = (0.35, 0.45)
PANEL_CENTRE = np.array([0.42, 0.0, 0.2])
GRASP_YAW = -np.pi / 4  # hand yaw in the panel frame: joint 7 starts near the middle of its range
LIFT = 0.03
CLOSE_TIME = 0.3
LIFT_TIME = 0.5
ROTATION_TIME = 2.5
MOVE_TIME = CLOSE_TIME + LIFT_TIME + ROTATION_TIME

PANEL_ROT0 = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
"""Panel frame at rest: x along world +y (left arm side), normal up."""


def panel_pose0() -> np.ndarray:
    """The panel frame at rest (4, 4) in the world."""
    pose = np.eye(4)
    pose[:3, :3] = PANEL_ROT0
    pose[:3, 3] = PANEL_CENTRE
    return pose


def grasp_pose_trajectory(context: np.ndarray, times: np.ndarray,
                          close_time: float = CLOSE_TIME, lift_time: float = LIFT_TIME,
                          rotation_time: float = ROTATION_TIME) -> np.ndarray:
    r"""Both TCP poses (n, 2, 7) (position, quaternion wxyz, canonical signs) at ``times``.

    The panel frame holds still until ``close_time``, rises by ``LIFT`` with a minimum-jerk
    profile over ``lift_time``, then turns about its normal by ``direction * angle`` with a
    minimum-jerk angle over ``rotation_time``:
    :math:`T_{W,G_i}(t) = T_{W,P_0}\,\mathrm{Trans}_z(h(t))\,R_z(\theta(t))\,T_{P,G_i}`.
    """
    width, angle, direction = (float(v) for v in np.asarray(context, dtype=float))
    times = np.asarray(times, dtype=float)
    h = LIFT * minimum_jerk((times - close_time) / lift_time)[0]
    theta = direction * angle * minimum_jerk(
        (times - close_time - lift_time) / rotation_time)[0]
    grasps = panel_grasp_frames(width, GRASP_YAW)
    out = np.zeros((len(times), 2, 7))
    pose0 = panel_pose0()
    for i in range(len(times)):
        c, s = np.cos(theta[i]), np.sin(theta[i])
        panel = np.eye(4)
        panel[:3, :3] = [[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]
        panel[2, 3] = h[i]
        frames = pose0 @ panel @ grasps
        for k in range(2):
            out[i, k, :3] = frames[k, :3, 3]
            out[i, k, 3:] = mat_to_quat(frames[k, :3, :3])
    for k in range(2):
        out[:, k, 3:] = canonical_quaternions(out[:, k, 3:])
    return out


def demonstration(
    context: np.ndarray, dt: float = 0.02, duration: float = 4.0,
    rotation_time: float = ROTATION_TIME,
) -> np.ndarray:
    """Scripted demonstration for ``context = (width, angle, direction)``.

    Returns the TCP poses of both arms, shape (n, 2, 7) (position, quaternion wxyz), one per
    control step after reset (``n = round(duration / dt)``); the grippers close from the first
    step (:func:`demo_actions`) and the poses hold still for ``CLOSE_TIME``.
    """
    times = dt * np.arange(1, round(duration / dt) + 1)
    return grasp_pose_trajectory(context, times, rotation_time=rotation_time)


def demo_actions(env: MPGymEnv, poses: np.ndarray, gripper: float = -1.0) -> np.ndarray:
    """Delta actions (n, action_dim) that make ``env``'s targets follow ``poses`` (n, narm, 7).

    ``gripper`` is the constant gripper action (−1: closed from the first step).
    """
    n_arms = poses.shape[1]
    actions = np.zeros((len(poses), env.action_space.shape[0]))
    previous = [env.target_pose(k) for k in range(n_arms)]
    for i in range(len(poses)):
        col = 0
        for k in range(n_arms):
            actions[i, col : col + 3] = poses[i, k, :3] - previous[k][0]
            actions[i, col + 3 : col + 6] = world_rotvec(previous[k][1], poses[i, k, 3:])
            col += 6
            if env.arms[k].gripper_actuator_id >= 0:
                actions[i, col] = gripper
                col += 1
            previous[k] = (poses[i, k, :3], poses[i, k, 3:])
    return actions


def run_demonstrator(env: DualPandaPanelRotate, seed: int,
                     context: np.ndarray | None = None) -> dict[str, Any]:
    """Reset with ``seed`` (and ``context`` if given), execute the demonstration and return
    the last step's info."""
    env = env.unwrapped
    env.reset(seed=seed, options=None if context is None else {"context": context})
    info: dict[str, Any] = {}
    for action in demo_actions(env, demonstration(env.context, env.dt)):
        _, _, _, truncated, info = env.step(action)
        if truncated:
            break
    return info


def make_demo_set(demos_per_context: int = 3, seed: int = 0) -> dict[str, np.ndarray]:
    """The recorded demonstration set ``assets/demos/dual_panda_panel_rotate.npz``.

    Training contexts only (:mod:`mp_gym.envs.protocol`): every training width, both
    directions, 75°; each demo resets with its own training seed (randomised physics and start
    noise) and rotates by the context angle plus N(0, 0.5°) over 2.5 s × (1 + N(0, 0.03))
    (seeded, deterministic). Arrays: ``T`` (n,), ``Y`` (N, n, 2, 7) commanded TCP poses of both
    arms (left, right; position and quaternion wxyz), ``Y_measured`` (N, n, 2, 7) executed TCP
    poses, ``contexts`` (N, 3), ``context_index`` (N,), ``seeds`` (N,), ``success`` (N,).
    """
    from mp_gym.envs.dual_panda_panel_rotate import DualPandaPanelRotate
    from mp_gym.envs.protocol import train_seeds

    rng = np.random.default_rng(seed)
    env = DualPandaPanelRotate()
    keys = ("Y", "Y_measured", "contexts", "context_index", "seeds", "success")
    arrays: dict[str, list] = {k: [] for k in keys}
    index = 0
    seeds = iter(train_seeds(len(TRAIN_WIDTHS) * 2 * demos_per_context))
    for width in TRAIN_WIDTHS:
        for direction in (-1.0, 1.0):
            context = np.array([width, np.deg2rad(75.0), direction])
            for _ in range(demos_per_context):
                episode_seed = next(seeds)
                env.reset(seed=episode_seed, options={"context": context})
                noisy = context.copy()
                noisy[1] += np.deg2rad(0.5) * rng.standard_normal()
                scale = 1.0 + 0.03 * rng.standard_normal()
                poses = demonstration(noisy, env.dt, env.episode_steps * env.dt,
                                      rotation_time=ROTATION_TIME * scale)
                measured = np.zeros_like(poses)
                for i, action in enumerate(demo_actions(env, poses)):
                    _, _, _, _, info = env.step(action)
                    measured[i] = [env.tcp_state(k)[:7] for k in range(2)]
                for k in range(2):
                    poses[:, k, 3:] = canonical_quaternions(poses[:, k, 3:])
                    measured[:, k, 3:] = canonical_quaternions(measured[:, k, 3:], poses[:, k, 3:])
                append_demo(arrays, Y=poses, Y_measured=measured, contexts=context,
                            context_index=index, seeds=episode_seed,
                            success=bool(info["is_success"]))
            index += 1
    env.close()
    times = env.dt * np.arange(1, env.episode_steps + 1)
    return {"T": times, **{k: np.array(v) for k, v in arrays.items()}}
