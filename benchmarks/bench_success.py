"""Held-out success of the demonstrator, the contextual imitation and CMA-ES, per task (#11).

Protocol (:mod:`mp_gym.envs.protocol`): the held-out contexts are those of the evaluation
seeds 10000… (``mp_gym.pipeline.held_out_contexts``; the panel at the unseen widths
0.35 / 0.45 m); demonstrations and the contexts that contextual CMA-ES trains on come from
training seeds < 10000. Every episode runs with randomised physics (each context's physics
drawn from its own seed, ``mp_gym.envs.protocol.context_seed``, the same for the
demonstrator, the imitation and the refined policy).

Per task:

- ``demonstrator``: the scripted demonstrator on every held-out context;
- ``imitation``: the contextual primitive at θ = 0 (PandaReach: one imitated demonstration
  whose goal follows the context; the panel: one per direction; the box push: the nearest of
  28 reference demonstrations moved to the context; pick-and-place and the door: a ridge
  regression context -> trajectory over the 30 recorded training demonstrations), with the
  error margin: the median of final error / tolerance per success metric (and the further
  ``success_*`` rates a task reports, e.g. the pick's 5 and 7 cm);
- ``cmaes_contextual``: one shared θ refined by CMA-ES on training contexts (4 per
  candidate, ``--budget`` episodes), then evaluated on the held-out contexts;
- ``cmaes_per_context``: CMA-ES from the imitation on each held-out context where it failed
  (``--per-context-budget`` episodes each, stopping at the first success).

    python benchmarks/bench_success.py --n 100 --budget 200 --per-context-budget 60
    python benchmarks/bench_success.py --quick         # 10 contexts, tiny budgets
    python benchmarks/bench_success.py --tasks mp_gym/PandaPickPlace-v0 \
        --env-kwargs '{"position_tolerance": 0.01}'     # a task option on every run
"""

from __future__ import annotations

import argparse
import importlib
import json
import time

import gymnasium as gym
import numpy as np
from _timing import markdown_table, write_results

import mp_gym  # noqa: F401  (registers the ids)
from mp_gym.envs.demonstrator_success import DEMONSTRATORS
from mp_gym.envs.protocol import context_seed, error_margin
from mp_gym.pipeline import _factory, held_out_contexts, make_evaluator, refine
from mp_gym.specs import task_spec

TASKS = {
    "mp_gym/PandaReach-v0": {},
    "mp_gym/PandaBoxPush-v0": {},
    "mp_gym/DualPandaPanelRotate-v0": {"widths": "test"},
    "mp_gym/PandaPickPlace-v0": {},
    "mp_gym/PandaDoorOpen-v0": {},
}


def _tolerances(env_id: str, env_kwargs: dict | None = None) -> dict[str, float]:
    """Success tolerances read from the built env (never copied)."""
    env = gym.make(env_id, **(env_kwargs or {}))
    try:
        return task_spec(env_id).success_tolerances(env)
    finally:
        env.close()


def demonstrator(env_id: str, contexts: np.ndarray, env_kwargs: dict) -> dict:
    module, name = DEMONSTRATORS[env_id].split(":")
    run = getattr(importlib.import_module(module), name)
    env = gym.make(env_id, **env_kwargs).unwrapped
    infos = [run(env, context_seed(c), context=c) for c in contexts]
    env.close()
    return _summary(infos, _tolerances(env_id, env_kwargs))


def _summary(infos: list[dict], tolerances: dict[str, float]) -> dict:
    successes = np.array([bool(i.get("is_success", False)) for i in infos])
    # further success criteria a task reports (PandaPickPlace: success_5cm, success_7cm)
    extra = {k: float(np.mean([bool(i[k]) for i in infos])) for k in sorted(infos[0])
             if k.startswith("success_") and k != "success_any" and all(k in i for i in infos)}
    return {"success": float(successes.mean()), "successes": successes.tolist(),
            "error_margin": error_margin(infos, tolerances), **extra}


def imitation(env_id: str, contexts: np.ndarray, thetas: np.ndarray | None, workers: int,
              env_kwargs: dict | None = None) -> dict:
    factory = _factory(env_id, None, "contextual", ("weights", "goal", "duration"),
                       env_kwargs=env_kwargs)
    if thetas is None:
        thetas = np.zeros((len(contexts), factory.theta_size))
    with make_evaluator(factory, "pool", workers) as runner:
        result = runner.evaluate(thetas, contexts, np.arange(len(contexts)))
    return _summary(result.infos, _tolerances(env_id, env_kwargs))


