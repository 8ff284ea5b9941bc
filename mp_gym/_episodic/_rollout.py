"""Run one episode of a step-based task from a pose trajectory: closed loop or open-loop fast path.

The pose trajectory ``poses`` (n_steps + 1, n_arms, 7) holds one TCP pose per control step
(position, quaternion wxyz); ``poses[k + 1]`` is the target at the end of control step ``k``.
The step-based env (``action_mode="absolute"``) receives it as absolute actions
(position, rotation vector, gripper entry).

- **closed loop** (:func:`run_closed_loop`): ``env.step(action)`` per control step.
- **open-loop fast path** (:func:`run_fast`): the desired pose of every physics step is
  interpolated exactly as the env's kernel does (linear position, geodesic orientation, constant
  feed-forward twist over the control step), the joint references and servo commands of the
  whole episode come from one ``controller.track(..., physics=False)`` call, and the physics
  runs through ``controller.play`` one control step at a time (no Python per physics step);
  after every control step the task's own hooks (``_task_obs``, ``_after_observe``,
  ``_success``, ``_get_rew``, ``_metrics``) score the state the physics left, as ``env.step``
  does. Both paths agree to round-off (the interpolation runs in NumPy here, in C in the env).
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np

from mp_gym.envs._base import LIMIT_MARGIN, VELOCITY_FRACTION

__all__ = ["EpisodeOutcome", "poses_to_actions", "run_closed_loop", "run_fast"]


class EpisodeOutcome(NamedTuple):
    """Result of one episode.

    ``episode_return`` is the sum of the per-step rewards; ``info`` is the last step's info
    (``is_success``, the reward terms, the task metrics); ``tcp`` (n_done + 1, n_arms, 7) the
    measured TCP poses at the control steps (``None`` unless requested).
    """

    episode_return: float
    info: dict[str, Any]
    tcp: np.ndarray | None


# ---------------------------------------------------------------------- quaternion helpers
def _quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product (..., 4) wxyz (the operation order of the controller kernel)."""
    a0, a1, a2, a3 = a[..., 0], a[..., 1], a[..., 2], a[..., 3]
    b0, b1, b2, b3 = b[..., 0], b[..., 1], b[..., 2], b[..., 3]
    w = a0 * b0 - a1 * b1 - a2 * b2 - a3 * b3
    x = a0 * b1 + a1 * b0 + a2 * b3 - a3 * b2
    y = a0 * b2 - a1 * b3 + a2 * b0 + a3 * b1
    z = a0 * b3 + a1 * b2 - a2 * b1 + a3 * b0
    return np.stack([w, x, y, z], axis=-1)


