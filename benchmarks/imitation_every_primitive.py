"""θ = 0 success of every episodic primitive of a task on training contexts (#17).

Each line: task, primitive, mode, successes / contexts over the training seeds given, and the
first three contexts' terminal errors. The table in docs/episodic.md ("Every primitive on
every task") comes from ``python benchmarks/imitation_every_primitive.py TASK PRIMITIVES MODE
FIRST STOP`` with (PRIMITIVES comma-separated; R = ProDMP-Replan):

- PandaReach CartesianDMP,ProMP,ProDMP,R contextual 0 10
- DualPandaPanelRotate DualCartesianDMP,DualProMP,DualProDMP,DualProDMP-Replan contextual 0 10
- PandaPickPlace CartesianDMP,ProMP,ProDMP contextual 0 6 (PandaDoorOpen: the same)
- PandaBoxPush CartesianDMP,ProMP,ProDMP,R contextual 0 10, and oracle 0 6
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from mp_gym.envs.protocol import train_seeds
from mp_gym.episodic import make_episodic


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("task")
    parser.add_argument("primitives", help="comma-separated primitive names (R: ProDMP-Replan)")
    parser.add_argument("mode", choices=["contextual", "oracle"])
    parser.add_argument("first_seed", type=int)
    parser.add_argument("stop_seed", type=int)
    args = parser.parse_args()
    seeds = train_seeds(args.stop_seed - args.first_seed, args.first_seed)
    names = ["ProDMP-Replan" if p == "R" else p for p in args.primitives.split(",")]
    for primitive in names:
        start = time.perf_counter()
        env = make_episodic(args.task, primitive, mode=args.mode)
        successes, errors = [], []
        for seed in seeds:
            context = env.reset(seed=seed)[0]
            _, info = env.run_episode(np.zeros(env.theta_size), context)
            successes.append(bool(info["is_success"]))
            errors.append({k: round(float(info[k]), 4) for k in env.success_tolerances})
        env.close()
        print(args.task, primitive, args.mode, f"{sum(successes)}/{len(successes)}",
              f"{time.perf_counter() - start:.1f} s", errors[:3], flush=True)


if __name__ == "__main__":
    main()
