"""Cost of ``env.step`` of every mp_gym environment versus the raw physics of the same model.

For each env, one seeded random-action rollout is timed step by step; then the same model is
reset to the same initial state and the recorded per-step ctrl vectors are replayed with
``mujoco.mj_step(model, data, nstep=frame_skip)`` (the raw physics of that step, without
controller, observation or reward). Gymnasium's ``Pusher-v5`` and ``Reacher-v5`` are measured the
same way in the same run. Figures are medians over repeats of the mean time per step.

Run ``python benchmarks/bench_env_step.py`` (``--quick`` for a smoke run); results go to
``benchmarks/results/bench_env_step.json``.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import time
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")

import gymnasium as gym
import mujoco
import numpy as np

import mp_gym  # noqa: F401  (registers the ids)

RESULTS = Path(__file__).resolve().parent / "results" / "bench_env_step.json"
PEERS = ("Pusher-v5", "Reacher-v5")


def _physics(env: gym.Env) -> tuple[mujoco.MjModel, mujoco.MjData, int]:
    base = env.unwrapped
    return base.model, base.data, int(base.frame_skip)


def _time_rollout(env: gym.Env, n_steps: int, seed: int) -> tuple[float, np.ndarray, np.ndarray]:
    """Mean seconds per env.step over n_steps (resets not timed), ctrl after each step."""
    rng = np.random.default_rng(seed)
    space = env.action_space
    actions = rng.uniform(space.low, space.high, size=(n_steps, *space.shape)) * 0.5
    model, data, _ = _physics(env)
    env.reset(seed=seed)
    size = mujoco.mj_stateSize(model, mujoco.mjtState.mjSTATE_INTEGRATION)
    start = np.zeros(size)
    mujoco.mj_getState(model, data, start, mujoco.mjtState.mjSTATE_INTEGRATION)
    ctrls = np.zeros((n_steps, model.nu))
    total = 0.0
    done_steps = 0
    for k in range(n_steps):
        t0 = time.perf_counter()
        _, _, terminated, truncated, _ = env.step(actions[k])
        total += time.perf_counter() - t0
        ctrls[k] = data.ctrl
        done_steps += 1
        if terminated or truncated:
            break
    return total / done_steps, start, ctrls[:done_steps]


def _time_raw(env: gym.Env, start: np.ndarray, ctrls: np.ndarray) -> float:
    """Mean seconds of mj_step(nstep=frame_skip) replaying the recorded ctrl."""
    model, data, frame_skip = _physics(env)
    mujoco.mj_setState(model, data, start, mujoco.mjtState.mjSTATE_INTEGRATION)
    mujoco.mj_forward(model, data)
    t0 = time.perf_counter()
    for ctrl in ctrls:
        data.ctrl[:] = ctrl
        mujoco.mj_step(model, data, nstep=frame_skip)
    return (time.perf_counter() - t0) / len(ctrls)


def measure(env_id: str, n_steps: int, repeats: int, *, unwrapped: bool = True) -> dict:
    env = gym.make(env_id)
    target = env.unwrapped if unwrapped else env
    step_times, raw_times = [], []
    for r in range(repeats + 1):
        step, start, ctrls = _time_rollout(target, n_steps, seed=r)
        raw = _time_raw(target, start, ctrls)
        if r:  # the first round warms caches up
            step_times.append(step)
            raw_times.append(raw)
    env.close()
    step, raw = statistics.median(step_times), statistics.median(raw_times)
    paired = statistics.median(s / r for s, r in zip(step_times, raw_times, strict=True))
    return {
        "env": env_id if unwrapped else f"{env_id} (gym.make wrappers)",
        "frame_skip": _physics(env)[2],
        "step_us": round(step * 1e6, 2),
        "raw_physics_us": round(raw * 1e6, 2),
        "ratio": round(step / raw, 3),
        "ratio_median_of_pairs": round(paired, 3),  # robust to load changes between repeats
        "steps_per_s": round(1.0 / step),
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="tiny budget (CI smoke run)")
    parser.add_argument("--out", type=Path, default=RESULTS)
    args = parser.parse_args(argv)
    n_steps, repeats = (30, 1) if args.quick else (150, 21)
    ids = sorted(
        i for i in gym.registry
        if i.startswith("mp_gym/") and "-v" in i and i.count("-") == 1
    )
    rows = [measure(i, n_steps, repeats) for i in ids]
    rows.append(measure("mp_gym/PandaReach-v0", n_steps, repeats, unwrapped=False))
    rows += [measure(i, n_steps, repeats) for i in PEERS]
    header = (
        f"{'env':55s} {'fskip':>5s} {'step µs':>9s} {'raw µs':>9s} {'ratio':>6s} {'steps/s':>8s}"
    )
    print(header)
    for row in rows:
        print(
            f"{row['env']:55s} {row['frame_skip']:5d} {row['step_us']:9.1f} "
            f"{row['raw_physics_us']:9.1f} {row['ratio']:6.3f} {row['steps_per_s']:8d}"
        )
    payload = {
        "benchmark": "env.step vs raw mj_step(nstep=frame_skip) replaying the same ctrl",
        "quick": args.quick,
        "n_steps": n_steps,
        "repeats": repeats,
        "machine": {
            "python": platform.python_version(),
            "cpus": os.cpu_count(),
            "mujoco": mujoco.__version__,
            "gymnasium": gym.__version__,
        },
        "results": rows,
    }
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(payload, indent=2) + "\n")
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
