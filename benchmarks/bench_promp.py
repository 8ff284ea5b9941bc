"""Time ProMP EM imitation and conditioning, mp_gym next to movement-primitives 0.9.1.

Data: 100 seeded demonstrations of 101 steps, 1 and 7 dimensions, 50 weights per dimension.
Prints medians, the speed-up ratios and the largest differences of the learned mean and
covariance, and writes ``benchmarks/results/bench_promp.json``.

The old library's 7-dimension EM takes about half a minute per run: the full run times it once
(all iterations); ``--quick`` times one of its EM iterations and scales by the number of
iterations both libraries need (they run the same updates, so they stop at the same one).

Usage: ``python benchmarks/bench_promp.py [--quick]``
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _timing import median_seconds, report

from mp_gym.policies import ProMP

N_DEMOS, N_STEPS, N_WEIGHTS = 100, 101, 50


def demos(n_dims: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    T = np.linspace(0.0, 1.0, N_STEPS)
    amp = rng.uniform(0.5, 1.5, (N_DEMOS, 1, n_dims))
    noise = 0.01 * rng.standard_normal((N_DEMOS, N_STEPS, n_dims)).cumsum(axis=1)
    return T, amp * np.sin(np.pi * T)[None, :, None] + noise


def repeat_call(condition, y: np.ndarray, n_calls: int) -> None:
    """Call ``condition(y, t=0.5)`` ``n_calls`` times, dropping each result as a user would
    (keeping all of them measured page faults of fresh memory, not the conditioning)."""
    for _ in range(n_calls):
        condition(y, t=0.5)


def median_time(fn, repeats: int) -> float:
    """Median wall time of ``fn()`` over ``repeats`` runs (no warm-up)."""
    return median_seconds(fn, repeats, warmup=0)


def run_case(n_dims: int, OldProMP, repeats: int, quick: bool, rows: list) -> dict:
    """Time one dimension count; append table rows; return the JSON record."""
    T, Ys = demos(n_dims)
    Ts = np.tile(T, (N_DEMOS, 1))
    ours = ProMP(n_dims, N_WEIGHTS).imitate(T, Ys)
    t_ours = median_time(lambda: ProMP(n_dims, N_WEIGHTS).imitate(T, Ys), repeats)
    case: dict[str, object] = {"em_mp_gym_s": t_ours, "em_iterations": ours.n_iter_}
    if OldProMP is not None:
        note = f"median of {repeats} runs"
        if n_dims == 1:
            old = OldProMP(n_dims, N_WEIGHTS)
            old.imitate(Ts, Ys.copy())
            t_old = median_time(
                lambda: OldProMP(n_dims, N_WEIGHTS).imitate(Ts, Ys.copy()), repeats)
        elif not quick:
            note = "one full run"
            old = OldProMP(n_dims, N_WEIGHTS)
            t0 = time.perf_counter()
            old.imitate(Ts, Ys.copy())
            t_old = time.perf_counter() - t0
        else:
            note = f"one EM iteration, scaled to {ours.n_iter_} iterations"
            old = None
            t1 = median_time(lambda: OldProMP(n_dims, N_WEIGHTS).imitate(
                Ts, Ys.copy(), n_iter=1), 1)
            t_old = t1 * ours.n_iter_
        case.update(em_movement_primitives_s=t_old, em_ratio=t_old / t_ours,
                    em_old_timing=note)
        if old is not None:
            case["max_abs_diff_mean"] = float(np.abs(old.weight_mean - ours.weight_mean).max())
            case["max_abs_diff_cov"] = float(np.abs(old.weight_cov - ours.weight_cov).max())
            case["max_abs_cov"] = float(np.abs(old.weight_cov).max())
        rows.append((f"EM imitation, {n_dims} dim(s) [s]", t_old, t_ours, note))
    else:
        rows.append((f"EM imitation, {n_dims} dim(s) [s]", float("nan"), t_ours, ""))
    if n_dims == 7:
        y = ours.mean_trajectory(np.array([0.0, 0.5, 1.0]))[1] + 0.05
        n_calls = 50 if quick else 300
        t_c = median_time(lambda: repeat_call(ours.condition_position, y, n_calls),
                          repeats) / n_calls
        case["condition_mp_gym_s"] = t_c
        if OldProMP is not None:
            old_c = OldProMP(n_dims, N_WEIGHTS).from_weight_distribution(
                ours.weight_mean.copy(), ours.weight_cov.copy())
            t_co = median_time(
                lambda: repeat_call(old_c.condition_position, y, n_calls),
                repeats) / n_calls
            a, b = ours.condition_position(y, t=0.5), old_c.condition_position(y, t=0.5)
            case.update(condition_movement_primitives_s=t_co, condition_ratio=t_co / t_c,
                        condition_max_abs_diff_mean=float(
                            np.abs(a.weight_mean - b.weight_mean).max()),
                        condition_max_abs_diff_cov=float(
                            np.abs(a.weight_cov - b.weight_cov).max()))
            rows.append(("condition_position, 7 dims [ms]", 1e3 * t_co, 1e3 * t_c,
                         f"median of {repeats} x {n_calls} calls"))
    return case


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="few repeats (smoke run)")
    args = parser.parse_args()
    try:
        from movement_primitives.promp import ProMP as OldProMP
    except ImportError:
        OldProMP = None
        print("movement-primitives is not installed: timing mp_gym only "
              "(pip install movement-primitives==0.9.1)")
    repeats = 3 if args.quick else 7
    results: dict[str, object] = {"quick": args.quick, "python": platform.python_version(),
                                  "load_average_before": list(os.getloadavg()),
                                  "n_demos": N_DEMOS, "n_steps": N_STEPS,
                                  "n_weights_per_dim": N_WEIGHTS, "cases": {}}
    rows: list = []
    for n_dims in (1, 7):
        results["cases"][f"{n_dims}d"] = run_case(  # type: ignore[index]
            n_dims, OldProMP, repeats, args.quick, rows)

    print(f"{'case':36s} {'movement-primitives':>20s} {'mp_gym':>12s} {'ratio':>8s}  note")
    for name, old_t, new_t, note in rows:
        print(f"{name:36s} {old_t:20.4g} {new_t:12.4g} {old_t / new_t:8.1f}  {note}")
    for key, case in results["cases"].items():  # type: ignore[union-attr]
        if "max_abs_diff_mean" in case:
            print(f"{key}: max |mean diff| = {case['max_abs_diff_mean']:.2e}, max |cov diff| = "
                  f"{case['max_abs_diff_cov']:.2e} (max |cov| = {case['max_abs_cov']:.2e})")
    results["load_average_after"] = list(os.getloadavg())
    print("load average after the run (1, 5, 15 min): "
          + ", ".join(f"{v:.2f}" for v in results["load_average_after"])  # type: ignore[union-attr]
          + " on", os.cpu_count(), "cores (other processes slow both libraries)")
    report("bench_promp", results)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
