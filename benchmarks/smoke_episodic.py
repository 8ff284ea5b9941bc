"""Smoke measurement of the episodic envs (not a test).

1. imitation-only success (θ = 0, per-context mode) over 20 seeded held-out contexts
   (``reset(seed=5000 + i)``) per task;
2. ``optimize`` per context (budget ≤ 100 episodes) on up to 3 PandaReach contexts that
   failed; when none failed, on 3 contexts started from a broken θ (duration scale
   ``--broken-duration``, default 1.8: the DMP still converges when the 0.5 s hold is judged,
   so θ0 fails on all 3), once over the full θ and once over goal + duration;
   plus up to 3 failed contexts of the other tasks;
3. PandaReach episodes per second: closed loop (``env.step`` per control step), fast path (one
   episode, and ``evaluate`` batches of 16 with 1 and 2 threads), and the raw physics of the same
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

from mp_gym.episodic import EpisodicFactory
from mp_gym.evaluators import SerialEvaluator
from mp_gym.optimize import optimize

TASKS = ("mp_gym/PandaReach-v0", "mp_gym/DualPandaPanelRotate-v0", "mp_gym/PandaBoxPush-v0")


def refine(factory: EpisodicFactory, context: np.ndarray, budget: int, seed: int,
           theta0: np.ndarray | None = None) -> dict:
    """CMA-ES on one context; the best θ re-run once."""
    env = factory.probe()
    with SerialEvaluator(factory, theta_size=env.theta_size) as evaluator:
        res = optimize(evaluator, factory.space, context[None], budget=budget, seed=seed,
                       target_success=1.0, progress=False, theta0=theta0)
    _, info = env.run_episode(res.theta, context)
    return {"episodes": int(res.n_episodes), "success": bool(info["is_success"]),
            "stop": res.stop_reason}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--budget", type=int, default=100)
    parser.add_argument("--contexts", type=int, default=20)
    parser.add_argument("--repeats", type=int, default=15)
    parser.add_argument("--broken-duration", type=float, default=1.8)
    parser.add_argument("--json", default=None)
    args = parser.parse_args()
    out: dict = {"imitation": {}, "cmaes": []}
    failures: dict[str, list] = {}
    for env_id in TASKS:
        env = EpisodicFactory(env_id).make_env()
        zero = np.zeros(env.theta_size)
        contexts = [env.reset(seed=5000 + i)[0] for i in range(args.contexts)]
        ok = [bool(env.run_episode(zero, c)[1]["is_success"]) for c in contexts]
        out["imitation"][env_id] = f"{sum(ok)}/{len(ok)}"
        failures[env_id] = [(i, contexts[i]) for i, good in enumerate(ok) if not good][:3]
        print(f"{env_id}: imitation success {sum(ok)}/{len(ok)}")
        env.close()
    reach = "mp_gym/PandaReach-v0"
    for env_id in TASKS:
        for i, context in failures[env_id]:
            row = {"task": env_id, "context": i, **refine(EpisodicFactory(env_id), context,
                                                          args.budget, seed=i)}
            out["cmaes"].append(row)
            print("CMA-ES:", row)
    if not failures[reach]:
        env = EpisodicFactory(reach).make_env()
        contexts = [env.reset(seed=5000 + i)[0] for i in range(3)]
        for learn in (("weights", "goal", "duration"), ("goal", "duration")):
            factory = EpisodicFactory(reach, kwargs={"learn": learn})
            probe = factory.probe()
            theta0 = np.zeros(probe.theta_size)
            theta0[-1] = np.log(args.broken_duration)
            for i, context in enumerate(contexts):
                broken = probe.run_episode(theta0, context)[1]["is_success"]
                row = {"task": reach, "start": f"duration x{args.broken_duration}",
                       "learn": "+".join(learn), "context": i, "start_success": bool(broken),
                       **refine(factory, context, args.budget, seed=i, theta0=theta0)}
                out["cmaes"].append(row)
                print("CMA-ES:", row)
    env = EpisodicFactory(reach).make_env()
    zero = np.zeros(env.theta_size)
    contexts = np.array([env.reset(seed=5000 + i)[0] for i in range(16)])
    timing = {}
    for execution in ("closed_loop", "fast"):
        times = []
        for _ in range(args.repeats):
            t = time.perf_counter()
            env.run_episode(zero, contexts[0], execution=execution)
            times.append(time.perf_counter() - t)
        timing[execution] = 1.0 / statistics.median(times)
    threaded = EpisodicFactory(reach, kwargs={"n_threads": 2}).make_env()
    zeros = np.zeros((len(contexts), env.theta_size))
    for name, target in (("fast_batch_1thread", env), ("fast_batch_2threads", threaded)):
        times = []
        for _ in range(3):
            t = time.perf_counter()
            target.evaluate(zeros, contexts)
            times.append(time.perf_counter() - t)
        timing[name] = len(contexts) / statistics.median(times)
    inner = env.env
    n = inner.episode_steps * inner.frame_skip
    times = []
    for _ in range(args.repeats):
        inner.reset(options={"context": contexts[0]})
        t = time.perf_counter()
        for _ in range(n):
            mujoco.mj_step(inner.model, inner.data)
        times.append(time.perf_counter() - t)
    timing["raw_physics"] = 1.0 / statistics.median(times)
    for key, value in timing.items():
        print(f"{key:20s} {value:7.1f} episodes/s  ({value / timing['raw_physics']:.2f} x raw)")
    out["episodes_per_second"] = timing
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(out, fh, indent=2)


if __name__ == "__main__":
    main()
