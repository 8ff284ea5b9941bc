"""DMP step cost, mp_gym side by side with movement-primitives in one run.

Protocol of the movement_primitives JOSS paper: a minimum-jerk trajectory from 0 to 1 in N
dimensions over 1 s, a DMP with M weights per dimension fitted by ``imitate``, then 1000
``step()`` calls at dt = 1 ms; Euler with int_dt = 0.1 dt, and RK4. Also ``open_loop`` and a
batched open loop over a population of 64 weight vectors.

    python benchmarks/bench_dmp_step.py            # full run (about 2-3 minutes)
    python benchmarks/bench_dmp_step.py --quick    # fewer configurations and repeats
"""

from __future__ import annotations

import numpy as np
from _timing import (
    interleaved_medians,
    markdown_table,
    median_seconds,
    repeat_parser,
    write_results,
)

from mp_gym.policies import DMP, generate_minimum_jerk

DT = 0.001
N_STEPS = 1000
OLD_STEP_FUNCTIONS = ("rk4-cython", "euler-cython", "rk4", "euler")


def _fit(cls, n_dims: int, n_weights: int, int_dt: float):
    X, _, _ = generate_minimum_jerk(np.zeros(n_dims), np.ones(n_dims), 1.0, DT)
    T = np.linspace(0.0, 1.0, len(X))
    dmp = cls(n_dims, execution_time=1.0, dt=DT, n_weights_per_dim=n_weights, int_dt=int_dt)
    dmp.imitate(T, X)
    return dmp


def _stepper(dmp, n_dims: int, step_function: str, n_steps: int = N_STEPS):
    y0 = np.zeros(n_dims)

    def run():
        dmp.reset()
        y, yd = y0, y0
        for _ in range(n_steps):
            y, yd = dmp.step(y, yd, step_function=step_function)

    return run


def bench_steps(configs, repeats: int, old_module, old_python: bool) -> list[dict]:
    rows = []
    for n_dims, n_weights in configs:
        fns = {}
        for integrator in ("rk4", "euler"):
            dmp = _fit(DMP, n_dims, n_weights, 0.1 * DT)
            fns[f"mp_gym_{integrator}_ms"] = _stepper(dmp, n_dims, integrator)
        if old_module is not None:
            for name in OLD_STEP_FUNCTIONS:
                if not old_python and name in ("rk4", "euler"):
                    continue
                old = _fit(old_module.DMP, n_dims, n_weights, 0.1 * DT)
                fns[f"old_{name}_ms"] = _stepper(old, n_dims, name)
        medians = interleaved_medians(fns, repeats)
        row: dict = {"n_dims": n_dims, "n_weights_per_dim": n_weights,
                     **{k: 1e3 * v for k, v in medians.items()}}
        if old_module is not None:
            fastest = min(v for k, v in row.items() if k.startswith("old_"))
            row["old_fastest_ms"] = fastest
            row["ratio_rk4_vs_old_fastest"] = fastest / row["mp_gym_rk4_ms"]
            row["ratio_euler_vs_old_euler_cython"] = (
                row["old_euler-cython_ms"] / row["mp_gym_euler_ms"])
        rows.append(row)
        print({k: round(v, 3) if isinstance(v, float) else v for k, v in row.items()},
              flush=True)
    return rows


def bench_open_loop(repeats: int, old_module) -> dict:
    n_dims, n_weights, population = 6, 30, 64
    dmp = _fit(DMP, n_dims, n_weights, 0.1 * DT)
    rng = np.random.default_rng(0)
    W = dmp.get_weights() + rng.normal(scale=5.0, size=(population, dmp.n_weights))
    out = {"n_dims": n_dims, "n_weights_per_dim": n_weights, "population": population}
    out["mp_gym_open_loop_rk4_ms"] = 1e3 * median_seconds(
        lambda: dmp.open_loop(step_function="rk4"), repeats)
    out["mp_gym_batch_rk4_ms"] = 1e3 * median_seconds(
        lambda: dmp.open_loop_batch(W, step_function="rk4"), repeats)
    out["mp_gym_batch_rk4_2threads_ms"] = 1e3 * median_seconds(
        lambda: dmp.open_loop_batch(W, step_function="rk4", n_threads=2), repeats)

    def serial_population():
        for w in W:
            dmp.set_weights(w)
            dmp.open_loop(step_function="rk4")

    out["mp_gym_population_loop_rk4_ms"] = 1e3 * median_seconds(serial_population, repeats)
    if old_module is not None:
        old = _fit(old_module.DMP, n_dims, n_weights, 0.1 * DT)
        out["old_open_loop_rk4-cython_ms"] = 1e3 * median_seconds(
            lambda: old.open_loop(step_function="rk4-cython"), max(1, repeats // 2))
        out["old_population_rk4-cython_ms"] = out["old_open_loop_rk4-cython_ms"] * population
        out["ratio_open_loop"] = out["old_open_loop_rk4-cython_ms"] / out["mp_gym_open_loop_rk4_ms"]
        out["ratio_batch_vs_old_population"] = (
            out["old_population_rk4-cython_ms"] / out["mp_gym_batch_rk4_ms"])
    print({k: round(v, 3) if isinstance(v, float) else v for k, v in out.items()}, flush=True)
    return out


def main() -> None:
    parser = repeat_parser(__doc__, "fewer configurations and repeats")
    parser.add_argument("--no-old-python", action="store_true",
                        help="skip the old library's pure-Python step functions")
    args = parser.parse_args()
    try:
        import movement_primitives.dmp as old_module
    except ImportError:
        old_module = None
        print("movement-primitives is not installed: mp_gym figures only")
    configs = ([(3, 10), (50, 60)] if args.quick
               else [(n, m) for n in (3, 6, 15, 50) for m in (10, 30, 60)])
    repeats = args.repeats or (3 if args.quick else 9)
    steps = bench_steps(configs, repeats, old_module, not args.no_old_python)
    open_loop = bench_open_loop(repeats, old_module)
    path = write_results("bench_dmp_step", {"protocol": __doc__.split("\n\n")[1],
                                            "repeats": repeats, "steps_1000": steps,
                                            "open_loop": open_loop})
    if old_module is not None:
        print()
        print(markdown_table(
            ["N", "M", "mp_gym RK4 (ms)", "mp_gym Euler (ms)", "old fastest (ms)",
             "old euler-cython (ms)", "RK4 speed-up", "Euler speed-up"],
            [[r["n_dims"], r["n_weights_per_dim"], f"{r['mp_gym_rk4_ms']:.2f}",
              f"{r['mp_gym_euler_ms']:.2f}", f"{r['old_fastest_ms']:.1f}",
              f"{r['old_euler-cython_ms']:.1f}", f"{r['ratio_rk4_vs_old_fastest']:.0f}×",
              f"{r['ratio_euler_vs_old_euler_cython']:.0f}×"] for r in steps]))
    print(f"\nresults written to {path}")


if __name__ == "__main__":
    main()
