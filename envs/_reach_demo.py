"""The scripted demonstrator of ``PandaReach`` (re-exported by :mod:`mp_gym.envs.panda_reach`).

Minimum-jerk position (Flash & Hogan 1985) and slerp orientation with the same phase from the
start TCP pose to the goal, over a move duration planned from the distance so that the peak
TCP speed is :data:`PLAN_SPEED_FRACTION` of the task's speed limit (:func:`move_duration`),
then holding; the conversion of a pose sequence into env actions and its execution; the
recorded demonstration set.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from mp_gym.envs._actions import poses_to_actions
from mp_gym.policies._rotations import quaternion_slerp

if TYPE_CHECKING:
    from mp_gym.envs.panda_reach import PandaReach

__all__ = [
    "MIN_JERK_PEAK_SPEED",
    "MIN_MOVE_DURATION",
    "MOVE_DURATION",
    "PLAN_SPEED_FRACTION",
    "demonstrate",
    "execute",
    "make_demo_set",
    "minimum_jerk",
    "move_duration",
    "poses_to_actions",
    "run_demonstrator",
]

MOVE_DURATION = 1.5
"""The demonstrator's move duration before the speed limit (s); kept for callers that pass
``duration=`` explicitly."""
MIN_MOVE_DURATION = 0.8
"""Shortest planned move (s)."""
PLAN_SPEED_FRACTION = 0.8
"""The demonstrator plans its peak TCP speed at this fraction of the speed limit."""
MIN_JERK_PEAK_SPEED = 1.875
"""Peak of ds/dτ of the minimum-jerk phase (at τ = 1/2): peak speed = 1.875 · distance / T."""


def minimum_jerk(tau: np.ndarray) -> np.ndarray:
    """Minimum-jerk phase s(τ) = 10τ³ − 15τ⁴ + 6τ⁵ for τ clipped to [0, 1] (Flash & Hogan
    1985; :func:`mp_gym.policies._rotations.minimum_jerk`)."""
    from mp_gym.policies._rotations import minimum_jerk as polynomial

    return polynomial(tau)[0]


def move_duration(env: PandaReach, start: np.ndarray, goal: np.ndarray) -> float:
    """The demonstrator's move duration (s) from ``start`` to ``goal`` (3,) positions.

    A minimum-jerk move of distance d in T peaks at 1.875 d / T (Flash & Hogan 1985); T is
    chosen so that the peak is :data:`PLAN_SPEED_FRACTION` of ``env.speed_limit``, and at
    least :data:`MIN_MOVE_DURATION` (a Fitts-like law: farther goals take longer).
    """
    distance = float(np.linalg.norm(np.asarray(goal, dtype=float) - np.asarray(start)))
    peak = PLAN_SPEED_FRACTION * env.unwrapped.speed_limit
    return max(MIN_MOVE_DURATION, MIN_JERK_PEAK_SPEED * distance / peak)


def demonstrate(
    env: PandaReach,
    context: np.ndarray | None = None,
    *,
    duration: float | None = None,
    rng: np.random.Generator | None = None,
    noise: float = 0.0,
    start: tuple[np.ndarray, np.ndarray] | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Scripted demonstration for a context, sampled at the env's control rate.

    Returns times ``T`` (n,) from 0 to the episode end and poses ``Y`` (n, 7) (position, quat
    wxyz); ``Y[0]`` is ``start`` (position, quaternion), default the home TCP pose (pass
    ``env.target_pose(0)`` after a reset with start noise). The move lasts ``duration``
    (default :func:`move_duration` of the start and goal). With ``noise > 0`` and ``rng`` the
    move duration is
    scaled by 1 ± noise and a smooth lateral bump of about ``noise`` × 5 cm is added (several
    distinct demonstrations per context).
    """
    env = env.unwrapped
    goal_pos, goal_quat = env.goal_pose(context)
    n = env.episode_steps + 1
    times = np.arange(n) * env.dt
    bump = np.zeros(3)
    p0, q0 = (env.home_tcp_pos, env.home_tcp_quat) if start is None else start
    if duration is None:
        duration = move_duration(env, p0, goal_pos)
    if noise > 0:
        rng = rng if rng is not None else np.random.default_rng(0)
        duration = duration * (1.0 + noise * rng.uniform(-1.0, 1.0))
        bump = noise * 0.05 * rng.standard_normal(3)
    s = minimum_jerk(times / duration)
    pos = p0 + s[:, None] * (goal_pos - p0)
    pos += np.sin(np.pi * s)[:, None] ** 2 * bump
    quat = quaternion_slerp(q0, goal_quat, s)  # along the shorter arc
    return times, np.hstack([pos, quat])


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


def run_demonstrator(env: PandaReach, seed: int, *, noise: float = 0.0,
                     context: np.ndarray | None = None) -> dict[str, Any]:
    """Reset with ``seed`` (and ``context`` if given), execute the demonstration, return the
    last step's info."""
    env = env.unwrapped
    env.reset(seed=seed, options=None if context is None else {"context": context})
    rng = np.random.default_rng(seed) if noise > 0 else None
    _, poses = demonstrate(env, rng=rng, noise=noise, start=env.target_pose(0))
    info, _ = execute(env, poses)
    return info


def make_demo_set(n_contexts: int = 10, demos_per_context: int = 3) -> dict[str, np.ndarray]:
    """The recorded demonstration set ``assets/demos/panda_reach.npz`` (deterministic).

    Arrays: ``T`` (n,), ``Y`` (N, n, 7) commanded poses, ``Y_measured`` (N, n, 7) executed TCP
    poses, ``contexts`` (N, 4), ``context_index`` (N,), ``seeds`` (N,), ``success`` (N,), with
    N = n_contexts × demos_per_context; training seeds only (:mod:`mp_gym.envs.protocol`): the
    contexts are those of ``reset(seed=c)`` for c < n_contexts, and every demo resets with its
    own training seed (randomised start noise) at its context; demo 0 of each context is
    noise-free, the others have noise 0.1 (duration ±10 %, bump ~5 mm).
    """
    from mp_gym.envs._demo_tools import append_demo, canonical_quaternions
    from mp_gym.envs.panda_reach import PandaReach
    from mp_gym.envs.protocol import train_seeds

    env = PandaReach()
    keys = ("Y", "Y_measured", "contexts", "context_index", "seeds", "success")
    arrays: dict[str, list] = {k: [] for k in keys}
    times = None
    seeds = iter(train_seeds(n_contexts * (demos_per_context + 1)))
    for c in range(n_contexts):
        env.reset(seed=next(seeds))
        context = env.context.copy()
        for k in range(demos_per_context):
            episode_seed = next(seeds)
            env.reset(seed=episode_seed, options={"context": context})
            rng = np.random.default_rng(10_000 * c + k)
            times, poses = demonstrate(env, rng=rng, noise=0.0 if k == 0 else 0.1,
                                       start=env.target_pose(0))
            info, measured = execute(env, poses)
            poses = poses.copy()  # the sign convention of every shipped set
            poses[:, 3:] = canonical_quaternions(poses[:, 3:])
            append_demo(arrays, Y=poses, Y_measured=measured, contexts=context,
                        context_index=c, seeds=episode_seed, success=bool(info["is_success"]))
    env.close()
    return {"T": times, **{k: np.array(v) for k, v in arrays.items()}}
