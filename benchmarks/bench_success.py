"""Success rates of imitation and CMA-ES refinement over 100 seeded held-out contexts per task.

Two modes, as in issue 6:

- per-context refinement: each held-out context's primitive imitates that context's
  scripted demonstration (θ = 0); contexts where it fails are refined by CMA-ES with at most
  ``--per-context-budget`` episodes (default 300); reported: success before and after, and
  the mean number of episodes to success of the refined contexts;
- one contextual policy: one primitive imitated at a reference context whose start, goal (and
  the panel's coupling) follow the context (the panel: one reference per direction; the box
  push: the nearest of 48 reference demonstrations moved into the target's frame, see
  docs/episodic.md); CMA-ES refines one shared θ on contexts sampled per generation from the
  training distribution (at most ``--contextual-budget`` episodes, default 3000, 4 contexts
  per candidate); the mean of the final search distribution is evaluated on the held-out
  contexts (for the panel: the unseen widths 0.35 / 0.45 m).

Refinement maximises the success-aligned objective with the task's initial standard
deviations per θ entry (``mp_gym.pipeline.refine`` defaults, docs/episodic.md).

    python benchmarks/bench_success.py                 # all three tasks (about 15 minutes)
    python benchmarks/bench_success.py --quick         # 10 contexts, tiny budgets
    python benchmarks/bench_success.py --tasks mp_gym/PandaPickPlace-v0 mp_gym/PandaDoorOpen-v0
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from _timing import markdown_table, write_results

from mp_gym.pipeline import evaluate, held_out_contexts, refine

TASKS = {
    "mp_gym/PandaReach-v0": {},
    "mp_gym/DualPandaPanelRotate-v0": {"widths": "test"},
    "mp_gym/PandaBoxPush-v0": {},
}
# issue 12: pick-and-place (2 cm) and door opening; their rows also report the scripted
# demonstrator on the same held-out contexts and physics (``demonstrator``)
NEW_TASKS = {"mp_gym/PandaPickPlace-v0": {}, "mp_gym/PandaDoorOpen-v0": {}}
TASKS.update(NEW_TASKS)


def demonstrator(env_id: str, contexts: np.ndarray) -> float:
    """Success rate of the task's scripted demonstrator on ``contexts``, with the physics the
    episodic env draws for each context (:func:`mp_gym.envs.protocol.context_seed`)."""
    import importlib

    import gymnasium as gym

    from mp_gym.envs.demonstrator_success import DEMONSTRATORS
    from mp_gym.envs.protocol import context_seed

    module, name = DEMONSTRATORS[env_id].split(":")
    run = getattr(importlib.import_module(module), name)
    env = gym.make(env_id, **NEW_TASKS.get(env_id, {})).unwrapped
    wins = sum(bool(run(env, context_seed(c), {"context": c})["is_success"]) for c in contexts)
    env.close()
    return wins / len(contexts)


def per_context(env_id: str, contexts: np.ndarray, budget: int, evaluator: str) -> dict:
    before = evaluate(env_id, contexts=contexts, evaluator=evaluator)
    refined = []
    for i in np.flatnonzero(~before.successes):
        result = refine(env_id, context=contexts[i], budget=budget, target_success=1.0,
                        seed=int(i), evaluator=evaluator, progress=False)
        refined.append({"context": int(i), "success": result.best_success_rate == 1.0,
                        "episodes": result.n_episodes})
    fixed = [r for r in refined if r["success"]]
    after = (before.successes.sum() + len(fixed)) / len(contexts)
    return {"imitation_success": before.success_rate, "refined_success": float(after),
            "n_refined": len(refined), "n_fixed": len(fixed),
            "mean_episodes_to_success": (float(np.mean([r["episodes"] for r in fixed]))
                                         if fixed else None),
            "refined": refined}


def contextual(env_id: str, contexts: np.ndarray, budget: int, evaluator: str) -> dict:
    before = evaluate(env_id, mode="contextual", contexts=contexts, evaluator=evaluator)
    start = time.perf_counter()
    result = refine(env_id, mode="contextual", n_contexts=4, budget=budget,
                    target_success=None, seed=0, evaluator=evaluator, progress=False)
    after = evaluate(env_id, result.mean_theta, mode="contextual", contexts=contexts,
                     evaluator=evaluator)
    return {"imitation_success": before.success_rate, "refined_success": after.success_rate,
            "episodes": result.n_episodes, "stop_reason": result.stop_reason,
            "train_mean_success_last_generation": result.history[-1].mean_success_rate
            if result.history else None, "seconds": time.perf_counter() - start}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="10 contexts, tiny budgets")
    parser.add_argument("--tasks", nargs="*", default=list(TASKS), help="task ids")
    parser.add_argument("--evaluator", choices=("serial", "pool"), default="pool")
    parser.add_argument("--contextual-budget", type=int, default=None,
                        help="CMA-ES episodes of the contextual policy (default 3000; quick 200)")
    parser.add_argument("--output-name", default=None, help="results file name (no suffix)")
    args = parser.parse_args()
    n = 10 if args.quick else 100
    per_budget, ctx_budget = (30, 200) if args.quick else (300, 3000)
    if args.contextual_budget is not None:
        ctx_budget = args.contextual_budget
    rows, results = [], {}
    for env_id in args.tasks:
        contexts, seeds = held_out_contexts(env_id, n, env_kwargs=TASKS.get(env_id, {}))
        start = time.perf_counter()
        pc = per_context(env_id, contexts, per_budget, args.evaluator)
        cx = contextual(env_id, contexts, ctx_budget, args.evaluator)
        results[env_id] = {"held_out_seeds": [int(seeds[0]), int(seeds[-1])],
                           "per_context": pc, "contextual": cx,
                           "seconds": time.perf_counter() - start}
        if env_id in NEW_TASKS:
            results[env_id]["demonstrator"] = demonstrator(env_id, contexts)
            print(f"{env_id}: demonstrator {100 * results[env_id]['demonstrator']:.0f} %")
        rows.append([env_id, f"{100 * pc['imitation_success']:.0f} %",
                     f"{100 * pc['refined_success']:.0f} %",
                     pc["mean_episodes_to_success"] or "—",
                     f"{100 * cx['imitation_success']:.0f} %",
                     f"{100 * cx['refined_success']:.0f} %", cx["episodes"]])
        print(rows[-1], flush=True)
    name = args.output_name or "bench_success" + ("_quick" if args.quick else "")
    path = write_results(name,
                         {"n_contexts": n, "per_context_budget": per_budget,
                          "contextual_budget": ctx_budget, "tasks": results})
    print(markdown_table(["task", "per-context: imitation", "after CMA-ES",
                          "mean episodes to success", "contextual: imitation",
                          "after CMA-ES", "episodes"], rows))
    print(f"results written to {path}")


if __name__ == "__main__":
    main()
