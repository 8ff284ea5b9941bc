"""Soak test: many episodes across the tasks and evaluators; memory and speed must stay flat.

Batches of ``--batch`` episodes (random θ near the imitation, fresh held-out contexts) run
round-robin over the episodic tasks (PandaReach, PandaBoxPush, DualPandaPanelRotate) and the
evaluators (serial, a 2-worker process pool), until ``--episodes`` episodes ran or
``--time-budget`` seconds passed (``--tasks`` picks the tasks; the first round over all
pairs, which loads the models, is left out of the statistics). After every batch it records the resident memory (RSS) of
this process and of all its pool workers, and the wall time per episode. The report compares
the first and the last 10 % of the batches: mean time per episode of each (task, evaluator)
pair (so the mix is the same in both windows) and the RSS at the end of each window.
The goal: time per episode flat within 5 %, RSS within a few MB.

Run ``python benchmarks/soak.py`` (10,000 episodes) or ``--time-budget 900``; results go to
``benchmarks/results/soak.json``. On a shared machine the load average changes the times;
it is reported alongside.
"""

from __future__ import annotations

import argparse
import itertools
import os
import statistics
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _timing import markdown_table, write_results

from mp_gym.episodic import EpisodeFactory
from mp_gym.evaluators import ProcessPoolEvaluator, SerialEvaluator

TASKS = ("mp_gym/PandaReach-v0", "mp_gym/PandaBoxPush-v0", "mp_gym/DualPandaPanelRotate-v0")


def rss_mb(pid: int | str = "self") -> float:
    """Resident memory of a process in MB (``VmRSS`` of /proc; Linux)."""
    try:
        with open(f"/proc/{pid}/status") as status:
            for line in status:
                if line.startswith("VmRSS:"):
                    return int(line.split()[1]) / 1024.0
    except OSError:
        pass
    return 0.0


def worker_pids(evaluator: Any) -> list[int]:
    backend = getattr(evaluator, "_backend", None)
    processes = getattr(backend, "processes", []) if backend is not None else []
    return [p.pid for p in processes if p is not None and p.pid is not None]


def main(argv: list[str] | None = None) -> dict[str, Any]:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=10_000, help="total episodes")
    parser.add_argument("--time-budget", type=float, default=None,
                        help="stop after this many seconds instead (default: no limit)")
    parser.add_argument("--batch", type=int, default=16, help="episodes per batch")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--tasks", nargs="+", default=list(TASKS), help="episodic task ids")
    parser.add_argument("--warmup-rounds", type=int, default=1,
                        help="rounds over all pairs left out of the statistics")
    parser.add_argument("--context-pool", type=int, default=10_000,
                        help="contexts are those of reset(seed=s), s < this; below 512 the "
                        "per-context imitation cache (512 per env) fills in the warm-up and "
                        "memory must then stay flat")
    args = parser.parse_args(argv)
    rng = np.random.default_rng(args.seed)
    load_before = os.getloadavg()[0]
    factories = {env_id: EpisodeFactory(env_id) for env_id in args.tasks}
    envs = {env_id: f.make_env() for env_id, f in factories.items()}
    evaluators: dict[tuple[str, str], Any] = {}
    for env_id, factory in factories.items():
        options = {"theta_size": factory.theta_size, "context_check": factory.check_contexts}
        evaluators[env_id, "serial"] = SerialEvaluator(factory, **options)
        evaluators[env_id, "pool"] = ProcessPoolEvaluator(factory, 2, **options)
    rows: list[dict[str, Any]] = []
    start = time.monotonic()
    done = 0
    try:
        for key in itertools.cycle(evaluators):
            if done >= args.episodes or (args.time_budget is not None
                                         and time.monotonic() - start > args.time_budget):
                break
            env_id, _ = key
            env = envs[env_id]
            contexts = np.array([env.reset(seed=int(s))[0]
                                 for s in rng.integers(0, args.context_pool, size=args.batch)])
            stdevs = np.asarray(env.search_stdevs)
            thetas = rng.normal(0.0, 0.5, size=(args.batch, env.theta_size)) * stdevs
            t0 = time.perf_counter()
            result = evaluators[key].evaluate(thetas, contexts, rng.integers(0, 2**31 - 1,
                                                                            size=args.batch))
            seconds = time.perf_counter() - t0
            done += args.batch
            workers = sum(rss_mb(pid) for e in evaluators.values() for pid in worker_pids(e))
            rows.append({"pair": f"{env_id.split('/')[1]}/{key[1]}", "episodes": done,
                         "s_per_episode": seconds / args.batch, "rss_main_mb": rss_mb(),
                         "rss_workers_mb": workers,
                         "failed": int(np.isnan(result.returns).sum()),
                         "load": os.getloadavg()[0]})
    finally:
        for evaluator in evaluators.values():
            evaluator.close()
        for env in envs.values():
            env.close()
    elapsed = time.monotonic() - start
    skip = len(evaluators) * max(1, args.warmup_rounds)
    warmup, rows = rows[:skip], rows[skip:]  # first rounds: model loads, caches fill
    tenth = max(len(evaluators), len(rows) // 10 // len(evaluators) * len(evaluators))
    first, last = rows[:tenth], rows[-tenth:]

    def per_pair(window: list[dict[str, Any]]) -> dict[str, float]:
        pairs: dict[str, list[float]] = {}
        for row in window:
            pairs.setdefault(row["pair"], []).append(row["s_per_episode"])
        return {pair: statistics.mean(values) for pair, values in pairs.items()}

    t_first, t_last = per_pair(first), per_pair(last)
    change = {pair: t_last[pair] / t_first[pair] - 1.0 for pair in t_first}
    summary = {
        "episodes": done, "batches": len(rows), "warmup_batches": len(warmup),
        "window_batches": tenth, "wall_time_s": elapsed,
        "tasks": list(args.tasks),
        "failed_episodes": sum(r["failed"] for r in rows),
        "time_per_episode_first_s": t_first, "time_per_episode_last_s": t_last,
        "time_change": change,
        "mean_time_change": statistics.mean(change.values()),
        "rss_main_mb": {"first": first[-1]["rss_main_mb"], "last": last[-1]["rss_main_mb"]},
        "rss_workers_mb": {"first": first[-1]["rss_workers_mb"],
                           "last": last[-1]["rss_workers_mb"]},
        "load_average": {"before": load_before, "first_window": statistics.mean(
            r["load"] for r in first), "last_window": statistics.mean(r["load"] for r in last)},
    }
    print(f"{done} episodes in {elapsed:.0f} s ({len(rows)} batches of {args.batch}); "
          f"{summary['failed_episodes']} failed; load average {load_before:.1f} before")
    table = [[pair, f"{1000 * t_first[pair]:.1f}", f"{1000 * t_last[pair]:.1f}",
              f"{100 * change[pair]:+.1f} %"] for pair in t_first]
    print(markdown_table(["task/evaluator", "ms/episode first 10 %", "last 10 %", "change"],
                         table))
    print(f"RSS main {summary['rss_main_mb']['first']:.1f} -> "
          f"{summary['rss_main_mb']['last']:.1f} MB, pool workers "
          f"{summary['rss_workers_mb']['first']:.1f} -> {summary['rss_workers_mb']['last']:.1f} "
          "MB")
    path = write_results("soak", {"args": vars(args), "summary": summary, "rows": rows})
    print(f"wrote {path}")
    return summary


if __name__ == "__main__":
    main()
