"""Open loop against replanning at the same CMA-ES budget: held-out success and episodes/s.

Per task (the randomised PandaBoxPush and DualPandaPanelRotate, the panel at the unseen widths
0.35 / 0.45 m) and per variant (the ProDMP open loop, and the same ProDMP re-planned from the
measured TCP state every 25 control steps, the ``-Replan`` ids):

- ``imitation``: held-out success at θ = 0 (contexts of the evaluation seeds 10000…, randomised
  physics per context);
- ``cmaes``: one shared θ refined by CMA-ES on training contexts (4 per candidate, ``--budget``
  episodes, seed 0, the success-aligned objective, θ = ``--learn``: by default the goal
  offsets and the duration, 13 entries per arm pair: 11 candidates a generation, so a small
  budget is several generations; with the weights one generation of PandaBoxPush's 367-entry
  θ is 84 episodes), then evaluated on the same held-out contexts;
- ``episodes_per_s``: one process, θ = 0 on ``--timing-contexts`` held-out contexts, the
  variants timed round-robin (medians over ``--repeats``), and their ratio;
- ``gap_closed``: (success replanning − success open loop) / (1 − success open loop) after
  CMA-ES (#17's bar: ≥ 0.5 on PandaBoxPush).

    python benchmarks/bench_replanning.py --n 30 --budget 176
    python benchmarks/bench_replanning.py --quick        # 4 contexts, one generation
    python benchmarks/bench_replanning.py --sweep 10 25 50 100 200 --n 30   # θ = 0, PandaBoxPush

``--sweep K…`` instead measures θ = 0 of the ProDMP on held-out PandaBoxPush contexts for each
``replan_every`` (200 = the open loop): success, the median final box position error and the
median jump of the reference at the replans (measured TCP against the previous segment's
reference: the controller's tracking lag that replanning from the measured state adopts).
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from _timing import interleaved_medians, markdown_table, write_results

import mp_gym  # noqa: F401  (registers the ids)
from mp_gym.episodic import make_episodic
from mp_gym.pipeline import evaluate, held_out_contexts, refine

TASKS = {
    "mp_gym/PandaBoxPush-v0": ({}, ("ProDMP", "ProDMP-Replan")),
    "mp_gym/DualPandaPanelRotate-v0": ({"widths": "test"}, ("DualProDMP", "DualProDMP-Replan")),
}


def _success(env_id: str, primitive: str, theta: np.ndarray | None, contexts: np.ndarray,
             workers: int, learn: tuple[str, ...]) -> dict:
    report = evaluate(env_id, theta, primitive=primitive, contexts=contexts, learn=learn,
                      evaluator="pool" if workers > 1 else "serial", n_workers=workers,
                      objective="success")
    return {"success": float(report.success_rate), "successes": report.successes.tolist()}


def _throughput(env_id: str, variants: tuple[str, ...], contexts: np.ndarray,
                repeats: int) -> dict:
    envs = {p: make_episodic(env_id, p) for p in variants}

    def runner(env: object) -> object:
        zero = np.zeros(env.theta_size)
        return lambda: [env.run_episode(zero, c) for c in contexts]

    seconds = interleaved_medians({p: runner(e) for p, e in envs.items()}, repeats)
    for env in envs.values():
        env.close()
    rate = {p: len(contexts) / s for p, s in seconds.items()}
    return {"episodes_per_s": rate, "ratio_replan_to_open": rate[variants[1]] / rate[variants[0]]}


def sweep(every: list[int], n: int) -> dict:
    """θ = 0 of the ProDMP on ``n`` held-out PandaBoxPush contexts for each replan_every."""
    env_id = "mp_gym/PandaBoxPush-v0"
    contexts, seeds = held_out_contexts(env_id, n)
    out = {"held_out_seeds": [int(seeds[0]), int(seeds[-1])], "replan_every": {}}
    for k in every:
        env = make_episodic(env_id, "ProDMP", replan_every=k)
        zero = np.zeros(env.theta_size)
        infos = [env.run_episode(zero, c, return_trajectory=True)[1] for c in contexts]
        env.close()
        jumps = [np.linalg.norm(i["trajectory"]["replans"]["start_pose"][..., :3]
                                - i["trajectory"]["replans"]["previous_pose"][..., :3], axis=-1)
                 for i in infos if i["trajectory"]["replans"]["step"].size]
        out["replan_every"][str(k)] = {
            "success": float(np.mean([i["is_success"] for i in infos])),
            "median_position_error": float(np.median([i["position_error"] for i in infos])),
            "median_jump_m": float(np.median(np.concatenate(jumps))) if jumps else 0.0}
        print(k, out["replan_every"][str(k)], flush=True)
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="4 contexts, one generation")
    parser.add_argument("--n", type=int, default=30, help="held-out contexts per task")
    parser.add_argument("--budget", type=int, default=176, help="CMA-ES episodes per variant")
    parser.add_argument("--learn", nargs="+", default=["goal", "duration"],
                        choices=["weights", "goal", "duration"], help="θ parts CMA-ES refines")
    parser.add_argument("--tasks", nargs="*", default=list(TASKS), help="task ids")
    parser.add_argument("--workers", type=int, default=2, help="process-pool size")
    parser.add_argument("--timing-contexts", type=int, default=3)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--name", default="bench_replanning", help="results file name")
    parser.add_argument("--sweep", nargs="+", type=int, default=None, metavar="K",
                        help="only the θ = 0 replan_every sweep on PandaBoxPush")
    args = parser.parse_args()
    if args.sweep:
        path = write_results(args.name + "_sweep", sweep(args.sweep, args.n))
        print("wrote", path)
        return
    n, budget = (4, 44) if args.quick else (args.n, args.budget)
    learn = tuple(args.learn)
    results, rows = {}, []
    for env_id in args.tasks:
        env_kwargs, variants = TASKS[env_id]
        contexts, seeds = held_out_contexts(env_id, n, env_kwargs=env_kwargs)
        task = {"held_out_seeds": [int(seeds[0]), int(seeds[-1])], "env_kwargs": env_kwargs,
                "budget": budget, "learn": list(learn), "variants": {}}
        for primitive in variants:
            start = time.perf_counter()
            before = _success(env_id, primitive, None, contexts, args.workers, learn)
            refined = refine(env_id, primitive=primitive, learn=learn, n_contexts=4,
                             budget=budget,
                             target_success=None, seed=0,
                             evaluator="pool" if args.workers > 1 else "serial",
                             n_workers=args.workers, progress=False)
            after = _success(env_id, primitive, np.asarray(refined.mean_theta), contexts,
                             args.workers, learn)
            task["variants"][primitive] = {
                "imitation": before, "cmaes": {**after, "episodes": int(refined.n_episodes)},
                "seconds": time.perf_counter() - start}
            print(env_id, primitive, "imitation", before["success"], "cmaes",
                  after["success"], flush=True)
        open_loop, replan = (task["variants"][p]["cmaes"]["success"] for p in variants)
        task["gap_closed"] = (replan - open_loop) / (1.0 - open_loop) if open_loop < 1 else None
        task["timing"] = _throughput(env_id, variants, contexts[: args.timing_contexts],
                                     args.repeats)
        results[env_id] = task
        for primitive in variants:
            v = task["variants"][primitive]
            rows.append([env_id.split("/")[1], primitive, f"{v['imitation']['success']:.0%}",
                         f"{v['cmaes']['success']:.0%} ({v['cmaes']['episodes']} ep.)",
                         f"{task['timing']['episodes_per_s'][primitive]:.2f}"])
        print(env_id, "gap closed", task["gap_closed"], task["timing"], flush=True)
    table = markdown_table(["task", "variant", "imitation (held out)", "after CMA-ES (held out)",
                            "episodes/s (1 process)"], rows)
    print(table)
    path = write_results(args.name, {"n_contexts": n, "budget": budget, "results": results,
                                     "table": table})
    print("wrote", path)


if __name__ == "__main__":
    main()
