"""CartesianDMP and DualCartesianDMP step cost, mp_gym side by side with movement-primitives.

Protocol: a minimum-jerk pose demonstration over 1 s (the dual one: two hands carrying a
rotating panel), imitated with 10 weights per dimension, then ``step()`` called for 1 s at
dt = 1 ms, once with int_dt = 0.1 ms and once with int_dt = dt; each library's default step
function, and the dual DMP also with a pose coupling term. Medians over repeats of the time
per ``step()`` call, in microseconds.

    python benchmarks/bench_cartesian_step.py            # full run (about a minute)
    python benchmarks/bench_cartesian_step.py --quick    # fewer repeats and old-library steps
"""

from __future__ import annotations

import numpy as np
from _timing import markdown_table, median_seconds, repeat_parser, write_results

from mp_gym.policies import (
    minimum_jerk_pose_trajectory,
    panel_rotation_demo,
    poses_to_transforms,
    relative_pose,
)

DT = 0.001
START = np.array([0.4, 0.0, 0.3, 1.0, 0.0, 0.0, 0.0])
GOAL = np.array([0.6, 0.2, 0.5, 0.8, 0.0, 0.36, 0.48])


def _demo(dual: bool) -> tuple[np.ndarray, np.ndarray]:
    if dual:
        return panel_rotation_demo(0.5, START, GOAL, 1.0, DT)
    return minimum_jerk_pose_trajectory(START, GOAL, 1.0, DT)


def _fit(module, dual: bool, int_dt: float):
    T, Y = _demo(dual)
    cls = module.DualCartesianDMP if dual else module.CartesianDMP
    dmp = cls(execution_time=1.0, dt=DT, n_weights_per_dim=10, int_dt=int_dt)
    dmp.imitate(T, Y)
    return dmp, Y


def _stepper(dmp, y0: np.ndarray, n_steps: int, coupling=None):
    yd0 = np.zeros(len(y0) // 7 * 6)

    def run():
        if hasattr(dmp, "reset"):
            dmp.reset()
        else:  # movement-primitives: restart the clock by hand
            dmp.t = 0.0
            dmp.initialized = False
        y, yd = y0.copy(), yd0.copy()
        for _ in range(n_steps):
            y, yd = dmp.step(y, yd, coupling_term=coupling)

    return run


def _couplings(module, Y):
    desired = poses_to_transforms(relative_pose(Y[0, :7], Y[0, 7:]))
    return module.CouplingTermDualCartesianPose(desired, (1.0, 1.0), c1=5.0, c2=50.0)


def bench(repeats: int, old_module, old_steps: int) -> list[dict]:
    import mp_gym.policies as new_module

    rows = []
    for name, dual in (("CartesianDMP", False), ("DualCartesianDMP", True)):
        for coupled in ((False, True) if dual else (False,)):
            for int_dt in (0.1 * DT, DT):
                row: dict = {"class": name, "coupling": "pose" if coupled else None,
                             "dt_ms": DT * 1e3, "int_dt_ms": int_dt * 1e3}
                dmp, Y = _fit(new_module, dual, int_dt)
                coupling = _couplings(new_module, Y) if coupled else None
                row["mp_gym_us"] = 1e6 / 1000 * median_seconds(
                    _stepper(dmp, Y[0], 1000, coupling), repeats)
                if old_module is not None:
                    old, _ = _fit(old_module, dual, int_dt)
                    old_coupling = _couplings(old_module, Y) if coupled else None
                    row["old_us"] = 1e6 / old_steps * median_seconds(
                        _stepper(old, Y[0], old_steps, old_coupling), max(1, repeats // 2))
                    row["ratio"] = row["old_us"] / row["mp_gym_us"]
                rows.append(row)
                print({k: round(v, 2) if isinstance(v, float) else v for k, v in row.items()},
                      flush=True)
    return rows


def bench_batch(repeats: int) -> dict:
    import mp_gym.policies as new_module

    dmp, _ = _fit(new_module, True, 0.1 * DT)
    rng = np.random.default_rng(0)
    W = dmp.get_weights() + rng.normal(scale=5.0, size=(32, dmp.n_weights))
    out = {"population": 32, "int_dt_ms": 0.1}
    out["open_loop_ms"] = 1e3 * median_seconds(dmp.open_loop, repeats)
    out["batch_ms"] = 1e3 * median_seconds(lambda: dmp.open_loop_batch(W), repeats)
    out["batch_2threads_ms"] = 1e3 * median_seconds(
        lambda: dmp.open_loop_batch(W, n_threads=2), repeats)
    print({k: round(v, 2) if isinstance(v, float) else v for k, v in out.items()}, flush=True)
    return out


def main() -> None:
    parser = repeat_parser(__doc__, "fewer repeats and old steps")
    args = parser.parse_args()
    try:
        import movement_primitives.dmp as old_module
    except ImportError:
        old_module = None
        print("movement-primitives is not installed: mp_gym figures only")
    repeats = args.repeats or (3 if args.quick else 15)
    old_steps = 100 if args.quick else 300
    rows = bench(repeats, old_module, old_steps)
    batch = bench_batch(repeats)
    path = write_results("bench_cartesian_step", {
        "protocol": __doc__.split("\n\n")[1], "repeats": repeats,
        "old_steps_per_repeat": old_steps, "steps": rows, "dual_open_loop": batch})
    header = ["class", "coupling", "int_dt (ms)", "mp_gym (µs/step)"]
    if old_module is not None:
        header += ["movement-primitives (µs/step)", "speed-up"]
    table = []
    for r in rows:
        line = [r["class"], r["coupling"] or "-", f"{r['int_dt_ms']:g}", f"{r['mp_gym_us']:.1f}"]
        if old_module is not None:
            line += [f"{r['old_us']:.0f}", f"{r['ratio']:.0f}×"]
        table.append(line)
    print()
    print(markdown_table(header, table))
    print(f"\nresults written to {path}")


if __name__ == "__main__":
    main()
