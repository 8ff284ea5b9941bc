"""Episodes per second of the episodic env against the raw physics of the same episode.

One PandaReach episode (CartesianDMP imitation, θ = 0, per-context mode; 150 control steps ×
10 physics steps = 1500 ``mj_step``) is run

- ``closed_loop``: ``env.step`` of the step-based task per control step;
- ``batch``: the batch path, ``EpisodicMPEnv.run_episode`` with ``execution="fast"``
  (primitive rollout, then ``MPGymEnv.run_targets``: the control steps in compiled code, the
  reward terms vectorised once per episode);
- ``run_targets``: the step-based env alone, ``reset`` + ``run_targets`` of the episode's poses;
- ``fast_batch_1thread`` / ``fast_batch_2threads``: ``EpisodicMPEnv.evaluate`` on a batch of
  held-out contexts with ``n_threads`` 1 and 2;
- ``pool_1worker`` / ``pool_2workers``: :class:`mp_gym.evaluators.ProcessPoolEvaluator` (model
  loaded once per worker) on the same batch;

against ``raw_physics``: the episode's servo commands (sampled at the end of every control
step and held over its 10 physics steps) replayed with ``mujoco.rollout`` (compiled, one core,
no controller, observation or reward), timed in the same run. The single-episode figures and,
separately, the batch figures are timed round-robin (the same load for all), medians over
repeats (a batch: its wall time). Ratios are episodes per second over the raw-physics episodes
per second of one core, and the batch path over the closed loop.

Run ``python benchmarks/bench_episodes.py`` (``--quick`` for a smoke run); results go to
``benchmarks/results/bench_episodes.json``.
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

import mujoco
import mujoco.rollout
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _timing import interleaved_medians, write_results

from mp_gym.episodic import EpisodicFactory
from mp_gym.evaluators import ProcessPoolEvaluator
from mp_gym.pipeline import held_out_contexts

ENV_ID = "mp_gym/PandaReach-v0"


def raw_physics_episode(env: Any, context: np.ndarray) -> Callable[[], None]:
    """A function that replays the servo commands of one episode with ``mujoco.rollout`` from
    the episode's initial state (the raw physics cost)."""
    inner = env.env
    poses = env.pose_trajectory(np.zeros(env.theta_size), context)
    inner.reset(options={"context": context})
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    state0 = np.zeros((1, mujoco.mj_stateSize(inner.model, spec)))
    mujoco.mj_getState(inner.model, inner.data, state0[0], spec)
    ctrl = []
    for k in range(1, poses.shape[0]):  # the servo commands at the end of every control step
        inner.run_targets(poses[k:k + 1], env.task_spec.gripper)
        ctrl.append(inner.data.ctrl.copy())
    ctrl = np.repeat(np.array(ctrl), inner.frame_skip, axis=0)[None]  # (1, nstep, nu)
    out = np.zeros((1, ctrl.shape[1], state0.shape[1]))
    sim = mujoco.MjData(inner.model)
    models, nstep = [inner.model], ctrl.shape[1]

    def run() -> None:
        mujoco.rollout.rollout(models, [sim], state0, ctrl, nstep=nstep, state=out,
                               skip_checks=True)

    run()
    if not np.all(np.isfinite(out)):
        raise RuntimeError("the replayed episode diverged")
    return run


def run_targets_episode(env: Any, context: np.ndarray) -> Callable[[], None]:
    """``reset`` + ``run_targets`` of the step-based env with the episode's poses."""
    inner = env.env
    poses = env.pose_trajectory(np.zeros(env.theta_size), context)[1:]
    gripper = env._gripper(np.zeros(env.theta_size), context)

    def run() -> None:
        inner.reset(options={"context": context})
        inner.run_targets(poses, gripper)

    return run


