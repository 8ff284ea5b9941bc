"""Small pose helpers shared by the scripted demonstrators (numpy + mujoco's quaternion functions).

- :func:`mat_to_quat` / :func:`quat_to_mat`: rotation matrix ↔ unit quaternion (w, x, y, z);
- :func:`world_rotvec`: the world-frame rotation vector ``r`` with ``q_b = exp(r) q_a``, which is
  what a ``delta`` action of :class:`~mp_gym.envs._base.MPGymEnv` applies to the target;
- :func:`solve_ik`: damped least-squares IK on the controller's kinematic model, used to place
  the arms at a reset pose;
- :func:`home_pose`, :func:`demo_times`, :func:`demo_actions`, :func:`run_open_loop` and
  :func:`record_demo_set`: the open-loop single-arm demonstrators' shared pieces (the
  pick-and-place and door tasks): the start pose, the control-step times, the delta actions
  following a pose sequence, one executed demonstration and the recorded demonstration set.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import mujoco
import numpy as np

if TYPE_CHECKING:
    from mp_gym.envs._base import MPGymEnv
    from mp_gym.envs._controller import CartesianController

__all__ = [
    "append_demo",
    "canonical_quaternions",
    "demo_actions",
    "demo_times",
    "home_pose",
    "mat_to_quat",
    "mul_quat",
    "quat_to_mat",
    "record_demo_set",
    "run_open_loop",
    "solve_ik",
    "world_rotvec",
]


def mat_to_quat(rot: np.ndarray) -> np.ndarray:
    """Unit quaternion (w, x, y, z), w >= 0, of a rotation matrix (3, 3)."""
    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, np.ascontiguousarray(rot, dtype=float).ravel())
    return q if q[0] >= 0 else -q


def canonical_quaternions(quats: np.ndarray, reference: np.ndarray | None = None) -> np.ndarray:
    """Sign-consistent copy of a quaternion sequence (..., n, 4) for recorded demonstrations.

    With ``reference`` (same shape) each quaternion takes the sign that agrees with it;
    otherwise the first one has its largest-magnitude component positive and the others follow
    by continuity. A w ≥ 0 convention is not enough here: a TCP pointing down has w ≈ 0, so its
    sign would follow round-off.
    """
    q = np.array(quats, dtype=float)
    if reference is not None:
        flip = np.sum(q * reference, axis=-1) < 0
        q[flip] *= -1
        return q
    first = q[..., 0, :]
    big = np.take_along_axis(first, np.argmax(np.abs(first), axis=-1)[..., None], axis=-1)
    q[..., 0, :] *= np.where(big < 0, -1.0, 1.0)
    for t in range(1, q.shape[-2]):
        flip = np.sum(q[..., t, :] * q[..., t - 1, :], axis=-1) < 0
        q[..., t, :][flip] *= -1
    return q


def quat_to_mat(quat: np.ndarray) -> np.ndarray:
    """Rotation matrix (3, 3) of a unit quaternion (w, x, y, z)."""
    out = np.zeros(9)
    mujoco.mju_quat2Mat(out, np.asarray(quat, dtype=float))
    return out.reshape(3, 3)


def mul_quat(q_a: np.ndarray, q_b: np.ndarray) -> np.ndarray:
    """Quaternion product ``q_a * q_b`` (w, x, y, z)."""
    out = np.zeros(4)
    mujoco.mju_mulQuat(out, np.asarray(q_a, dtype=float), np.asarray(q_b, dtype=float))
    return out


def world_rotvec(q_a: np.ndarray, q_b: np.ndarray) -> np.ndarray:
    """Rotation vector ``r`` (world frame, rad) with ``q_b = exp(r) * q_a``."""
    inv = np.zeros(4)
    mujoco.mju_negQuat(inv, np.asarray(q_a, dtype=float))
    rel = np.zeros(4)
    mujoco.mju_mulQuat(rel, np.asarray(q_b, dtype=float), inv)
    r = np.zeros(3)
    mujoco.mju_quat2Vel(r, rel, 1.0)
    return r


def solve_ik(
    controller: CartesianController,
    arm_index: int,
    pos: np.ndarray,
    rot: np.ndarray,
    q0: np.ndarray,
    *,
    iterations: int = 200,
    tolerance: float = 1e-9,
) -> tuple[np.ndarray, float]:
    """Joint values reaching the TCP pose (``pos``, ``rot``) from ``q0`` (DLS, clamped to limits).

    Returns the joint values and the final pose error norm (m and rad combined).
    """
    arm = controller.arms[arm_index]
    lo, hi = arm.joint_range[:, 0] + 0.02, arm.joint_range[:, 1] - 0.02
    q = np.array(q0, dtype=float)
    target_quat = mat_to_quat(rot)
    err = np.inf
    for _ in range(iterations):
        p, quat, jac = controller.forward_kinematics(arm_index, q)
        e = np.concatenate([pos - p, world_rotvec(quat, target_quat)])
        err = float(np.linalg.norm(e))
        if err < tolerance:
            break
        dq = jac.T @ np.linalg.solve(jac @ jac.T + 1e-6 * np.eye(6), e)
        q = np.clip(q + dq, lo, hi)
    return q, err


def home_pose(env: MPGymEnv) -> tuple[np.ndarray, np.ndarray]:
    """TCP position (3) and quaternion (4) of arm 0 at its home joint values."""
    pos, quat, _ = env.controller.forward_kinematics(0, np.asarray(env.arms[0].home_qpos))
    return np.asarray(pos), np.asarray(quat)


def demo_times(env: MPGymEnv, duration: float | None = None, from_zero: bool = False
               ) -> np.ndarray:
    """Times of the control steps after reset (``dt``, ``2 dt``, … up to the episode's end or
    ``duration``; with ``from_zero`` from 0, the start pose)."""
    steps = env.episode_steps if duration is None else round(duration / env.dt)
    return env.dt * np.arange(0 if from_zero else 1, steps + 1)


def demo_actions(env: MPGymEnv, poses: np.ndarray, gripper: np.ndarray) -> np.ndarray:
    """Delta actions (n, 7) that make ``env``'s target follow ``poses`` with ``gripper``."""
    actions = np.zeros((len(poses), 7))
    pos, quat = env.target_pose(0)
    for i in range(len(poses)):
        actions[i, :3] = poses[i, :3] - pos
        actions[i, 3:6] = world_rotvec(quat, poses[i, 3:])
        actions[i, 6] = gripper[i]
        pos, quat = poses[i, :3], poses[i, 3:]
    return actions


