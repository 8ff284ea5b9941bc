"""The one step tail of :class:`~mp_gym.envs._base.MPGymEnv`, shared by ``step`` and
``run_targets``, and the episode types.

``step`` runs it on one control step, ``run_targets`` on the control steps of a whole pose-target
trajectory (rows of an :class:`EpisodeRecord`); the per-row arithmetic is the same, so both give
the same rewards, success and info bit for bit.

Controller flags in every step's ``info``: ``target_clipped`` (a target position left the
workspace), ``joint_limit_saturated`` (a joint reference was held at its range minus the
controller's margin), ``ik_unreachable`` (FK(q_ref) ended the step farther than
``IK_POSITION_THRESHOLD`` = 5 mm or ``IK_ANGLE_THRESHOLD`` = 0.05 rad from the target),
``ik_residual`` / ``ik_residual_angle`` (that distance, m / rad, worst arm).
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np

from mp_gym._checks import check_array
from mp_gym.envs._controller_kernels import (
    FLAG_ACTION_CLIPPED,
    FLAG_DIVERGED,
    FLAG_IK_RESIDUAL,
    FLAG_JOINT_LIMIT,
    FLAG_TARGET_CLIPPED,
    STATUS_BAD_INPUT,
)

__all__ = ["SAFETY_WEIGHTS", "BatchTerms", "EpisodeOutcome", "EpisodeRecord", "finish_steps",
           "run_targets"]

SAFETY_WEIGHTS = {"joint_limit": 1.0, "joint_velocity": 0.1, "collision": 0.1, "action_rate": 0.01}
"""Weights of the common safety terms (each term is ``-weight * penalty``)."""


class EpisodeRecord(NamedTuple):
    """State after every control step of :meth:`MPGymEnv.run_targets` (n = steps done).

    ``obs`` (n, n_robot_obs) the robot part of the observation, ``tcp`` (n, n_arms, 13) measured
    TCP states (pos, quat wxyz, linear and angular velocity), ``safety`` (n, 4) joint-limit,
    velocity and action-rate penalties and the count of disallowed arm contacts, ``sensor_peaks``
    (n, nsensordata) the elementwise maximum of |sensordata| over the control step's physics
    steps, ``sensordata`` (n, nsensordata), ``qpos`` (n, nq), ``qvel`` (n, nv) at its end,
    ``ik_residual`` (n, n_arms, 2) FK(q_ref) against the target (m, rad), ``flags`` (n,) the
    kernel's FLAG_* bits, ``targets`` (n, n_arms, 7) the commanded poses.
    """

    obs: np.ndarray
    tcp: np.ndarray
    safety: np.ndarray
    sensor_peaks: np.ndarray
    sensordata: np.ndarray
    qpos: np.ndarray
    qvel: np.ndarray
    ik_residual: np.ndarray
    flags: np.ndarray
    targets: np.ndarray

    def rows(self, stop: int) -> EpisodeRecord:
        """The first ``stop`` control steps."""
        return EpisodeRecord(*(a[:stop] for a in self))


class BatchTerms(NamedTuple):
    """Task terms of n control steps: ``success`` (n,) bool, ``dense`` / ``terminal`` reward
    terms and ``metrics``, each a dict of (n,) arrays (same keys as the per-step hooks)."""

    success: np.ndarray
    dense: dict[str, np.ndarray]
    terminal: dict[str, np.ndarray]
    metrics: dict[str, np.ndarray]


class EpisodeOutcome(NamedTuple):
    """Result of :meth:`MPGymEnv.run_targets`.

    ``episode_return`` the sum of the per-step rewards (in step order), ``success`` the last
    step's ``is_success``, ``info`` the last step's info dict (as ``step`` returns it),
    ``trajectory`` the :class:`EpisodeRecord` when requested (else ``None``) and ``tcp0``
    (n_arms, 13) the TCP state before the first step.
    """

    episode_return: float
    success: bool
    info: dict[str, Any]
    trajectory: EpisodeRecord | None = None
    tcp0: np.ndarray | None = None

    @property
    def tcp(self) -> np.ndarray | None:
        """Measured TCP poses (n_done + 1, n_arms, 7), the initial one first (if recorded)."""
        if self.trajectory is None or self.tcp0 is None:
            return None
        return np.concatenate([self.tcp0[None, :, :7], self.trajectory.tcp[:, :, :7]])


def _controller_info(flags: int, residual: np.ndarray) -> dict[str, Any]:
    return {
        "action_clipped": bool(flags & FLAG_ACTION_CLIPPED),
        "target_clipped": bool(flags & FLAG_TARGET_CLIPPED),
        "joint_limit_saturated": bool(flags & FLAG_JOINT_LIMIT),
        "ik_unreachable": bool(flags & FLAG_IK_RESIDUAL),
        "ik_residual": float(residual[:, 0].max()),
        "ik_residual_angle": float(residual[:, 1].max()),
    }


def finish_steps(
    env: Any, flags: np.ndarray, residual: np.ndarray, safety: np.ndarray, terms: BatchTerms
) -> tuple[np.ndarray, dict[str, Any]]:
    """Hold counter, success, reward composition and the last row's info of n control steps.

    Advances ``env._step_count``, ``env._hold`` and ``env._success_any``; returns the rewards
    (n,) and the info dict of the last step. ``safety`` (n, 4) as in :class:`EpisodeRecord`,
    ``residual`` (n, n_arms, 2). The rows never pass the episode's end (``run_targets`` and
    ``step`` stop there), so only row ``episode_steps - 1 - steps so far`` can be the last
    step of the episode, and success is judged on the last row only (the info's row; the
    sparse reward's row when it ends the episode).
    """
    n = flags.shape[0]
    end_row = env.episode_steps - 1 - env._step_count  # the episode's last step, if < n
    now = np.asarray(terms.success, dtype=bool)
    # hold counter of the last row: successes in a row up to it, carried in from before
    failures = np.flatnonzero(~now)
    hold = n - 1 - int(failures[-1]) if failures.size else env._hold + n
    is_success = hold >= env.hold_steps and hold > 0
    any_success = bool(env._success_any or failures.size < n)
    env._step_count += n
    env._hold, env._success_any = hold, any_success
    ends = 0 <= end_row < n
    parts: dict[str, np.ndarray] = {}
    if env.reward_variant == "sparse":
        parts["success"] = success = np.zeros(n)
        if ends and end_row == n - 1 and is_success:
            success[-1] = 1.0
    else:
        if env.reward_variant == "dense":
            parts.update(terms.dense)
        else:
            for name, value in terms.terminal.items():
                final = parts[name] = np.zeros(n)
                if ends:
                    final[end_row] = value[end_row]
        w = SAFETY_WEIGHTS
        parts["joint_limit"] = -w["joint_limit"] * safety[:, 0]
        parts["joint_velocity"] = -w["joint_velocity"] * safety[:, 1]
        parts["collision"] = -w["collision"] * safety[:, 3]
        parts["action_rate"] = -w["action_rate"] * safety[:, 2]
    rewards = sum(parts.values())  # in term order, elementwise: the scalar sum of step
    info = _controller_info(int(flags[-1]), residual[-1])
    for name, value in parts.items():
        info["reward_" + name] = float(value[-1])
    info["is_success"] = is_success
    info["success_any"] = any_success
    for name, value in terms.metrics.items():
        info[name] = value[-1].item() if isinstance(value, np.ndarray) else value
    return np.asarray(rewards, dtype=float), info


def run_targets(env: Any, poses: Any, gripper: Any, record: bool, batch: bool) -> EpisodeOutcome:
    """:meth:`MPGymEnv.run_targets` (documented there); ``batch``: the task has
    ``_batch_terms`` (score once per episode), else its per-step hooks after every step.

    Without ``record`` the kernel records into buffers kept by the env (no allocation per
    episode; nothing of them leaves this function); with it into new arrays, returned.
    """
    poses = check_array(poses, "poses", (None, env.n_arms, 7), finite=False, copy=False)
    poses = np.ascontiguousarray(poses)  # the kernel rejects non-finite entries itself
    n = min(poses.shape[0], env.episode_steps - env._step_count)
    grip = np.asarray(gripper, dtype=float)
    if grip.ndim == 1:
        grip = grip.reshape(-1, 1)
    grip = np.ascontiguousarray(np.broadcast_to(grip, (poses.shape[0], env.n_arms)))
    rec, peak_rows, sensor_rows = _record_buffers(env, n, record)
    targets = poses[:n].copy() if record else poses[:n]
    rec = rec._replace(targets=targets)
    tcp0 = env._tcp.copy()
    kernel = env._kernel
    args = (rec.obs, rec.tcp, rec.safety, peak_rows, rec.qpos, rec.qvel, sensor_rows,
            rec.ik_residual, rec.flags)
    total, info, done = 0.0, {}, 0
    for k0, k1 in ([(0, n)] if batch else ((k, k + 1) for k in range(n))):
        steps = kernel.run(poses, grip, k0, k1, *args)
        if steps == STATUS_BAD_INPUT:
            raise ValueError("`poses` and `gripper` must contain only finite values")
        done = k0 + steps
        diverged = bool(rec.flags[done - 1] & FLAG_DIVERGED)
        good = done - 1 if diverged else done
        _sync(env, rec, done - 1)
        if good > k0:
            if batch:
                terms = env._batch_terms(rec.rows(good))
                env._after_observe()
            else:
                terms = env._step_terms()
            rewards, info = env._finish_step(
                rec.flags[k0:good], rec.ik_residual[k0:good], rec.safety[k0:good], terms)
            total += sum(rewards.tolist())
        if diverged:
            info = env._diverged(int(rec.flags[done - 1]))[4]
            break
    env._last_obs = env._obs.copy()
    trajectory = rec.rows(done) if record else None
    return EpisodeOutcome(total, bool(info.get("is_success", False)), info, trajectory, tcp0)


def _record_buffers(env: Any, n: int, new: bool
                    ) -> tuple[EpisodeRecord, np.ndarray, np.ndarray]:
    """The record rows of n control steps (``targets`` still empty) and the kernel's sensor
    buffers (at least one column): new arrays, or the first n rows of the env's own."""
    if new:
        return _new_record(env, n)
    kept = env.__dict__.get("_record_buffers")
    if kept is None or kept[0].obs.shape[0] < n:
        kept = env._record_buffers = _new_record(env, max(n, env.episode_steps))
    rec, peak_rows, sensor_rows = kept
    return rec.rows(n), peak_rows[:n], sensor_rows[:n]


def _new_record(env: Any, n: int) -> tuple[EpisodeRecord, np.ndarray, np.ndarray]:
    m, ns = env.model, env.model.nsensordata
    peak_rows = np.zeros((n, max(ns, 1)))  # the kernel's buffers (at least one column)
    sensor_rows = np.zeros((n, max(ns, 1)))
    return EpisodeRecord(
        np.zeros((n, env._n_robot_obs)), np.zeros((n, env.n_arms, 13)), np.zeros((n, 4)),
        peak_rows[:, :ns], sensor_rows[:, :ns], np.zeros((n, m.nq)),
        np.zeros((n, m.nv)), np.zeros((n, env.n_arms, 2)), np.zeros(n, dtype=np.int32),
        np.zeros((0, env.n_arms, 7)),
    ), peak_rows, sensor_rows


def _sync(env: Any, rec: EpisodeRecord, k: int) -> None:
    """The env's step buffers <- row k of the record (the state after that step)."""
    env._obs[: env._n_robot_obs] = rec.obs[k]
    env._tcp[:] = rec.tcp[k]
    env._safety[:] = rec.safety[k]
    env.sensor_peaks[:] = rec.sensor_peaks[k]
    if not env.static_task_obs:
        env._obs[env._task_slice] = env._task_obs()
