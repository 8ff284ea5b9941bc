"""The CMA-ES search of :func:`mp_gym.optimize.optimize`: its state, one generation of
pycma's ask/tell over an evaluator, the stop criteria and the result types.

The state is a plain dict (pycma's strategy ``es``, its private copy of NumPy's global random
state ``numpy``, the context/seed generator ``rng``, the history, the best candidate so far),
so that :mod:`mp_gym._run_state` can checkpoint and restore it field by field.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Any, NamedTuple

import numpy as np
import numpy.typing as npt

from mp_gym._checks import check_array, check_int

__all__ = ["ContextSource", "GenerationStats", "OptimizeResult", "context_source", "generation",
           "new_state", "stop_reason"]

ContextSource = Callable[[np.random.Generator, int], npt.ArrayLike] | npt.ArrayLike


class GenerationStats(NamedTuple):
    """Statistics of one generation; a candidate's return is its mean over its contexts.

    Attributes
    ----------
    generation : int
        0-based.
    n_episodes : int
        Episodes used so far, this generation included.
    best_return, mean_return : float
        Over the candidates that did not fail.
    best_so_far_return : float
        Return of the best candidate so far (by success rate, then return).
    best_success_rate, mean_success_rate : float
        Of this generation's best candidate, and averaged over its candidates.
    sigma : float
        pycma's step size after the update (normalised units).
    n_failed : int
        Candidates with a failed episode (ranked last).
    """

    generation: int
    n_episodes: int
    best_return: float
    mean_return: float
    best_so_far_return: float
    best_success_rate: float
    mean_success_rate: float
    sigma: float
    n_failed: int


class OptimizeResult(NamedTuple):
    """Result of :func:`optimize`.

    Attributes
    ----------
    theta : array, shape (theta_size,)
        Best candidate seen: highest success rate, ties broken by mean return.
    mean_theta : array, shape (theta_size,)
        Mean of the final search distribution (often the better choice over many contexts).
    best_return, best_success_rate : float
        Of ``theta``, on the contexts of its generation.
    n_episodes, n_generations : int
    stop_reason : str
        "budget", "success", "stagnation", "all candidates failed" or "cma:<criterion>".
    history : list of GenerationStats
    """

    theta: np.ndarray
    mean_theta: np.ndarray
    best_return: float
    best_success_rate: float
    n_episodes: int
    n_generations: int
    stop_reason: str
    history: list[GenerationStats]


@contextmanager
def _cma_random(state: dict[str, Any]) -> Iterator[None]:
    """Run pycma on its own copy of NumPy's global random state (``state["numpy"]``)."""
    # pycma draws from the legacy global RandomState; hence the legacy calls here.
    outer = np.random.get_state()  # noqa: NPY002
    if state.get("numpy") is not None:
        np.random.set_state(state["numpy"])  # noqa: NPY002
    try:
        yield
    finally:
        state["numpy"] = np.random.get_state()  # noqa: NPY002
        np.random.set_state(outer)  # noqa: NPY002


def _costs(mean_returns: np.ndarray) -> np.ndarray:
    """The one place where returns become costs: cost = -return; failed candidates last."""
    costs = -mean_returns
    failed = ~np.isfinite(costs)
    if failed.any():
        costs[failed] = costs[~failed].max() + 1.0
    return costs


def context_source(contexts: ContextSource, n_contexts: int | None
                    ) -> tuple[Callable[[np.random.Generator], np.ndarray], int]:
    if callable(contexts):
        n = 1 if n_contexts is None else check_int(n_contexts, "n_contexts", minimum=1)
        return (lambda rng: check_array(contexts(rng, n), "contexts(rng, n_contexts)",
                                        (n, None))), n
    fixed = check_array(contexts, "contexts", ndim=2, hint="(n_contexts, context_size)")
    if fixed.shape[0] == 0:
        raise ValueError("`contexts` must hold at least one context")
    if n_contexts is not None and n_contexts != fixed.shape[0]:
        raise ValueError(f"`n_contexts` ({n_contexts}) must match the {fixed.shape[0]} "
                         "fixed contexts (or be None)")
    return (lambda rng: fixed), fixed.shape[0]


