"""Episodes per second of the episodic env against the raw physics of the same episode.

One PandaReach episode (CartesianDMP imitation at a held-out context, θ = 0; ``episode_steps``
control steps × ``frame_skip`` = 10 physics steps of ``mj_step``) is run

- ``closed_loop``: ``env.step`` of the step-based task per control step;
- ``batch``: the batch path, ``EpisodicMPEnv.run_episode`` with ``execution="fast"``
  (checks, θ → poses by the compiled primitive rollout, ``reset`` of the task, then
  ``MPGymEnv.run_targets``: the control steps in compiled code, the reward terms vectorised
  once per episode);
- ``run_targets``: the step-based env alone, ``reset`` + ``run_targets`` of the episode's poses
  and gripper commands (:meth:`EpisodicMPEnv.pose_trajectory`,
  :meth:`EpisodicMPEnv.gripper_commands`);
- ``fast_batch_1thread`` / ``fast_batch_2threads``: ``EpisodicMPEnv.evaluate`` on a batch of
  held-out contexts with ``n_threads`` 1 and 2;
- ``pool_1worker`` / ``pool_2workers``: :class:`mp_gym.evaluators.ProcessPoolEvaluator` (model
  loaded once per worker) on the same batch;

against ``raw_physics``: the episode's own physics and nothing else. The servo commands the
controller wrote before every physics step of the episode (recorded once with MuJoCo's
``mjcb_control`` callback) are replayed with ``mujoco.rollout`` (compiled, one core) from the
episode's initial state: ``mj_setState`` of the full physics state after the task's reset
(context, randomised physics, home keyframe, ``mj_forward``), then ``episode_steps ×
frame_skip`` ``mj_step``; no reset, no primitive, controller, observation or reward. The
replay reproduces the episode's final state bit for bit (checked every run), so the baseline
does exactly the physics work the env does. ``raw_physics_held`` is the previous baseline,
kept for comparison: the commands sampled at the end of every control step and held over its
physics steps (a slightly different trajectory, same number of ``mj_step``).

The single-episode figures and, separately, the batch figures are timed round-robin (every
repeat runs each variant once, so all see the same load); medians over repeats (a batch: its
wall time). Ratios are episodes per second over the raw-physics episodes per second of one
core, and the batch path over the closed loop. Run ``python benchmarks/bench_episodes.py``
(``--quick`` for a smoke run, ``--single`` for the single-episode rows only); results go to
``benchmarks/results/bench_episodes.json`` (``--out``).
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
from _timing import interleaved_medians, load_average, report

from mp_gym.envs.protocol import context_seed
from mp_gym.episodic import EpisodicFactory
from mp_gym.evaluators import ProcessPoolEvaluator
from mp_gym.pipeline import held_out_contexts

ENV_ID = "mp_gym/PandaReach-v0"


def _episode_inputs(env: Any, context: np.ndarray) -> tuple[np.ndarray, Any]:
    """Pose targets (n_steps, n_arms, 7) and gripper commands of θ = 0 at ``context``."""
    theta = np.zeros(env.theta_size)
    return env.pose_trajectory(theta, context)[1:], env.gripper_commands(theta, context)


def _reset(env: Any, context: np.ndarray) -> None:
    """The reset of the step-based task that ``run_episode`` does (physics fixed per context)."""
    env.env.reset(seed=context_seed(context), options={"context": context})


def raw_physics_episode(env: Any, context: np.ndarray, *, held: bool = False
                        ) -> Callable[[], None]:
    """A function that replays the episode's servo commands with ``mujoco.rollout`` from its
    initial state (the raw physics cost; see the module docstring).

    ``held``: the commands at the end of every control step, held over its physics steps,
    instead of those of every physics step.
    """
    inner = env.env
    poses, gripper = _episode_inputs(env, context)
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    state0 = np.zeros((1, mujoco.mj_stateSize(inner.model, spec)))
    final = np.zeros(state0.shape[1])
    _reset(env, context)
    mujoco.mj_getState(inner.model, inner.data, state0[0], spec)
    if held:
        rows = []
        for k in range(poses.shape[0]):  # one control step at a time: its last command
            inner.run_targets(poses[k:k + 1], gripper if np.ndim(gripper) == 0
                              else gripper[k:k + 1])
            rows.append(inner.data.ctrl.copy())
        ctrl = np.repeat(np.array(rows), inner.frame_skip, axis=0)
    else:
        recorded: list[np.ndarray] = []
        mujoco.set_mjcb_control(lambda m, d: recorded.append(d.ctrl.copy()))
        try:
            inner.run_targets(poses, gripper)
        finally:
            mujoco.set_mjcb_control(None)
        ctrl = np.array(recorded)
    mujoco.mj_getState(inner.model, inner.data, final, spec)
    ctrl = ctrl[None]  # (1, nstep, nu)
    out = np.zeros((1, ctrl.shape[1], state0.shape[1]))
    sim = mujoco.MjData(inner.model)
    models, nstep = [inner.model], ctrl.shape[1]

    def run() -> None:
        mujoco.rollout.rollout(models, [sim], state0, ctrl, nstep=nstep, state=out,
                               skip_checks=True)

    run()
    if not np.all(np.isfinite(out)):
        raise RuntimeError("the replayed episode diverged")
    if not held and not np.array_equal(out[0, -1], final):
        raise RuntimeError("the replay does not reproduce the episode's physics")
    return run


def run_targets_episode(env: Any, context: np.ndarray) -> Callable[[], None]:
    """``reset`` + ``run_targets`` of the step-based env with the episode's poses."""
    poses, gripper = _episode_inputs(env, context)

    def run() -> None:
        _reset(env, context)
        env.env.run_targets(poses, gripper)

    return run


