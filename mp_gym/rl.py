"""Reinforcement-learning refinement with stable-baselines3 (the optional ``rl`` extra).

Two ways to refine a task's imitated primitive, both starting from the imitation:

- **episodic RL** (``mode="episodic"``, PPO by default): one step = one episode; the policy maps
  the context (scaled to [-1, 1]) to θ in units of the task's CMA-ES search scales, so a zero
  mean is θ = 0 and unit noise is CMA-ES's first generation (:class:`EpisodicRLEnv`);
- **residual step-based RL** (``mode="residual"``, SAC by default): the primitive runs as the
  base policy and the agent adds a bounded residual to its Cartesian set-points at every
  control step; the action zero reproduces the primitive exactly (:class:`ResidualMPEnv`).

:func:`train_rl` runs a seeded training with held-out evaluation on the seeds CMA-ES is
evaluated on, checkpoints with resume, ``results.json``, a learning curve and a saved model
that :func:`load_rl_model`, ``mp-gym evaluate --model`` and ``mp-gym render --model`` read.
Install: ``pip install torch==2.13.0`` (the CPU build) then ``pip install "mp_gym[rl]"``.

Examples
--------
>>> from mp_gym.rl import train_rl
>>> result = train_rl("mp_gym/PandaReach-v0", algo="ppo", mode="episodic", budget=64,
...                   n_eval_contexts=4, algo_kwargs={"n_steps": 32, "batch_size": 16})
>>> result.history[0]["timesteps"], result.history[0]["success_rate"]  # the imitation start
(0, 1.0)
"""

from __future__ import annotations

from typing import Any

from mp_gym._rl._episodic_rl import EpisodicRLEnv
from mp_gym._rl._residual import ResidualMPEnv
from mp_gym._rl._setup import ALGOS, DEFAULT_HYPERPARAMETERS, MODES, RLConfig, make_env
from mp_gym._rl._train import RLResult, train_rl

__all__ = ["ALGOS", "DEFAULT_HYPERPARAMETERS", "MODES", "EpisodicRLEnv", "RLConfig",
           "RLResult", "ResidualMPEnv", "evaluate_rl", "load_rl_model", "make_env", "train_rl"]


def load_rl_model(path: Any, *, trust_model: bool = False) -> tuple[Any, RLConfig]:
    """A model saved by :func:`train_rl` (``model.zip``, its ``model.json`` or the run folder).

    Returns
    -------
    model : stable_baselines3 PPO or SAC
    config : RLConfig
        Rebuilds the env with :func:`make_env`.

    Nothing is unpickled: every cloudpickled entry of the zip is rebuilt from the saved config
    (see :mod:`mp_gym._rl._io`); ``trust_model=True`` lets stable-baselines3 unpickle the
    entries that cannot be rebuilt (this can run code: only for your own files).

    Raises
    ------
    mp_gym.PersistenceError
        Missing, foreign or damaged files.
    """
    from mp_gym._rl._io import load_model

    model, config, _ = load_model(path, trust_model=trust_model)
    return model, config


def evaluate_rl(path: Any, *, n_contexts: int = 100, first_seed: int = 10_000,
                evaluator: str = "serial", n_workers: int | None = None,
                trust_model: bool = False, ray_address: str | None = None) -> dict[str, Any]:
    """Success rate and returns of a saved model's deterministic policy on held-out contexts.

    The contexts are those of ``reset(seed=first_seed + i)``, as for
    :func:`mp_gym.pipeline.evaluate`.

    Returns
    -------
    dict
        ``success_rate``, ``mean_return``, ``mean_task_return``, per-context ``returns``,
        ``successes``, ``seeds`` and ``contexts``.
    """
    from mp_gym._checks import check_int
    from mp_gym._rl._evaluate import PolicyEvaluator

    n_contexts = check_int(n_contexts, "n_contexts", minimum=1)
    model, config = load_rl_model(path, trust_model=trust_model)
    with PolicyEvaluator(config, n_contexts, first_seed=first_seed, evaluator=evaluator,
                         n_workers=n_workers, ray_address=ray_address) as scorer:
        returns, task, success, _ = scorer.episodes(model)
        return {"success_rate": float(success.mean()), "mean_return": float(returns.mean()),
                "mean_task_return": float(task.mean()), "returns": returns.tolist(),
                "task_returns": task.tolist(), "successes": success.tolist(),
                "seeds": scorer.seeds.tolist(), "contexts": scorer.contexts.tolist()}