def main(argv: list[str] | None = None) -> dict[str, Any]:
    """Run the benchmark, print the table, write the JSON; returns the results."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--quick", action="store_true", help="few repeats (smoke run)")
    args = parser.parse_args(argv)
    repeats, batch_repeats, n_batch = (3, 1, 4) if args.quick else (21, 5, 32)
    load_before = os.getloadavg()[0]
    factory = EpisodicFactory(ENV_ID)
    env = factory.make_env()
    contexts, _ = held_out_contexts(ENV_ID, n_batch)
    theta = np.zeros(env.theta_size)
    thetas = np.zeros((n_batch, env.theta_size))
    seeds = np.arange(n_batch)
    env.evaluate(thetas, contexts)  # imitate (and cache) every context's primitive first
    raw = raw_physics_episode(env, contexts[0])
    single = interleaved_medians({
        "raw_physics": raw,
        "closed_loop": lambda: env.run_episode(theta, contexts[0], execution="closed_loop"),
        "batch": lambda: env.run_episode(theta, contexts[0], execution="fast"),
        "run_targets": run_targets_episode(env, contexts[0]),
    }, repeats)
    rates = {name: 1.0 / seconds for name, seconds in single.items()}
    threaded = EpisodicFactory(ENV_ID, kwargs={"n_threads": 2}).make_env()
    pools = {n: ProcessPoolEvaluator(factory, n, theta_size=factory.theta_size,
                                     context_check=factory.check_contexts) for n in (1, 2)}
    try:
        batches = interleaved_medians({
            "fast_batch_1thread": lambda: env.evaluate(thetas, contexts),
            "fast_batch_2threads": lambda: threaded.evaluate(thetas, contexts),
            "pool_1worker": lambda: pools[1].evaluate(thetas, contexts, seeds),
            "pool_2workers": lambda: pools[2].evaluate(thetas, contexts, seeds),
        }, batch_repeats)
    finally:
        for pool in pools.values():
            pool.close()
    rates.update({name: n_batch / seconds for name, seconds in batches.items()})
    env.close()
    threaded.close()
    inner = env.env
    n_physics = inner.episode_steps * inner.frame_skip
    ratios = {name: rate / rates["raw_physics"] for name, rate in rates.items()}
    print(f"{ENV_ID}: {inner.episode_steps} control steps x {inner.frame_skip} = {n_physics} "
          f"mj_step per episode; raw physics {1e6 / rates['raw_physics'] / n_physics:.1f} µs per "
          f"mj_step; {os.cpu_count()} CPUs; load average {load_before:.2f} before, "
          f"{os.getloadavg()[0]:.2f} after (other jobs compete for the cores)")
    print("| execution | episodes/s | × raw physics (one core) |")
    print("|---|---|---|")
    for name, rate in rates.items():
        print(f"| {name} | {rate:.1f} | {ratios[name]:.2f} |")
    batch_vs_closed = rates["batch"] / rates["closed_loop"]
    print(f"batch path: {ratios['batch']:.2f}x raw physics (target >= 0.9), "
          f"{batch_vs_closed:.2f}x the closed loop (target >= 1.25); run_targets alone "
          f"{ratios['run_targets']:.2f}x raw physics")
    print(f"pool scaling 2 vs 1 worker: {rates['pool_2workers'] / rates['pool_1worker']:.2f}x; "
          f"threads 2 vs 1: {rates['fast_batch_2threads'] / rates['fast_batch_1thread']:.2f}x")
    results = {"env_id": ENV_ID, "quick": args.quick, "repeats": repeats,
               "batch_repeats": batch_repeats, "batch_size": n_batch,
               "physics_steps_per_episode": n_physics, "episodes_per_second": rates,
               "ratio_to_raw_physics": ratios, "batch_over_closed_loop": batch_vs_closed,
               "median_seconds": {**single, **batches},
               "pool_scaling": rates["pool_2workers"] / rates["pool_1worker"],
               "thread_scaling": rates["fast_batch_2threads"] / rates["fast_batch_1thread"],
               "load_average": {"before": load_before, "after": os.getloadavg()[0]}}
    path = write_results("bench_episodes", results)
    print(f"wrote {path}")
    return results


if __name__ == "__main__":
    main()
