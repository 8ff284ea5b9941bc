"""Smoke measurement of the episodic PandaReach env (not a test).

1. imitation-only success (θ = 0, per-context mode) over 20 seeded held-out contexts
   (``reset(seed=5000 + i)``);
2. ``optimize`` per context (budget ≤ 100 episodes) on up to 3 contexts that failed;
3. episodes per second: closed loop (``env.step`` per control step), fast path (one episode,
   and ``evaluate`` batches of 16 with 1 and 2 threads), and the raw physics of the same
   episode (episode_steps × frame_skip × ``mj_step`` on one core); medians of repeats.

Run: ``python benchmarks/smoke_episodic.py [--budget 100] [--json out.json]``.
"""

from __future__ import annotations

import argparse
import json
import statistics
import time

import mujoco
import numpy as np

from mp_gym.episodic import EpisodeFactory
from mp_gym.evaluators import SerialEvaluator
from mp_gym.optimize import optimize


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--budget", type=int, default=100)
    parser.add_argument("--contexts", type=int, default=20)
    parser.add_argument("--repeats", type=int, default=15)
    parser.add_argument("--json", default=None)
    args = parser.parse_args()
    factory = EpisodeFactory("mp_gym/PandaReach-v0")
    env = factory.make_env()
    zero = np.zeros(env.theta_size)
    contexts = [env.reset(seed=5000 + i)[0] for i in range(args.contexts)]
    results = [env.run_episode(zero, c) for c in contexts]
    success = [bool(info["is_success"]) for _, info in results]
    print(f"imitation success: {sum(success)}/{len(success)}")
    failed = [i for i, ok in enumerate(success) if not ok][:3]
    theta0 = None
    if not failed:  # nothing to fix: start CMA-ES from a broken θ (twice the duration)
        failed = [0, 1, 2]
        theta0 = zero.copy()
        theta0[env.theta_names.index("log_duration_scale")] = env.action_space.high[-1]
        broken = [env.run_episode(theta0, contexts[i])[1]["is_success"] for i in failed]
        print(f"no imitation failure; CMA-ES starts from 2x duration (success {broken})")
    fixes = []
    with SerialEvaluator(factory, theta_size=env.theta_size) as evaluator:
        for i in failed:
            res = optimize(evaluator, factory.space, contexts[i][None], budget=args.budget,
                           seed=i, target_success=1.0, progress=False,
                           theta0=theta0)
            _, info = env.run_episode(res.theta, contexts[i])
            fixes.append({"context": i, "episodes": int(res.n_episodes),
                          "success": bool(info["is_success"]),
                          "position_error": float(info["position_error"])})
            print("CMA-ES:", fixes[-1])
    timing = {}
    c = contexts[0]
    for execution in ("closed_loop", "fast"):
        times = []
        for _ in range(args.repeats):
            t = time.perf_counter()
            env.run_episode(zero, c, execution=execution)
            times.append(time.perf_counter() - t)
        timing[execution] = 1.0 / statistics.median(times)
    batch = np.array(contexts[:16])
    zeros = np.zeros((len(batch), env.theta_size))
    threaded = factory.make_env()
    threaded.n_threads = 2
    for name, target in (("fast_batch_1thread", env), ("fast_batch_2threads", threaded)):
        times = []
        for _ in range(3):
            t = time.perf_counter()
            target.evaluate(zeros, batch)
            times.append(time.perf_counter() - t)
        timing[name] = len(batch) / statistics.median(times)
    inner = env.env
    n = inner.episode_steps * inner.frame_skip
    times = []
    for _ in range(args.repeats):
        inner.reset(options={"context": c})
        t = time.perf_counter()
        for _ in range(n):
            mujoco.mj_step(inner.model, inner.data)
        times.append(time.perf_counter() - t)
    timing["raw_physics"] = 1.0 / statistics.median(times)
    for key, value in timing.items():
        print(f"{key:20s} {value:7.1f} episodes/s  ({value / timing['raw_physics']:.2f} x raw)")
    out = {"imitation_success": sum(success), "n_contexts": len(success),
           "cmaes": fixes, "episodes_per_second": timing}
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(out, fh, indent=2)


if __name__ == "__main__":
    main()
