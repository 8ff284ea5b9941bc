"""Evaluators: run many episodes ``(θ, context, seed)`` serially, in a process pool or on Ray.

All evaluators share one interface, :meth:`Evaluator.evaluate(thetas, contexts, seeds)
<Evaluator.evaluate>` → ``(returns, infos)``, and give the same results for the same seeds.
They are built from a picklable *episode factory* that builds the expensive per-worker object
(a MuJoCo model or environment) once per worker::

    evaluator = ProcessPoolEvaluator(task, n_workers=2, theta_size=space.size)
    returns, infos = evaluator.evaluate(thetas, contexts, seeds)

A worker that raises is retried once, then the episode fails (return NaN,
``info["error"]``); a worker that hangs past ``timeout`` is restarted and the episode fails.
"""

from mp_gym._evaluators._base import EpisodeFactory, Episodes, Evaluation, Evaluator
from mp_gym._evaluators._process_pool import ProcessPoolEvaluator
from mp_gym._evaluators._ray import RayEvaluator
from mp_gym._evaluators._serial import SerialEvaluator

__all__ = [
    "EpisodeFactory",
    "Episodes",
    "Evaluation",
    "Evaluator",
    "ProcessPoolEvaluator",
    "RayEvaluator",
    "SerialEvaluator",
]