def per_context(env_id: str, contexts: np.ndarray, failed: np.ndarray, budget: int,
                workers: int, max_refined: int | None = None,
                env_kwargs: dict | None = None) -> dict:
    runs = []
    for i in np.flatnonzero(failed)[:max_refined]:
        result = refine(env_id, mode="contextual", context=contexts[i], budget=budget,
                        target_success=1.0, seed=int(i), evaluator="pool", n_workers=workers,
                        progress=False, env_kwargs=env_kwargs)
        runs.append({"context": int(i), "success": bool(result.best_success_rate == 1.0),
                     "episodes": int(result.n_episodes)})
    return {"budget_per_context": budget, "refined": runs, "n_failed": int(failed.sum()),
            "n_fixed": sum(r["success"] for r in runs),
            "episodes_total": sum(r["episodes"] for r in runs)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="10 contexts, tiny budgets")
    parser.add_argument("--n", type=int, default=100, help="held-out contexts per task")
    parser.add_argument("--budget", type=int, default=200, help="contextual CMA-ES episodes")
    parser.add_argument("--per-context-budget", type=int, default=60)
    parser.add_argument("--tasks", nargs="*", default=list(TASKS), help="task ids")
    parser.add_argument("--workers", type=int, default=2, help="process-pool size")
    parser.add_argument("--name", default=None, help="results file name")
    parser.add_argument("--max-refined", type=int, default=None,
                        help="refine at most this many failed contexts per task (CPU)")
    parser.add_argument("--env-kwargs", type=json.loads, default={},
                        help='JSON options of the step-based tasks, e.g. '
                             '\'{"position_tolerance": 0.01}\' (every run of every task)')
    parser.add_argument("--merge", action="store_true",
                        help="keep the other tasks of an existing results file")
    args = parser.parse_args()
    n = 10 if args.quick else args.n
    budget, per_budget = (128, 10) if args.quick else (args.budget, args.per_context_budget)
    rows, results = [], {}
    for env_id in args.tasks:
        start = time.perf_counter()
        env_kwargs = {**TASKS.get(env_id, {}), **args.env_kwargs}
        contexts, seeds = held_out_contexts(env_id, n, env_kwargs=env_kwargs)
        demo = demonstrator(env_id, contexts, env_kwargs)
        imit = imitation(env_id, contexts, None, args.workers, args.env_kwargs)
        print(env_id, "demonstrator", demo["success"], "imitation", imit["success"],
              imit["error_margin"], flush=True)
        refined = refine(env_id, mode="contextual", n_contexts=4, budget=budget,
                         target_success=None, seed=0, evaluator="pool", n_workers=args.workers,
                         progress=False, env_kwargs=args.env_kwargs or None)
        after = imitation(env_id, contexts, np.tile(refined.mean_theta, (n, 1)), args.workers,
                          args.env_kwargs)
        failed = ~np.array(imit["successes"])
        pc = per_context(env_id, contexts, failed, per_budget, args.workers, args.max_refined,
                         args.env_kwargs or None)
        # contexts beyond --max-refined count as not fixed
        per_context_success = (n - failed.sum() + pc["n_fixed"]) / n
        results[env_id] = {
            "held_out_seeds": [int(seeds[0]), int(seeds[-1])], "env_kwargs": env_kwargs,
            "demonstrator": demo, "imitation": imit,
            "cmaes_contextual": {"budget": budget, "episodes": int(refined.n_episodes),
                                 **after},
            "cmaes_per_context": {**pc, "success": float(per_context_success)},
            "seconds": time.perf_counter() - start,
        }
        margin = ", ".join(f"{k} {v:.2f}" for k, v in imit["error_margin"].items())
        rows.append([env_id, f"{100 * demo['success']:.0f} %", f"{100 * imit['success']:.0f} %",
                     margin, f"{100 * after['success']:.0f} % ({refined.n_episodes})",
                     f"{100 * per_context_success:.0f} % (+{pc['episodes_total']})"])
        print(rows[-1], f"{time.perf_counter() - start:.0f} s", flush=True)
    name = args.name or ("bench_success" + ("_quick" if args.quick else ""))
    if args.merge:
        from pathlib import Path

        old = Path(__file__).parent / "results" / f"{name}.json"
        if old.is_file():
            previous = json.loads(old.read_text()).get("tasks", {})
            results = {**{k: v for k, v in previous.items() if k not in results}, **results}
    path = write_results(name, {"n_contexts": n, "contextual_budget": budget,
                                "per_context_budget": per_budget, "tasks": results})
    print(markdown_table(["task", "demonstrator", "imitation (held out)",
                          "error margin (median error / tolerance)",
                          "CMA-ES contextual (episodes)", "CMA-ES per failed context"], rows))
    print(f"results written to {path}")


if __name__ == "__main__":
    main()