def new_state(config: dict[str, Any], lower_x: np.ndarray, upper_x: np.ndarray,
               x0: np.ndarray) -> dict[str, Any]:
    import cma

    state: dict[str, Any] = {"numpy": None}
    options = {"seed": 1 + int(np.random.SeedSequence(config["seed"]).generate_state(1)[0]
                               % 2**30),  # pycma seeds from the clock for seed 0
               "verb_log": 0, "verb_disp": 0, "bounds": [lower_x.tolist(), upper_x.tolist()]}
    if config["popsize"] is not None:
        options["popsize"] = config["popsize"]
    if config["theta_stdevs"] is not None:  # pycma: std of x_i = sigma0 * CMA_stds_i
        scale = (np.asarray(config["upper"]) - np.asarray(config["lower"])) / 2.0
        options["CMA_stds"] = (np.asarray(config["theta_stdevs"]) / scale
                                 / config["sigma0"]).tolist()
    with _cma_random(state):
        state["es"] = cma.CMAEvolutionStrategy(x0.tolist(), config["sigma0"], options)
    state.update(rng=np.random.default_rng(config["seed"]), history=[], n_episodes=0,
                 best=None, stop_reason=None, since_improvement=0)
    return state


def stop_reason(state: dict[str, Any], config: dict[str, Any], episodes_per_gen: int
                 ) -> str | None:
    best = state["best"]
    if (config["target_success"] is not None and best is not None
            and best["success_rate"] >= config["target_success"]):
        return "success"
    if state["n_episodes"] + episodes_per_gen > config["budget"]:
        return "budget"
    if config["patience"] is not None and state["since_improvement"] >= config["patience"]:
        return "stagnation"
    with _cma_random(state):
        stop = state["es"].stop()
    return f"cma:{','.join(sorted(stop))}" if stop else None


def generation(evaluator: Any, state: dict[str, Any], scale: np.ndarray,
                sample: Callable[[np.random.Generator], np.ndarray], n_contexts: int,
                config: dict[str, Any]) -> GenerationStats | None:
    es, rng = state["es"], state["rng"]
    with _cma_random(state):
        X = np.array(es.ask())
    thetas = np.clip(X * scale, config["lower"], config["upper"])  # rounding of x * s
    contexts = sample(rng)
    seeds = rng.integers(0, 2**31 - 1, size=n_contexts)
    popsize = X.shape[0]
    returns, infos = evaluator.evaluate(np.repeat(thetas, n_contexts, axis=0),
                                        np.tile(contexts, (popsize, 1)), np.tile(seeds, popsize))
    returns = returns.reshape(popsize, n_contexts)
    success = np.array([bool(info.get("is_success", False)) for info in infos],
                       dtype=float).reshape(popsize, n_contexts).mean(axis=1)
    mean_returns = returns.mean(axis=1)  # NaN when one of its episodes failed
    state["n_episodes"] += returns.size
    ok = np.isfinite(mean_returns)
    if not ok.any():
        return None
    with _cma_random(state):
        es.tell(list(X), _costs(mean_returns.copy()).tolist())
    key = np.where(ok, success, -1.0), np.where(ok, mean_returns, -np.inf)
    i = int(np.lexsort((key[1], key[0]))[-1])
    best = state["best"]
    if best is None or (success[i], mean_returns[i]) > (best["success_rate"], best["return"]):
        improved = best is None or mean_returns[i] > best["return"] + config["min_improvement"] \
            or success[i] > best["success_rate"]
        state["best"] = {"theta": thetas[i].tolist(), "return": float(mean_returns[i]),
                         "success_rate": float(success[i]), "generation": len(state["history"])}
        state["since_improvement"] = 0 if improved else state["since_improvement"] + 1
    else:
        state["since_improvement"] += 1
    return GenerationStats(
        generation=len(state["history"]), n_episodes=state["n_episodes"],
        best_return=float(mean_returns[ok].max()), mean_return=float(mean_returns[ok].mean()),
        best_so_far_return=state["best"]["return"], best_success_rate=float(success[i]),
        mean_success_rate=float(success[ok].mean()), sigma=float(es.sigma),
        n_failed=int((~ok).sum()))