def _quat_log(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Rotation vectors r (..., 3) with exp(r) b = a (short way), as in the kernel."""
    binv = b * np.array([1.0, -1.0, -1.0, -1.0])
    d = _quat_mul(a, binv)
    d = np.where(d[..., :1] < 0, -d, d)
    n = np.sqrt(d[..., 1] ** 2 + d[..., 2] ** 2 + d[..., 3] ** 2)
    small = n < 1e-12
    safe_n = np.where(small, 1.0, n)
    f = np.where(small, np.where(d[..., 0] > 0, 2.0 / np.where(d[..., 0] > 0, d[..., 0], 1.0),
                                 2.0),
                 2.0 * np.arctan2(n, d[..., 0]) / safe_n)
    return f[..., None] * d[..., 1:]


def _quat_exp(r: np.ndarray, s: np.ndarray | float) -> np.ndarray:
    """exp(s r) (..., 4) for rotation vectors r (..., 3), as in the kernel (not normalised)."""
    s = np.asarray(s, dtype=float)
    a = s * np.sqrt(r[..., 0] ** 2 + r[..., 1] ** 2 + r[..., 2] ** 2)
    small = a < 1e-12
    safe_a = np.where(small, 1.0, a)
    w = np.where(small, 1.0, np.cos(0.5 * a))
    f = np.where(small, 0.5 * s, np.sin(0.5 * a) * s / safe_a)
    return np.concatenate([w[..., None], f[..., None] * r], axis=-1)


def _normalise(q: np.ndarray) -> np.ndarray:
    n = np.sqrt(q[..., 0] ** 2 + q[..., 1] ** 2 + q[..., 2] ** 2 + q[..., 3] ** 2)
    return q / n[..., None]


# ---------------------------------------------------------------------- actions
def poses_to_actions(env: Any, poses: np.ndarray, gripper: float) -> np.ndarray:
    """Absolute actions (n_steps, n_act) of the step-based env for ``poses[1:]``, clipped to
    the action Box (as the env clips them).

    Parameters
    ----------
    env : MPGymEnv
        With ``action_mode="absolute"``.
    poses : ndarray, shape (n_steps + 1, n_arms, 7)
    gripper : float
        Gripper entry (−1 closed … +1 open) of every arm with a gripper.
    """
    n = poses.shape[0] - 1
    actions = np.zeros((n, env.action_space.shape[0]))
    identity = np.array([1.0, 0.0, 0.0, 0.0])
    for a, index in enumerate(env._pose_index):
        actions[:, index.start:index.start + 3] = poses[1:, a, :3]
        actions[:, index.start + 3:index.stop] = _quat_log(poses[1:, a, 3:], identity)
    for offset, _, _ in env._grip_index:
        actions[:, offset] = gripper
    return np.clip(actions, env._act_low, env._act_high)


# ---------------------------------------------------------------------- closed loop
def run_closed_loop(env: Any, actions: np.ndarray, *, record: bool = False) -> EpisodeOutcome:
    """``env.step`` per control step on an env just reset to the episode's context."""
    total = 0.0
    info: dict[str, Any] = {}
    tcp = [env._tcp[:, :7].copy()] if record else None
    for action in actions:
        _, reward, terminated, truncated, info = env.step(action)
        total += reward
        if record:
            tcp.append(env._tcp[:, :7].copy())
        if terminated or truncated:
            break
    return EpisodeOutcome(total, info, None if tcp is None else np.array(tcp))


# ---------------------------------------------------------------------- fast path
def _physics_targets(env: Any, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Desired poses and twists of every physics step, as the env kernel interpolates them.

    Returns ``pos`` (n, n_arms, 3), ``quat`` (n, n_arms, 4) and ``vel`` (n, n_arms, 6) in the
    convention of ``CartesianController.track`` (row j: the pose at the end of physics step j,
    the feed-forward twist over it), n = n_steps × frame_skip.
    """
    n_steps, nsub, n_arms = actions.shape[0], env.frame_skip, env.n_arms
    p1 = np.zeros((n_steps, n_arms, 3))
    q1 = np.zeros((n_steps, n_arms, 4))
    tgt = [env.controller.target(a) for a in range(n_arms)]
    p_start = np.array([p for p, _ in tgt])
    q_start = np.array([q for _, q in tgt])
    for a, index in enumerate(env._pose_index):
        p1[:, a] = actions[:, index.start:index.start + 3]
        q1[:, a] = _quat_exp(actions[:, index.start + 3:index.stop], 1.0)
    p1 = np.clip(p1, env._ws_lo, env._ws_hi)
    # the kernel re-expresses the new target relative to the previous one (per-step limit,
    # which never binds with the episodic env's limits): q1 <- normalise(exp(log(q1, q0)) q0)
    # (vectorised over the steps with the raw previous target: equal up to round-off)
    q0 = np.concatenate([q_start[None], _normalise(q1[:-1])], axis=0)
    q1 = _normalise(_quat_mul(_quat_exp(_quat_log(q1, q0), 1.0), q0))
    q0 = np.concatenate([q_start[None], q1[:-1]], axis=0)
    p0 = np.concatenate([p_start[None], p1[:-1]], axis=0)
    span = nsub * float(env.model.opt.timestep)
    rv = _quat_log(q1, q0)  # (n_steps, n_arms, 3)
    vel = np.concatenate([(p1 - p0) / span, rv / span], axis=-1)
    vel = np.repeat(vel, nsub, axis=0)
    # track() takes the error at row j - 1: the desired pose at the *start* of physics step j,
    # i.e. the substep fraction i / nsub of control step k with k * nsub + i = j
    j = np.arange(1, n_steps * nsub + 1)
    k, i = np.divmod(j, nsub)
    last = k == n_steps
    k = np.minimum(k, n_steps - 1)
    s = np.where(last, 1.0, i / nsub)[:, None, None]
    pos = p0[k] + s * (p1[k] - p0[k])
    quat_rows = _quat_mul(_quat_exp(rv[k], s[..., 0]), q0[k])
    # at a control step boundary the kernel stores the target itself (not its interpolation)
    boundary = (i == 0) | last
    kb = np.where(last, n_steps - 1, k - 1)
    pos[boundary] = p1[kb[boundary]]
    quat_rows[boundary] = q1[kb[boundary]]
    return pos, quat_rows, vel


def run_fast(env: Any, actions: np.ndarray, *, record: bool = False) -> EpisodeOutcome:
    """Open-loop fast path on an env just reset to the episode's context (see module doc)."""
    n_steps, nsub = actions.shape[0], env.frame_skip
    data, kernel = env.data, env.controller._kernel
    for offset, actuator, width in env._grip_index:
        data.ctrl[actuator] = width * 0.5 * (actions[0, offset] + 1.0)
    plan = env.controller.track(*_physics_targets(env, actions), physics=False)
    for offset, actuator, width in env._grip_index:  # track restores data.ctrl
        data.ctrl[actuator] = width * 0.5 * (actions[0, offset] + 1.0)
    prev = np.vstack([np.zeros((1, actions.shape[1])), actions[:-1]])
    rates = np.sum((actions - prev) ** 2, axis=1)
    ctrl = np.ascontiguousarray(plan.ctrl)
    for offset, actuator, width in env._grip_index:  # a timed gripper: per control step
        ctrl[:, actuator] = np.repeat(width * 0.5 * (actions[:, offset] + 1.0), nsub)[
            :ctrl.shape[0]]
    qpos_buf = np.zeros((nsub, env.model.nq))
    obs, tcp_buf, safety = env._obs, env._tcp, env._safety
    total = 0.0
    info: dict[str, Any] = {}
    tcp = [tcp_buf[:, :7].copy()] if record else None
    hold, success_any = 0, False
    time_check = env._step_time_check
    for k in range(n_steps):
        time_before = data.time
        done = kernel.play(ctrl[k * nsub:(k + 1) * nsub], qpos_buf)  # controller.play, unchecked
        ok = done == nsub and data.time > time_before + time_check
        truncated = k + 1 >= env.episode_steps
        if not ok:
            info = {"error": "simulation diverged (non-finite state or bad acceleration)",
                    "is_success": False, "success_any": success_any}
            break
        kernel.observe(obs, tcp_buf, safety, LIMIT_MARGIN, VELOCITY_FRACTION)
        safety[2] = rates[k]
        if not env.static_task_obs:
            obs[env._task_slice] = env._task_obs()
        env._after_observe()
        success_now = bool(env._success())
        hold = hold + 1 if success_now else 0
        success_any = success_any or success_now
        is_success = success_now and hold >= env.hold_steps
        reward, terms = env._get_rew(actions[k], truncated, is_success)
        total += reward
        if record:
            tcp.append(tcp_buf[:, :7].copy())
        if truncated or k == n_steps - 1:
            info = {"reward_" + name: value for name, value in terms.items()}
            info["is_success"] = is_success
            info["success_any"] = success_any
            info.update(env._metrics())
        if truncated:
            break
    env._needs_reset = True
    return EpisodeOutcome(total, info, None if tcp is None else np.array(tcp))