def single_episode_rates(env: Any, context: np.ndarray, repeats: int) -> dict[str, float]:
    """Episodes per second of every single-episode variant, timed round-robin."""
    theta = np.zeros(env.theta_size)
    seconds = interleaved_medians({
        "raw_physics": raw_physics_episode(env, context),
        "raw_physics_held": raw_physics_episode(env, context, held=True),
        "closed_loop": lambda: env.run_episode(theta, context, execution="closed_loop"),
        "batch": lambda: env.run_episode(theta, context, execution="fast"),
        "run_targets": run_targets_episode(env, context),
    }, repeats)
    return {name: 1.0 / value for name, value in seconds.items()}


def batch_rates(factory: Any, env: Any, contexts: np.ndarray, repeats: int
                ) -> dict[str, float]:
    """Episodes per second of ``evaluate`` (1 and 2 threads) and of the process pool."""
    n_batch = contexts.shape[0]
    thetas = np.zeros((n_batch, env.theta_size))
    seeds = np.arange(n_batch)
    threaded = EpisodicFactory(factory.env_id, kwargs={"n_threads": 2}).make_env()
    pools = {n: ProcessPoolEvaluator(factory, n, theta_size=factory.theta_size,
                                     context_check=factory.check_contexts) for n in (1, 2)}
    try:
        seconds = interleaved_medians({
            "fast_batch_1thread": lambda: env.evaluate(thetas, contexts),
            "fast_batch_2threads": lambda: threaded.evaluate(thetas, contexts),
            "pool_1worker": lambda: pools[1].evaluate(thetas, contexts, seeds),
            "pool_2workers": lambda: pools[2].evaluate(thetas, contexts, seeds),
        }, repeats)
    finally:
        for pool in pools.values():
            pool.close()
        threaded.close()
    return {name: n_batch / value for name, value in seconds.items()}


def main(argv: list[str] | None = None) -> dict[str, Any]:
    """Run the benchmark, print the table, write the JSON; returns the results."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--quick", action="store_true", help="few repeats (smoke run)")
    parser.add_argument("--single", action="store_true",
                        help="only the single-episode rows (no batches, no pool)")
    parser.add_argument("--out", default="bench_episodes",
                        help="results: a name in benchmarks/results/ or a path ending in .json "
                        "(default %(default)s)")
    args = parser.parse_args(argv)
    repeats, batch_repeats, n_batch = (3, 1, 4) if args.quick else (21, 5, 32)
    load_before = load_average()
    factory = EpisodicFactory(ENV_ID)
    env = factory.make_env()
    contexts, _ = held_out_contexts(ENV_ID, n_batch)
    env.evaluate(np.zeros((n_batch, env.theta_size)), contexts)  # imitate every context first
    try:
        rates = single_episode_rates(env, contexts[0], repeats)
        if not args.single:
            rates.update(batch_rates(factory, env, contexts, batch_repeats))
    finally:
        env.close()
    inner = env.env
    n_physics = inner.episode_steps * inner.frame_skip
    ratios = {name: rate / rates["raw_physics"] for name, rate in rates.items()}
    print(f"{ENV_ID}: {inner.episode_steps} control steps x {inner.frame_skip} = {n_physics} "
          f"mj_step per episode; raw physics {1e6 / rates['raw_physics'] / n_physics:.1f} µs per "
          f"mj_step; {os.cpu_count()} CPUs; load average {load_before:.2f} before, "
          f"{load_average():.2f} after (other jobs compete for the cores)")
    print("| execution | episodes/s | × raw physics (one core) |")
    print("|---|---|---|")
    for name, rate in rates.items():
        print(f"| {name} | {rate:.1f} | {ratios[name]:.2f} |")
    batch_vs_closed = rates["batch"] / rates["closed_loop"]
    print(f"batch path: {ratios['batch']:.2f}x raw physics (target >= 0.9), "
          f"{batch_vs_closed:.2f}x the closed loop (target >= 1.25); run_targets alone "
          f"{ratios['run_targets']:.2f}x raw physics")
    results = {"env_id": ENV_ID, "quick": args.quick, "repeats": repeats,
               "physics_steps_per_episode": n_physics, "episodes_per_second": rates,
               "ratio_to_raw_physics": ratios, "batch_over_closed_loop": batch_vs_closed,
               "load_average": {"before": load_before, "after": load_average()}}
    if not args.single:
        scaling = {"pool_scaling": rates["pool_2workers"] / rates["pool_1worker"],
                   "thread_scaling": rates["fast_batch_2threads"] / rates["fast_batch_1thread"]}
        print(f"pool scaling 2 vs 1 worker: {scaling['pool_scaling']:.2f}x; threads 2 vs 1: "
              f"{scaling['thread_scaling']:.2f}x")
        results.update(batch_repeats=batch_repeats, batch_size=n_batch, **scaling)
    return report(args.out, results)


if __name__ == "__main__":
    main()