def run_open_loop(env: MPGymEnv, seed: int, options: dict | None,
                  context: np.ndarray | None,
                  plan: Callable[[MPGymEnv], tuple[np.ndarray, np.ndarray, np.ndarray]]
                  ) -> dict[str, Any]:
    """Reset with ``seed`` (and ``context``, if given), execute the demonstration ``plan(env)``
    (times, poses, gripper) with :func:`demo_actions` and return the last step's info."""
    if context is not None:  # the same call as the other tasks' demonstrators
        options = {**(options or {}), "context": context}
    env = env.unwrapped
    env.reset(seed=seed, options=options)
    _, poses, gripper = plan(env)
    info: dict[str, Any] = {}
    for action in demo_actions(env, poses, gripper):
        _, _, _, truncated, info = env.step(action)
        if truncated:
            break
    return info


def append_demo(arrays: dict[str, list], **values: Any) -> None:
    """Append one demonstration's ``values`` to the lists of a demo set being recorded."""
    for key, value in values.items():
        arrays[key].append(value)


def record_demo_set(
    env: MPGymEnv, n_contexts: int, demos_per_context: int, seed: int, extra: str,
    plan: Callable[[MPGymEnv, np.ndarray, np.random.Generator],
                   tuple[np.ndarray, np.ndarray]],
    measure: Callable[[MPGymEnv], Any],
) -> dict[str, np.ndarray]:
    """A recorded demonstration set of an open-loop single-arm demonstrator (deterministic).

    The contexts of ``reset(seed=s)`` for the first ``n_contexts`` training seeds
    (:mod:`mp_gym.envs.protocol`); each demo resets with its own training seed and the context,
    then ``plan(env, context, rng)`` gives its poses (n, 7) and gripper actions (n,) (``rng``
    seeded with ``seed``, for the demo's variation), executed with :func:`demo_actions`;
    ``measure(env)`` after every step is recorded as the array ``extra``. Closes ``env``.
    Arrays: ``T`` (n,), ``Y`` (N, n, 7), ``gripper`` (N, n), ``Y_measured`` (N, n, 7),
    ``extra`` (N, n, ...), ``contexts``, ``context_index`` (N,), ``seeds`` (N,), ``success`` (N,).
    """
    from mp_gym.envs.protocol import train_seeds

    rng = np.random.default_rng(seed)
    keys = ("Y", "gripper", "Y_measured", extra, "contexts", "context_index", "seeds",
            "success")
    arrays: dict[str, list] = {k: [] for k in keys}
    seeds = train_seeds(n_contexts * (demos_per_context + 1))
    for index in range(n_contexts):
        env.reset(seed=seeds[index])
        context = env.context.copy()
        for d in range(demos_per_context):
            episode_seed = seeds[n_contexts + index * demos_per_context + d]
            env.reset(seed=episode_seed, options={"context": context})
            poses, gripper = plan(env, context, rng)
            measured = np.zeros_like(poses)
            recorded = []
            info: dict[str, Any] = {}
            for i, action in enumerate(demo_actions(env, poses, gripper)):
                _, _, _, _, info = env.step(action)
                measured[i] = env.tcp_state(0)[:7]
                recorded.append(np.array(measure(env), dtype=float))
            measured[:, 3:] = canonical_quaternions(measured[:, 3:], poses[:, 3:])
            for key, value in (("Y", poses), ("gripper", gripper), ("Y_measured", measured),
                               (extra, np.array(recorded)), ("contexts", context),
                               ("context_index", index), ("seeds", episode_seed),
                               ("success", bool(info["is_success"]))):
                arrays[key].append(value)
    env.close()
    times = env.dt * np.arange(1, env.episode_steps + 1)
    return {"T": times, **{k: np.array(v) for k, v in arrays.items()}}
