"""Where ``env.step`` of PandaPickPlace / PandaDoorOpen spends its time, against raw physics.

Replays ``MPGymEnv.step``'s body piece by piece on the unwrapped env (the same calls in the
same order, so the rollout is the real one): the compiled kernel step (controller + physics,
``_kernel.step``), the task observation (``_task_obs``), the task hooks (``_step_terms``:
grasp monitor, success, reward terms, metrics) and the shared tail (``_finish_step``: hold
counter, reward sum, info). Then the recorded ctrl is replayed with
``mujoco.mj_step(nstep=frame_skip)`` from the same start state, as
``benchmarks/bench_env_step.py`` does. Medians over rollouts of the mean µs per step.

    python benchmarks/bench_step_breakdown.py [--rollouts 8] [ids ...]
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

os.environ.setdefault("MUJOCO_GL", "egl")

import gymnasium as gym
import mujoco
import numpy as np
from _timing import write_results

import mp_gym  # noqa: F401  (registers the ids)

PARTS = ("kernel", "task_obs", "task_hooks", "shared_tail", "raw_physics")


def rollout(env, seed: int, n_steps: int) -> dict[str, float]:
    """Mean seconds per step of every part over one seeded random-action rollout."""
    rng = np.random.default_rng(seed)
    space = env.action_space
    actions = rng.uniform(space.low, space.high, size=(n_steps, *space.shape)) * 0.5
    env.reset(seed=seed)
    model, data = env.model, env.data
    kind = mujoco.mjtState.mjSTATE_INTEGRATION
    start = np.zeros(mujoco.mj_stateSize(model, kind))
    mujoco.mj_getState(model, data, start, kind)
    total = dict.fromkeys(PARTS, 0.0)
    ctrls = []
    clock = time.perf_counter
    for action in actions:
        t0 = clock()
        flags = env._kernel.step(action)
        t1 = clock()
        env._obs[env._task_slice] = env._task_obs()
        t2 = clock()
        terms = env._step_terms()
        t3 = clock()
        env._finish_step(np.array([flags]), env._kernel.residual()[None], env._safety[None],
                         terms)
        t4 = clock()
        total["kernel"] += t1 - t0
        total["task_obs"] += t2 - t1
        total["task_hooks"] += t3 - t2
        total["shared_tail"] += t4 - t3
        ctrls.append(data.ctrl.copy())
        if env._needs_reset:
            break
    mujoco.mj_setState(model, data, start, kind)
    mujoco.mj_forward(model, data)
    t0 = clock()
    for ctrl in ctrls:
        data.ctrl[:] = ctrl
        mujoco.mj_step(model, data, nstep=env.frame_skip)
    total["raw_physics"] = clock() - t0
    return {k: v / len(ctrls) for k, v in total.items()}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("ids", nargs="*",
                        default=["mp_gym/PandaPickPlace-v0", "mp_gym/PandaDoorOpen-v0"])
    parser.add_argument("--rollouts", type=int, default=8)
    parser.add_argument("--steps", type=int, default=150)
    args = parser.parse_args()
    results = {}
    for env_id in args.ids:
        env = gym.make(env_id).unwrapped
        rows = [rollout(env, seed, args.steps) for seed in range(args.rollouts + 1)][1:]
        env.close()
        med = {k: statistics.median(r[k] for r in rows) * 1e6 for k in PARTS}
        step = sum(med[k] for k in PARTS[:4])
        results[env_id] = {**{f"{k}_us": round(v, 1) for k, v in med.items()},
                           "step_us": round(step, 1),
                           "ratio_step": round(step / med["raw_physics"], 3),
                           "ratio_kernel_only": round(med["kernel"] / med["raw_physics"], 3),
                           "load_average": os.getloadavg()[0]}
        print(env_id, results[env_id], flush=True)
    write_results("bench_step_breakdown", {"rollouts": args.rollouts, "steps": args.steps,
                                           "results": results})


if __name__ == "__main__":
    main()
