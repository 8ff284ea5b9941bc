"""Held-out success vs training episodes: CMA-ES, episodic PPO and residual SAC, same start.

All three methods refine one contextual policy of the task's imitated primitive (θ = 0, the
imitation, is where each of them starts) and are scored on the same held-out contexts
(``reset(seed=10000 + i)``, default 50), with the success-aligned objective:

- **CMA-ES** (``pipeline.refine(mode="contextual", objective="success", n_contexts=4,
  target_success=None)``): one shared θ, each candidate scored on 4 contexts sampled per
  generation. A seeded run is deterministic and a resumed run continues bit for bit, so the
  budget points are one run extended with ``resume=True`` (each point is exactly the run
  that budget would give from scratch). Both its best candidate θ and the mean of its search
  distribution are evaluated on the held-out contexts;
- **episodic PPO** (``rl.train_rl(mode="episodic", algo="ppo")``): the policy maps the context
  to θ (in CMA-ES search units, unit noise = CMA-ES's first generation); the held-out success of
  its deterministic policy is read from the run's history rows at the budget points;
- **residual SAC** (``rl.train_rl(mode="residual", algo="sac")``): a bounded residual on the
  primitive's Cartesian set-points at every control step (``residual_position`` m per step and
  axis, default 0.01; in the deadline setting also a larger bound); budget = episodes × control
  steps per episode (50 Hz). SAC updates after every step (about 7 ms per step), so its budget
  is capped far below the episodic methods'.

Two settings per task: ``default`` (the task as shipped: the imitation already succeeds, the
question is whether refinement keeps it) and ``deadline`` (a shortened episode the
demonstrated speed misses: the imitation succeeds 0 %; a duration scale of 0.8 would reach
100 % / 95 %, so refinement has to find something).

Wall times include the held-out evaluations (CMA-ES: two per budget point; PPO and SAC: one
per history row); ``train_s`` of CMA-ES excludes them. "episodes to 90 %" is the first
evaluation at ≥ 90 % held-out success: for CMA-ES among the budget points, for PPO and SAC
among all their history rows (PPO every 128 episodes, SAC every 64).

    python benchmarks/bench_rl.py                                    # everything, one process
    python benchmarks/bench_rl.py --methods cmaes ppo --output a.json &  # or two processes
    python benchmarks/bench_rl.py --methods sac --output b.json
    python benchmarks/bench_rl.py --merge a.json b.json              # -> rl_comparison.*
    python benchmarks/bench_rl.py --quick                            # smoke run (< 2 min)
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path
from typing import Any

from _timing import RESULTS_DIR, machine, markdown_table

from mp_gym.pipeline import HELD_OUT_SEED, evaluate, refine

TASKS = {
    "mp_gym/PandaReach-v0": {"default": {}, "deadline": {"episode_duration": 2.0}},
    "mp_gym/DualPandaPanelRotate-v0": {"default": {}, "deadline": {"episode_duration": 2.9}},
}
METHODS = ("cmaes", "ppo", "sac")
SAC_RESIDUALS = {"default": (0.01,), "deadline": (0.01, 0.03)}
FULL = {"episodic_points": [0, 128, 256, 512, 1024, 2048], "sac_points": [0, 64, 128, 256],
        "n_eval": 50}
QUICK = {"episodic_points": [0, 128], "sac_points": [0, 3], "n_eval": 5}
SUCCESS_THRESHOLD = 0.9
NOTES = """\
Columns are nominal budgets in training episodes; a cell is the evaluation at the end of the
last CMA-ES generation within the budget (PandaReach 64 episodes per generation, the panel
72: its "2048" is 2016 episodes) and the first PPO/SAC evaluation at or after it (PPO
evaluates at the end of a rollout: n_steps episodes). Exact episodes per cell are in the JSON.
"Episodes to ≥ 90 %": 0 means the imitation start already succeeds (it does not mean the
method kept it: read the row). Residual SAC: 200-odd episodes is what fits its ~7-12 ms per
control step; blank cells lie beyond its cap."""


def _short(env_id: str) -> str:
    return env_id.split("/")[-1].removesuffix("-v0")


def run_cmaes(env_id: str, env_kwargs: dict, seed: int, points: list[int], n_eval: int,
              evaluator: str) -> dict[str, Any]:
    """One seeded CMA-ES run extended through the budget points; held-out success of each."""
    start = time.perf_counter()

    def held_out(theta: Any) -> float:
        return evaluate(env_id, theta, mode="contextual", n_contexts=n_eval,
                        first_seed=HELD_OUT_SEED, evaluator=evaluator,
                        env_kwargs=env_kwargs).success_rate

    imitation = held_out(None)
    rows = [{"budget": 0, "episodes": 0, "success_rate": imitation,
             "best_theta_success_rate": imitation, "mean_theta_success_rate": imitation}]
    train_s = 0.0
    with tempfile.TemporaryDirectory() as tmp:
        for budget in points[1:]:
            t = time.perf_counter()
            result = refine(env_id, mode="contextual", objective="success", n_contexts=4,
                            budget=budget, seed=seed, target_success=None,
                            env_kwargs=env_kwargs, output_dir=tmp, resume=True,
                            evaluator=evaluator, progress=False)
            train_s += time.perf_counter() - t
            best, mean = held_out(result.theta), held_out(result.mean_theta)
            rows.append({"budget": budget, "episodes": result.n_episodes,
                         "success_rate": mean, "best_theta_success_rate": best,
                         "mean_theta_success_rate": mean,
                         "train_best_success_rate": result.best_success_rate,
                         "generations": result.n_generations,
                         "sigma": result.history[-1].sigma if result.history else None,
                         "stop_reason": result.stop_reason,
                         "wall_time_s": time.perf_counter() - start})
    return {"rows": rows, "train_s": train_s, "wall_time_s": time.perf_counter() - start}


def run_rl(env_id: str, env_kwargs: dict, seed: int, points: list[int], n_eval: int,
           evaluator: str, algo: str, mode: str, episode_steps: int,
           residual_position: float = 0.01) -> dict[str, Any]:
    """One seeded train_rl run; its history rows at the budget points (in episodes)."""
    from mp_gym.rl import train_rl

    start = time.perf_counter()
    steps = [p * episode_steps for p in points]
    spacing = _gcd([s for s in steps if s > 0])
    result = train_rl(env_id, algo=algo, mode=mode, budget=steps[-1], seed=seed,
                      residual_position=residual_position, eval_every=spacing,
                      n_eval_contexts=n_eval, first_eval_seed=HELD_OUT_SEED,
                      evaluator=evaluator, env_kwargs=env_kwargs, progress=False)
    rows = []
    for budget, s in zip(points, steps, strict=True):
        # the first evaluation at or after the point (PPO evaluates at the end of a rollout)
        row = next((r for r in result.history if r["timesteps"] >= s), None)
        rows.append({"budget": budget, **(row or {"success_rate": None})})
    return {"rows": rows, "history": result.history, "timesteps": result.timesteps,
            "hyperparameters": json.loads(json.dumps(result.config.hyperparameters(),
                                                     default=repr)),
            "config": json.loads(json.dumps(result.config.to_json(), default=repr)),
            "episodes": result.episodes, "episode_steps": episode_steps,
            "wall_time_s": time.perf_counter() - start}


def _gcd(values: list[int]) -> int:
    import math

    out = 0
    for v in values:
        out = math.gcd(out, v)
    return out


def episode_steps(env_id: str, env_kwargs: dict) -> int:
    """Control steps of one episode of the residual env."""
    from mp_gym.rl import RLConfig, make_env

    env = make_env(RLConfig(env_id, algo="sac", mode="residual", env_kwargs=env_kwargs))
    try:
        return int(env.episode_steps)
    finally:
        env.close()


def first_at(rows: list[dict[str, Any]], key: str = "success_rate") -> int | None:
    """Budget (episodes) of the first evaluated row at ≥ 90 % held-out success."""
    for row in rows:
        value = row.get(key)
        if value is not None and value >= SUCCESS_THRESHOLD:
            return int(row["episodes"] if "episodes" in row else row["budget"])
    return None


def _jobs(env_id: str, setting: str, seed: int, methods: list[str], budgets: dict[str, Any],
          evaluator: str) -> list[tuple[str, dict[str, Any], Any]]:
    """(method, extra fields, thunk) of every run of one task × setting × seed."""
    kwargs, points, n_eval = TASKS[env_id][setting], budgets["episodic_points"], budgets["n_eval"]
    jobs: list[tuple[str, dict[str, Any], Any]] = []
    if "cmaes" in methods:
        jobs.append(("cmaes", {}, lambda: run_cmaes(env_id, kwargs, seed, points, n_eval,
                                                    evaluator)))
    if "ppo" in methods:
        jobs.append(("ppo", {}, lambda: run_rl(env_id, kwargs, seed, points, n_eval, evaluator,
                                               "ppo", "episodic", 1)))
    if "sac" in methods:
        steps = episode_steps(env_id, kwargs)
        for residual in SAC_RESIDUALS[setting]:
            jobs.append((f"sac r={residual}", {"residual_position": residual},
                         lambda r=residual: run_rl(env_id, kwargs, seed, budgets["sac_points"],
                                                   n_eval, evaluator, "sac", "residual", steps,
                                                   residual_position=r)))
    return jobs


def run_all(tasks: list[str], settings: list[str], seeds: list[int], methods: list[str],
            budgets: dict[str, Any], evaluator: str,
            on_run: Any = None) -> list[dict[str, Any]]:
    """Every run, in order task × setting × seed × method; prints one line per run and calls
    ``on_run(runs)`` after each (writes the partial results)."""
    runs = []
    for env_id in tasks:
        for setting in settings:
            for seed in seeds:
                for method, extra, job in _jobs(env_id, setting, seed, methods, budgets,
                                                evaluator):
                    run = job()
                    runs.append({"task": env_id, "setting": setting,
                                 "env_kwargs": TASKS[env_id][setting], "seed": seed,
                                 "method": method, **extra, **run})
                    last = run["rows"][-1]
                    print(f"{_short(env_id)} {setting} seed {seed} {method}: "
                          f"{[r['success_rate'] for r in run['rows']]} "
                          f"(final {last.get('episodes', last['budget'])} episodes, "
                          f"{run['wall_time_s']:.0f} s)", flush=True)
                    if on_run is not None:
                        on_run(runs)
    return runs


def _pct(value: float | None) -> str:
    return "—" if value is None else f"{100 * value:.0f} %"


def table(runs: list[dict[str, Any]]) -> str:
    """Markdown: task × setting × method rows; success at each budget point (episodes)."""
    points = sorted({r["budget"] for run in runs for r in run["rows"]})
    header = (["task", "setting", "method", "seed"] + [f"{p} ep" for p in points]
              + ["episodes to ≥ 90 %", "wall time"])
    rows = []
    for run in runs:
        by_budget = {r["budget"]: r for r in run["rows"]}
        variants = ([("CMA-ES mean θ", "mean_theta_success_rate"),
                     ("CMA-ES best θ", "best_theta_success_rate")]
                    if run["method"] == "cmaes" else
                    [("episodic PPO" if run["method"] == "ppo" else
                      f"residual SAC ({1000 * run['residual_position']:.0f} mm)",
                      "success_rate")])
        for name, key in variants:
            cells = [_pct(by_budget[p].get(key)) if p in by_budget else "" for p in points]
            # PPO and SAC: every history row (PPO: every 128 episodes); CMA-ES: the points
            first = first_at(run.get("history") or run["rows"], key)
            rows.append([_short(run["task"]), run["setting"], name, run["seed"], *cells,
                         "—" if first is None else first, f"{run['wall_time_s']:.0f} s"])
    return markdown_table(header, rows)


def write(runs: list[dict[str, Any]], meta: dict[str, Any], output: Path,
          markdown: Path | None) -> None:
    output.parent.mkdir(parents=True, exist_ok=True)
    output.write_text(json.dumps({"machine": machine(), **meta, "runs": runs}, indent=2) + "\n")
    text = table(runs)
    print(text)
    print(f"results written to {output}")
    if markdown is not None:
        markdown.write_text(
            "# Held-out success rate vs training episodes (bench_rl.py)\n\n"
            f"{meta.get('description', '')}\n\n{text}\n\n{NOTES}\n")
        print(f"table written to {markdown}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--tasks", nargs="*", default=list(TASKS), choices=list(TASKS))
    parser.add_argument("--settings", nargs="*", default=["default", "deadline"],
                        choices=["default", "deadline"])
    parser.add_argument("--methods", nargs="*", default=list(METHODS), choices=METHODS)
    parser.add_argument("--seeds", nargs="*", type=int, default=[0])
    parser.add_argument("--evaluator", choices=("serial", "pool"), default="serial")
    parser.add_argument("--quick", action="store_true", help="tiny budgets (smoke run)")
    parser.add_argument("--sac-points", nargs="*", type=int, default=None,
                        help="residual SAC budget points in episodes (default 0 64 128 256)")
    parser.add_argument("--output", type=Path, default=None,
                        help="results JSON (default results/rl_comparison[_quick].json)")
    parser.add_argument("--merge", nargs="*", default=None,
                        help="merge these result files (FILE or FILE:method,method) into "
                             "--output and its table")
    args = parser.parse_args()
    name = "rl_comparison" + ("_quick" if args.quick else "")
    output = args.output or RESULTS_DIR / f"{name}.json"
    markdown = output.with_suffix(".md")
    budgets = dict(QUICK if args.quick else FULL)
    if args.sac_points:
        budgets["sac_points"] = sorted({0, *args.sac_points})
    description = (f"Held-out contexts: seeds {HELD_OUT_SEED}.. ({budgets['n_eval']}); "
                   "one contextual policy; budgets in training episodes (SAC: episodes × "
                   "control steps); CMA-ES: 4 contexts per candidate, seeded run extended "
                   "by resume; wall time includes the held-out evaluations.")
    if args.merge is not None:
        docs, runs = [], []
        for item in args.merge:  # "file.json" or "file.json:cmaes,ppo" (only those methods)
            path, _, only = str(item).partition(":")
            doc = json.loads(Path(path).read_text())
            docs.append(doc)
            keep = set(only.split(",")) if only else set(METHODS)
            runs += [{**run, "source": Path(path).name} for run in doc["runs"]
                     if run["method"].split()[0] in keep]
        order = {(t, s): i for i, (t, s) in enumerate(
            (t, s) for t in TASKS for s in ("default", "deadline"))}
        runs.sort(key=lambda r: (order[(r["task"], r["setting"])], r["seed"],
                                 METHODS.index(r["method"].split()[0])))
        meta = {k: v for k, v in docs[0].items() if k not in ("runs", "machine")}
        meta["merged_from"] = [str(p) for p in args.merge]
        meta["methods"] = sorted({r["method"].split()[0] for r in runs}, key=METHODS.index)
        meta["status"] = "merged"  # the finished runs of each file (a stopped file's too)
        meta["sources_status"] = {str(p): d.get("status") for p, d in zip(args.merge, docs,
                                                                         strict=True)}
        meta["seeds"] = sorted({r["seed"] for r in runs})
        meta["total_wall_time_s"] = sum(r["wall_time_s"] for r in runs)
        write(runs, meta, output, markdown)
        return
    start = time.perf_counter()
    meta = {"description": description, "budgets": budgets, "seeds": args.seeds,
            "methods": args.methods, "evaluator": args.evaluator,
            "held_out_first_seed": HELD_OUT_SEED, "sac_residual_positions": SAC_RESIDUALS}

    def partial(runs: list[dict[str, Any]]) -> None:
        output.parent.mkdir(parents=True, exist_ok=True)
        output.write_text(json.dumps({"machine": machine(), **meta, "status": "running",
                                      "total_wall_time_s": time.perf_counter() - start,
                                      "runs": runs}, indent=2) + "\n")

    runs = run_all(args.tasks, args.settings, args.seeds, args.methods, budgets,
                   args.evaluator, on_run=partial)
    meta.update(status="finished", total_wall_time_s=time.perf_counter() - start)
    write(runs, meta, output, markdown)


if __name__ == "__main__":
    main()
