"""Held-out evaluation of an RL policy on the seeded contexts CMA-ES is evaluated on."""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["PolicyEvaluator"]


class PolicyEvaluator:
    """Scores the deterministic policy of a model on fixed held-out contexts.

    The contexts are those of ``reset(seed=first_seed + i)`` (:func:`mp_gym.pipeline.
    held_out_contexts`), as for CMA-ES. Episodic mode: the policy's θ per context run through
    the same evaluators as CMA-ES (serial or process pool, opened once and kept); residual
    mode: whole closed-loop episodes of the residual env in this process.

    Use as a context manager, or call :meth:`close`.

    Parameters
    ----------
    config : RLConfig
    n_contexts : int
    first_seed : int
    evaluator : {"serial", "pool"}
        Episodic mode only.
    n_workers : int, optional
    """

    def __init__(self, config: Any, n_contexts: int, *, first_seed: int,
                 evaluator: str = "serial", n_workers: int | None = None,
                 ray_address: str | None = None) -> None:
        from mp_gym._rl._setup import make_env
        from mp_gym.pipeline import held_out_contexts

        self.config = config
        self.contexts, self.seeds = held_out_contexts(config.env_id, n_contexts,
                                                      first_seed=first_seed,
                                                      primitive=config.primitive,
                                                      env_kwargs=config.env_kwargs)
        self.env = make_env(config)
        self._runner = None
        if config.mode == "episodic":
            from mp_gym.pipeline import _factory, make_evaluator

            factory = _factory(config.env_id, config.primitive, config.context_mode,
                               ("weights", "goal", "duration"), config.objective,
                               config.env_kwargs)
            self._runner = make_evaluator(factory, evaluator, n_workers,
                                          ray_address=ray_address).__enter__()

    def __enter__(self) -> PolicyEvaluator:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        """Close the evaluator (pool workers) and the env."""
        if self._runner is not None:
            self._runner.__exit__(None, None, None)
            self._runner = None
        self.env.close()

    def episodes(self, model: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[dict]]:
        """Per context: return (training reward), task return, success, last info."""
        if self.config.mode == "episodic":
            from mp_gym._rl._setup import policy_thetas

            thetas = policy_thetas(model, self.env, self.contexts)
            result = self._runner.evaluate(thetas, self.contexts, np.arange(len(self.contexts)))
            infos = list(result.infos)
            returns = np.asarray(result.returns, dtype=float)
            task = np.array([info.get("episode_return", r) for info, r in zip(infos, returns,
                                                                             strict=True)])
        else:
            returns, task, infos = [], [], []
            for context in self.contexts:
                obs, _ = self.env.reset(options={"context": context})
                total, done, info = 0.0, False, {}
                while not done:
                    action, _ = model.predict(obs, deterministic=True)
                    obs, reward, terminated, truncated, info = self.env.step(action)
                    total += reward
                    done = terminated or truncated
                returns.append(total)
                task.append(total if self.config.objective == "return"
                            else total - float(info.get("success_objective", 0.0)))
                infos.append(info)
            returns, task = np.array(returns), np.array(task)
        success = np.array([bool(info.get("is_success", False)) for info in infos])
        return returns, task, success, infos

    def __call__(self, model: Any) -> dict[str, float]:
        """``success_rate``, ``mean_return`` and ``mean_task_return`` of ``model``."""
        returns, task, success, _ = self.episodes(model)
        return {"success_rate": float(success.mean()), "mean_return": float(np.mean(returns)),
                "mean_task_return": float(np.mean(task))}
