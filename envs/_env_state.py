"""Pickling support of :class:`~mp_gym.envs._base.MPGymEnv` (kept apart to keep the base small).

An env is pickled as its constructor arguments, the RNG state, MuJoCo's integration state and
the episode bookkeeping (controller targets and references included); unpickling rebuilds the
env and restores all of it, so a clone continues bit-identically.
"""

from __future__ import annotations

from typing import Any

import mujoco
import numpy as np

__all__ = ["env_state", "restore_env_state"]


def env_state(env: Any) -> dict[str, Any]:
    """The picklable state of an env."""
    size = mujoco.mj_stateSize(env.model, mujoco.mjtState.mjSTATE_INTEGRATION)
    state = np.zeros(size)
    mujoco.mj_getState(env.model, env.data, state, mujoco.mjtState.mjSTATE_INTEGRATION)
    episode = None
    if not getattr(env, "_needs_reset", True):
        episode = {
            "step_count": env._step_count,
            "hold": env._hold,
            "success_any": env._success_any,
            "prev_action": env._prev_action.copy(),
            "allowed": env._allowed.copy(),
            "last_obs": env._last_obs.copy(),
            "safety": env._safety.copy(),
            "previous_quaternions": env._kernel.previous_quaternions(),
            "targets": [env.controller.target(a) for a in range(env.n_arms)],
            "references": [env.controller._kernel.reference_state(a) for a in range(env.n_arms)],
        }
    return {
        "kwargs": env._init_kwargs,
        "np_random": env._np_random.bit_generator.state if env._np_random else None,
        "mj_state": state,
        "context": env.context.copy(),
        "episode": episode,
        "tcp": env._tcp.copy(),
        "obs": env._obs.copy(),
    }


def restore_env_state(env: Any, state: dict[str, Any]) -> None:
    """Rebuild ``env`` (an instance created by pickle) from :func:`env_state` output."""
    env._init_kwargs = dict(state["kwargs"])
    env.__init__(**state["kwargs"])  # type: ignore[misc]
    if state["np_random"] is not None:
        env._np_random = np.random.Generator(np.random.PCG64())
        env._np_random.bit_generator.state = state["np_random"]
    # Task attributes derived from the context are rebuilt by _reset_task; the physics
    # state it writes is then overwritten by the saved one. Tasks with other per-episode
    # Python state extend __getstate__/__setstate__.
    env.context = state["context"]
    if state["episode"] is not None:
        env._reset_task()
    mujoco.mj_setState(
        env.model, env.data, state["mj_state"], mujoco.mjtState.mjSTATE_INTEGRATION
    )
    mujoco.mj_forward(env.model, env.data)
    env._tcp[:] = state["tcp"]
    env._obs[:] = state["obs"]
    episode = state["episode"]
    if episode is not None:
        env._step_count = episode["step_count"]
        env._hold = episode["hold"]
        env._success_any = episode["success_any"]
        env._prev_action[:] = episode["prev_action"]
        env._allowed[:] = episode["allowed"]  # shared with the env kernel
        env._last_obs = episode["last_obs"].copy()
        env._safety[:] = episode["safety"]
        env._kernel.set_previous_quaternions(episode["previous_quaternions"])
        for a, ((pos, quat), q) in enumerate(
            zip(episode["targets"], episode["references"], strict=True)
        ):
            env.controller.set_target(a, pos, quat)
            env.controller._kernel.set_reference_state(a, *q)  # q_ref, velocity, acceleration
        env._needs_reset = False
        env._after_observe()
