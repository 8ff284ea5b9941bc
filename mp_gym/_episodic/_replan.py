"""Replanning: run an episode in segments, each re-planned from the measured TCP state.

Every ``replan_every`` = K control steps the primitive (θ applied; one θ shared by all
segments) is re-planned from the TCP pose and twist that the step-based env measured after
the last step (``env._tcp``: position, quaternion, linear and angular velocity per arm):

.. math::

    y_k(t) = \\text{ProDMP}(t;\\ \\theta,\\ y(t_k) = y_{meas},\\ \\dot y(t_k) = \\dot y_{meas}),
    \\qquad t \\in [t_k, t_{k+K}],

the ProDMP's boundary conditions at the replan time (Li et al. 2023, Sec. III), so each
segment starts exactly at the measured position and velocity (the reference jumps only by
the controller's tracking error, which is what feedback corrects). The phase keeps running
on the episode clock (a replan does not restart the movement). The first segment is the open
loop from the configured start, so ``replan_every`` = the episode length is the open loop.

Each segment runs through :meth:`MPGymEnv.run_targets` from the env's current state, so
rewards, the hold counter and the safety terms carry across segments exactly as in one call.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from mp_gym.envs._episode import EpisodeOutcome

__all__ = ["check_replan_every", "plan_segment", "replan_settings", "run_replanning"]


class _TcpRecord:
    """The measured TCP states (n, n_arms, 13) of the segments' records, in order."""

    def __init__(self, tcp: np.ndarray) -> None:
        self.tcp = tcp


def replan_settings(primitive: str, replan_every: Any, env: Any) -> tuple[str, int | None]:
    """The base primitive name and the checked ``replan_every`` of an episodic env
    (``"ProDMP-Replan"`` defaults to :data:`~mp_gym._episodic._kinds.DEFAULT_REPLAN_EVERY`;
    ``None``: no replanning)."""
    from mp_gym._episodic._kinds import DEFAULT_REPLAN_EVERY, check_replannable, split_primitive

    base, replan_id = split_primitive(primitive)
    if replan_every is None and not replan_id:
        return base, None
    check_replannable(base)
    k = DEFAULT_REPLAN_EVERY if replan_every is None else replan_every
    return base, check_replan_every(k, env.episode_steps, env.dt)


def check_replan_every(replan_every: Any, episode_steps: int, dt: float) -> int:
    """``replan_every`` as an int in [1, episode_steps] that divides ``episode_steps``."""
    length = f"the episode of {episode_steps} control steps ({episode_steps * dt:g} s)"
    if isinstance(replan_every, bool) or not isinstance(replan_every, (int, np.integer)):
        raise ValueError(f"`replan_every` must be a whole number of control steps that "
                         f"divides {length}; got {replan_every!r}")
    k = int(replan_every)
    if k < 1 or episode_steps % k:
        divisors = [d for d in range(1, episode_steps + 1) if episode_steps % d == 0]
        raise ValueError(f"`replan_every` must be at least 1 and divide {length} (one of "
                         f"{divisors}); got {k}")
    return k


def plan_segment(primitive: Any, times: np.ndarray, tcp: np.ndarray, n_arms: int
                 ) -> tuple[np.ndarray, np.ndarray]:
    """Poses (n, n_arms, 7) and planned twists (n, n_frames, 6) of a segment from the
    measured TCP states ``tcp`` (n_arms, 13) at ``times[0]``."""
    from mp_gym._episodic._dual_pose import DualPosePrimitive

    if isinstance(primitive, DualPosePrimitive):
        poses, twists = primitive.segment(times, tcp)
    else:
        pose = tcp[:, :7].reshape(-1)
        twist = tcp[:, 7:13].reshape(-1)
        poses, twists = primitive.segment(times, pose, twist)
    return poses.reshape(len(times), n_arms, 7), twists.reshape(len(times), -1, 6)


def run_replanning(env: Any, primitive: Any, first: np.ndarray, times: np.ndarray,
                   gripper: float | np.ndarray, replan_every: int, runner: Any, *,
                   record: bool = False) -> tuple[EpisodeOutcome, dict[str, np.ndarray]]:
    """One episode in segments of ``replan_every`` control steps (module docstring).

    Parameters
    ----------
    env : MPGymEnv
        Just reset to the episode's context.
    primitive : PoseProDMP or DualPoseProDMP
        θ applied.
    first : ndarray, shape (n_steps + 1, n_arms, 7)
        The open-loop poses (the first segment).
    times : ndarray, shape (n_steps + 1,)
        The control-step grid from 0.
    gripper : float or ndarray, shape (n_steps,) or (n_steps, n_arms)
    replan_every : int
    runner : callable
        ``runner(env, poses, gripper, record=...)`` of one segment's poses (K + 1, n_arms, 7),
        row 0 its start: :func:`~mp_gym._episodic._rollout.run_poses` or ``run_closed_loop``.

    Returns
    -------
    outcome : EpisodeOutcome
        As :meth:`MPGymEnv.run_targets` over the whole episode (with ``record``: the measured
        TCP states of all segments, ``outcome.tcp``).
    replans : dict of ndarray
        Per replan r: ``step`` (r,), the measured TCP states ``measured`` (r, n_arms, 13),
        the new segment's first pose ``start_pose`` (r, n_arms, 7) and twist
        ``start_twist`` (r, n_frames, 6), the previous segment's pose ``previous_pose`` and
        twist ``previous_twist`` at that time, and ``poses`` (n_steps + 1, n_arms, 7), the
        reference actually sent (row k + 1: the target of control step k).
    """
    n_arms, n_steps = env.n_arms, env.episode_steps
    K = replan_every
    grip = np.asarray(gripper, dtype=float)
    plan = first[: K + 1]
    previous_twists = primitive.open_loop_twists(times[: K + 1]).reshape(K + 1, -1, 6)
    sent = [first[:1]]
    log: dict[str, list[np.ndarray]] = {k: [] for k in (
        "step", "measured", "start_pose", "start_twist", "previous_pose", "previous_twist")}
    total, info, parts, tcp0, k = 0.0, {}, [], env._tcp.copy(), 0
    while k < n_steps:
        if k > 0:
            measured = env._tcp.copy()
            new, twists = plan_segment(primitive, times[k: k + K + 1], measured, n_arms)
            for key, value in (("step", np.array(k)), ("measured", measured),
                               ("start_pose", new[0]), ("start_twist", twists[0]),
                               ("previous_pose", plan[-1]),
                               ("previous_twist", previous_twists[-1])):
                log[key].append(value)
            plan, previous_twists = new, twists
        g = grip[k: k + K] if grip.ndim else float(grip)
        outcome = runner(env, plan, g, record=record)
        sent.append(plan[1:])
        total += outcome.episode_return
        info = outcome.info
        if record and outcome.trajectory is not None:
            parts.append(outcome.trajectory.tcp)
        if "error" in info or env._needs_reset:
            break
        k += K
    trajectory = _TcpRecord(np.concatenate(parts)) if record and parts else None
    replans = {key: np.array(values) for key, values in log.items()}
    replans["poses"] = np.concatenate(sent)
    return EpisodeOutcome(total, bool(info.get("is_success", False)), info, trajectory,
                          tcp0), replans
