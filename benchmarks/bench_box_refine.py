"""PandaBoxPush: held-out imitation, then a per-context search where it fails (#11), cheaply.

``bench_success.py`` refines each failed context with its own process pool, whose workers
re-run the reference demonstrations; on a loaded machine that costs minutes per context.
This script runs the same protocol in ``--jobs`` long-lived processes, each with one
episodic env (references computed once): on held-out context i (evaluation seed 10000 + i,
randomised physics) the contextual imitation (θ = 0) runs; where it fails, up to ``--draws``
θ are drawn from the initial search distribution of per-context CMA-ES,
N(0, diag(search_stdevs²)) (the task's search scales; one CMA-ES generation is 21 such
draws), clipped to the θ bounds, stopping at the first success. A success is a
deterministic episode (θ and the context fix it), so the found θ reproduces it.

    python benchmarks/bench_box_refine.py --n 100 --draws 21 --jobs 3
    python benchmarks/bench_box_refine.py --n 100 --draws 60 --jobs 3 --resume  # more draws

Writes ``results/bench_box_refine.jsonl`` (one line per context, as it goes) and
``results/bench_box_refine.json`` (summary).
"""

from __future__ import annotations

import argparse
import json
import multiprocessing as mp
from pathlib import Path

import numpy as np

ID = "mp_gym/PandaBoxPush-v0"
RESULTS = Path(__file__).parent / "results"


def _work(job: int, jobs: int, n: int, draws: int, out: str,
          previous: dict[int, dict] | None = None) -> None:
    from mp_gym.episodic import make_episodic
    from mp_gym.pipeline import held_out_contexts

    contexts, seeds = held_out_contexts(ID, n)
    env = make_episodic(ID, mode="contextual").unwrapped
    stdevs = np.asarray(env.search_stdevs)
    low, high = env.action_space.low, env.action_space.high
    for i in range(job, n, jobs):
        c = contexts[i]
        rng = np.random.default_rng(i)
        row = (previous or {}).get(i)
        if row is not None and (row["success"] or row["episodes"] >= draws):
            continue  # kept as it was
        if row is None:
            _, info = env.run_episode(np.zeros(env.theta_size), c)
            row = {"index": i, "seed": int(seeds[i]), "imitation": bool(info["is_success"]),
                   "imitation_position_error": float(info["position_error"]),
                   "imitation_angle_error": float(info["angle_error"]), "episodes": 0}
        else:  # continue the same draws (the generator's stream) after the previous ones
            rng.standard_normal((row["episodes"], stdevs.size))
        success = row["imitation"]
        while not success and row["episodes"] < draws:
            theta = np.clip(stdevs * rng.standard_normal(stdevs.size), low, high)
            _, info = env.run_episode(theta, c)
            row["episodes"] += 1
            success = bool(info["is_success"])
        row.update(success=success, position_error=float(info["position_error"]),
                   angle_error=float(info["angle_error"]))
        with open(out, "a") as f:
            f.write(json.dumps(row) + "\n")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--n", type=int, default=100)
    parser.add_argument("--draws", type=int, default=21, help="θ draws per failed context")
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--resume", action="store_true",
                        help="keep the contexts of the .jsonl already solved or at --draws; "
                             "continue the others' draws (the same as one run with --draws)")
    args = parser.parse_args()
    from mp_gym.envs._box_push_scene import POS_TOL, YAW_TOL

    out = RESULTS / "bench_box_refine.jsonl"
    previous = None
    if args.resume:
        previous = {r["index"]: r for r in map(json.loads, out.read_text().splitlines())}
        kept = [r for r in previous.values() if r["success"] or r["episodes"] >= args.draws]
        out.write_text("".join(json.dumps(r) + "\n" for r in kept))
    else:
        out.unlink(missing_ok=True)
    procs = [mp.Process(target=_work, args=(j, args.jobs, args.n, args.draws, str(out),
                                            previous)) for j in range(args.jobs)]
    for p in procs:
        p.start()
    for p in procs:
        p.join()
    rows = sorted((json.loads(line) for line in out.read_text().splitlines()),
                  key=lambda r: r["index"])
    summary = {"task": ID, "n_contexts": len(rows), "draws_per_failed_context": args.draws,
               "imitation_success": float(np.mean([r["imitation"] for r in rows])),
               "success_after_search": float(np.mean([r["success"] for r in rows])),
               "episodes_total": int(sum(r["episodes"] for r in rows)),
               "n_failed": int(sum(not r["imitation"] for r in rows)),
               "n_fixed": int(sum(r["success"] and not r["imitation"] for r in rows)),
               "imitation_error_margin": {  # median final error / tolerance
                   "position_error": float(np.median([r["imitation_position_error"]
                                                      for r in rows]) / POS_TOL),
                   "angle_error": float(np.median([r["imitation_angle_error"]
                                                   for r in rows]) / YAW_TOL)}}
    (RESULTS / "bench_box_refine.json").write_text(json.dumps(summary, indent=1) + "\n")
    print(json.dumps(summary, indent=1))


if __name__ == "__main__":
    main()
