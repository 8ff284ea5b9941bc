"""Episodes per second of the Ray evaluator against the serial run and the process pool.

A batch of PandaReach episodes (θ = 0, per-context mode, held-out contexts) is evaluated by

- ``serial``: :class:`mp_gym.evaluators.SerialEvaluator` in this process;
- ``pool_2workers``: :class:`~mp_gym.evaluators.ProcessPoolEvaluator` with 2 processes;
- ``ray_local_2actors``: :class:`~mp_gym.evaluators.RayEvaluator`, 2 actors on a one-node Ray;
- ``ray_2nodes_2actors``: the same on a local two-node cluster
  (``ray.cluster_utils.Cluster``, one CPU per node), as ``--evaluator ray --ray-address``
  would use a real one.

Every evaluator is warmed up first (workers started, models loaded), then the batches are
timed round-robin (the same load for all); medians over repeats of one batch. Run
``python benchmarks/bench_ray.py`` (``--quick`` for a smoke run); results go to
``benchmarks/results/bench_ray.json``.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _timing import interleaved_medians, load_average, markdown_table, report

from mp_gym.episodic import EpisodeFactory
from mp_gym.evaluators import ProcessPoolEvaluator, RayEvaluator, SerialEvaluator
from mp_gym.pipeline import held_out_contexts

ENV_ID = "mp_gym/PandaReach-v0"


def main(argv: list[str] | None = None) -> dict[str, Any]:
    import ray
    from ray.cluster_utils import Cluster

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="small batch, one repeat")
    args = parser.parse_args(argv)
    n_batch, repeats = (8, 1) if args.quick else (64, 5)
    load_before = load_average()
    factory = EpisodeFactory(ENV_ID)
    contexts, _ = held_out_contexts(ENV_ID, n_batch)
    thetas = np.zeros((n_batch, factory.theta_size))
    seeds = np.arange(n_batch)
    options = {"theta_size": factory.theta_size, "context_check": factory.check_contexts}
    serial = SerialEvaluator(factory, **options)
    pool = ProcessPoolEvaluator(factory, 2, **options)
    rates: dict[str, float] = {}
    try:
        ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
        local = RayEvaluator(factory, 2, **options)
        evaluators = {"serial": serial, "pool_2workers": pool, "ray_local_2actors": local}
        timed = interleaved_medians(
            {name: (lambda e=e: e.evaluate(thetas, contexts, seeds))
             for name, e in evaluators.items()}, repeats)
        local.close()
        ray.shutdown()
        cluster = Cluster(initialize_head=True, head_node_args={"num_cpus": 1})
        cluster.add_node(num_cpus=1)
        ray.init(address=cluster.address, include_dashboard=False, log_to_driver=False)
        cluster.wait_for_nodes()
        nodes = len([n for n in ray.nodes() if n["Alive"]])
        two_nodes = RayEvaluator(factory, 2, **options)
        timed.update(interleaved_medians(
            {"ray_2nodes_2actors": lambda: two_nodes.evaluate(thetas, contexts, seeds),
             "serial_during_cluster": lambda: serial.evaluate(thetas, contexts, seeds)},
            repeats))
        two_nodes.close()
        ray.shutdown()
        cluster.shutdown()
    finally:
        pool.close()
        serial.close()
    rates = {name: n_batch / seconds for name, seconds in timed.items()}
    rows = [[name, f"{rate:.1f}", f"{rate / rates['serial']:.2f}",
             f"{rate / rates['pool_2workers']:.2f}"] for name, rate in rates.items()]
    print(f"{ENV_ID}: {n_batch} episodes per batch, medians of {repeats}; {os.cpu_count()} "
          f"CPUs; load average {load_before:.2f} before, {load_average():.2f} after; "
          f"two-node cluster: {nodes} nodes alive")
    print(markdown_table(["evaluator", "episodes/s", "× serial", "× pool (2)"], rows))
    results = {"env_id": ENV_ID, "quick": args.quick, "batch_size": n_batch,
               "repeats": repeats, "episodes_per_second": rates, "cluster_nodes": nodes,
               "load_average": {"before": load_before, "after": load_average()}}
    return report("bench_ray", results)


if __name__ == "__main__":
    main()
