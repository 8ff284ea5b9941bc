"""A small optimisation run of the toy task, shared by the tests and their subprocesses."""

from __future__ import annotations

import os
import sys
from typing import Any

from mp_gym._toy_tasks import ToyReachTask
from mp_gym.evaluators import SerialEvaluator
from mp_gym.optimize import OptimizeResult, optimize


def toy_run(checkpoint: str | None = None, results: str | None = None, *,
            exit_after: int | None = None, evaluator: Any = None, task: Any = None,
            **kwargs: Any) -> OptimizeResult:
    """8 contexts per candidate, budget 10 generations; ``exit_after``: die like a kill."""
    task = task or ToyReachTask()
    space = task.parameter_space()
    evaluator = evaluator or SerialEvaluator(task, theta_size=space.size,
                                             context_check=task.check_contexts)

    callback = kwargs.pop("callback", None)

    def die(stats: Any) -> None:
        if callback is not None:
            callback(stats)
        if exit_after is not None and stats.generation + 1 >= exit_after:
            sys.stdout.flush()
            os._exit(17)  # no cleanup, no final checkpoint: as abrupt as a kill

    options = {"budget": 960, "n_contexts": 8, "seed": 7, "patience": None,
               "task_id": "toy-reach", "checkpoint_every": 2, **kwargs}
    return optimize(evaluator, space, task.sample_contexts, checkpoint_path=checkpoint,
                    results_path=results, callback=die, **options)


if __name__ == "__main__":
    # python -m optimize.runs CHECKPOINT RESULTS EXIT_AFTER|- COST_FACTOR
    checkpoint, results, exit_after, cost = sys.argv[1:5]
    toy_run(checkpoint, results, exit_after=None if exit_after == "-" else int(exit_after),
            task=ToyReachTask(cost_factor=int(cost)), resume=os.path.exists(checkpoint))
