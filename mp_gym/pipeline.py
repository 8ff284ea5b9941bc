"""The fit-then-optimize pipeline as functions: held-out evaluation and CMA-ES refinement.

The episodic environments (:mod:`mp_gym.episodic`) imitate the task's demonstration when they
are built (θ = 0 is the imitation), :func:`mp_gym.optimize.optimize` refines θ, and the
functions here tie the two to the evaluators, seeded held-out contexts and result files:

- :func:`held_out_contexts`: the contexts of ``reset(seed=s)`` for a range of seeds;
- :func:`evaluate`: success rate and returns of one θ over held-out contexts;
- :func:`refine`: CMA-ES on one context (per-context refinement) or on contexts sampled per
  generation (one contextual policy), with checkpoints, a results JSON and a learning curve.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
import numpy.typing as npt

from mp_gym._checks import check_array, check_choice, check_int

__all__ = ["HELD_OUT_SEED", "EvaluationReport", "FitReport", "evaluate", "fit",
           "held_out_contexts", "make_evaluator", "refine"]

#: First seed of the held-out contexts (training samples use the generator of ``refine``).
HELD_OUT_SEED = 10_000
EVALUATORS = ("serial", "pool")


class EvaluationReport(NamedTuple):
    """Result of :func:`evaluate`.

    Attributes
    ----------
    success_rate : float
    mean_return : float
    returns : array, shape (n_contexts,)
    successes : array of bool, shape (n_contexts,)
    contexts : array, shape (n_contexts, context_size)
    seeds : array of int, shape (n_contexts,)
        ``reset(seed=...)`` seeds that produced the contexts.
    """

    success_rate: float
    mean_return: float
    returns: np.ndarray
    successes: np.ndarray
    contexts: np.ndarray
    seeds: np.ndarray

    def to_json(self) -> dict[str, Any]:
        """A JSON-able summary (per-context values included)."""
        return {"success_rate": self.success_rate, "mean_return": self.mean_return,
                "n_contexts": int(self.returns.shape[0]), "returns": self.returns.tolist(),
                "successes": self.successes.tolist(), "seeds": self.seeds.tolist(),
                "contexts": self.contexts.tolist()}


SEARCH_SCALES = ("task", "uniform")


class FitReport(NamedTuple):
    """Result of :func:`fit`: the primitive and how well it reproduces its demonstration."""

    primitive: Any
    demo_index: int
    context: np.ndarray
    max_position_error_m: float
    max_rotation_error_rad: float


_DEMO_FILES = {"mp_gym/PandaReach-v0": "panda_reach.npz",
               "mp_gym/PandaBoxPush-v0": "panda_box_push.npz",
               "mp_gym/DualPandaPanelRotate-v0": "dual_panda_panel_rotate.npz",
               "mp_gym/PandaPickPlace-v0": "panda_pick_place.npz",
               "mp_gym/PandaDoorOpen-v0": "panda_door_open.npz"}
#: Basis functions per dimension by default (the 14 s box push needs many more).
_DEFAULT_WEIGHTS = {"mp_gym/PandaBoxPush-v0": 60, "mp_gym/PandaPickPlace-v0": 40,
                    "mp_gym/PandaDoorOpen-v0": 30}


def fit(env_id: str, *, demo_index: int = 0, n_weights_per_dim: int | None = None,
        output: str | os.PathLike[str] | None = None) -> FitReport:
    """Imitate one shipped demonstration of a task with its natural primitive.

    Single-arm tasks get a :class:`~mp_gym.policies.CartesianDMP`, the dual-arm panel a
    :class:`~mp_gym.policies.DualCartesianDMP` (state ``[pose_left, pose_right]``). With
    ``output`` the primitive is saved as JSON (:func:`mp_gym.policies.write_json`, atomic).

    Returns
    -------
    FitReport
        The primitive, the demonstration's context and the open-loop reproduction errors.
    """
    from mp_gym.assets import asset_path
    from mp_gym.policies import CartesianDMP, DualCartesianDMP, write_json

    check_choice(env_id, "env_id", tuple(_DEMO_FILES))
    with np.load(asset_path("demos", _DEMO_FILES[env_id]), allow_pickle=False) as data:
        T, Y, contexts = data["T"], data["Y"], data["contexts"]
        index = data["context_index"]
    demo_index = check_int(demo_index, "demo_index", minimum=0)
    if demo_index >= Y.shape[0]:
        raise ValueError(f"`demo_index` must be < {Y.shape[0]} (demonstrations shipped for "
                         f"{env_id}); got {demo_index}")
    demo = Y[demo_index].reshape(Y.shape[1], -1)
    if n_weights_per_dim is None:
        n_weights_per_dim = _DEFAULT_WEIGHTS.get(env_id, 10)
    cls = DualCartesianDMP if demo.shape[1] == 14 else CartesianDMP
    dmp = cls(execution_time=float(T[-1] - T[0]), dt=float(T[1] - T[0]),
              n_weights_per_dim=n_weights_per_dim).imitate(T - T[0], demo)
    _, R = dmp.open_loop()
    n = min(len(R), len(demo))
    pos = [slice(7 * a, 7 * a + 3) for a in range(demo.shape[1] // 7)]
    rot = [slice(7 * a + 3, 7 * a + 7) for a in range(demo.shape[1] // 7)]
    pos_err = max(float(np.abs(R[:n, p] - demo[:n, p]).max()) for p in pos)
    rot_err = max(float((2.0 * np.arccos(np.abs(np.sum(R[:n, q] * demo[:n, q], axis=1))
                                         .clip(max=1.0))).max()) for q in rot)
    if output is not None:
        write_json(output, dmp)
    return FitReport(dmp, demo_index, contexts[index[demo_index]], pos_err, rot_err)


def _factory(env_id: str, primitive: str | None, mode: str, learn: tuple[str, ...],
             objective: str = "return", env_kwargs: dict[str, Any] | None = None) -> Any:
    from mp_gym.episodic import EpisodeFactory

    kwargs: dict[str, Any] = {"mode": mode, "learn": tuple(learn)}
    if objective != "return":
        kwargs["objective"] = objective
    if env_kwargs:
        kwargs["env_kwargs"] = dict(env_kwargs)
    return EpisodeFactory(env_id, primitive, kwargs)


def make_evaluator(factory: Any, evaluator: str = "serial", n_workers: int | None = None) -> Any:
    """An evaluator of :mod:`mp_gym.evaluators` for an episode factory.

    Parameters
    ----------
    factory : EpisodeFactory
    evaluator : {"serial", "pool"}
        ``"pool"``: a process pool, one environment per worker built once.
    n_workers : int, optional
        Pool size (default: the number of CPUs).
    """
    from mp_gym.evaluators import ProcessPoolEvaluator, SerialEvaluator

    check_choice(evaluator, "evaluator", EVALUATORS)
    kwargs = {"theta_size": factory.theta_size, "context_check": factory.check_contexts}
    if evaluator == "serial":
        return SerialEvaluator(factory, **kwargs)
    return ProcessPoolEvaluator(factory, n_workers, **kwargs)


def held_out_contexts(env_id: str, n_contexts: int, *, first_seed: int = HELD_OUT_SEED,
                      primitive: str | None = None, env_kwargs: dict[str, Any] | None = None
                      ) -> tuple[np.ndarray, np.ndarray]:
    """Contexts of ``reset(seed=first_seed + i)``, i < ``n_contexts``, of the episodic env.

    ``env_kwargs`` go to the step-based task, e.g. ``{"widths": "test"}`` for the panel
    widths never seen in training.

    Returns
    -------
    contexts : array, shape (n_contexts, context_size)
    seeds : array of int, shape (n_contexts,)
    """
    from mp_gym.episodic import make_episodic

    n_contexts = check_int(n_contexts, "n_contexts", minimum=1)
    env = make_episodic(env_id, primitive, env_kwargs=dict(env_kwargs or {}))
    seeds = first_seed + np.arange(n_contexts)
    contexts = np.array([env.reset(seed=int(s))[0] for s in seeds])
    env.close()
    return contexts, seeds


def evaluate(env_id: str, theta: npt.ArrayLike | None = None, *, primitive: str | None = None,
             mode: str = "per_context", learn: tuple[str, ...] = ("weights", "goal", "duration"),
             n_contexts: int = 100, first_seed: int = HELD_OUT_SEED, evaluator: str = "serial",
             n_workers: int | None = None, contexts: npt.ArrayLike | None = None,
             env_kwargs: dict[str, Any] | None = None) -> EvaluationReport:
    """Success rate and returns of θ (default 0: the imitation) over held-out contexts.

    The contexts are those of :func:`held_out_contexts` unless ``contexts`` (n, context_size)
    are given (their seeds are then reported as -1). ``theta`` is one θ (theta_size,) for
    every context or one per context (n_contexts, theta_size), e.g. a contextual policy's.
    ``env_kwargs`` go to the step-based task (e.g. ``{"episode_duration": 2.0}``).

    In ``per_context`` mode θ = 0 means "the imitation of each context's demonstration"; a
    non-zero θ is applied on top of each context's own imitation. In ``contextual`` mode one
    θ is the shared policy whose goal (and coupling) follow the context.
    """
    factory = _factory(env_id, primitive, mode, learn, env_kwargs=env_kwargs)
    if contexts is None:
        contexts, seeds = held_out_contexts(env_id, n_contexts, first_seed=first_seed,
                                            primitive=primitive, env_kwargs=env_kwargs)
    else:
        contexts = check_array(contexts, "contexts", (None, None))
        factory.check_contexts(contexts)
        seeds = np.full(contexts.shape[0], -1)
    n_contexts = contexts.shape[0]
    size = factory.theta_size
    if theta is None:
        thetas = np.zeros((n_contexts, size))
    elif np.ndim(theta) == 2:
        thetas = check_array(theta, "theta", (n_contexts, size),
                             hint="(one θ per context, or one θ for all)")
    else:
        thetas = np.tile(check_array(theta, "theta", (size,)), (n_contexts, 1))
    with make_evaluator(factory, evaluator, n_workers) as runner:
        result = runner.evaluate(thetas, contexts, np.arange(n_contexts))
    successes = np.array([bool(info.get("is_success", False)) for info in result.infos])
    returns = np.asarray(result.returns, dtype=float)
    return EvaluationReport(float(successes.mean()), float(np.nanmean(returns)), returns,
                            successes, contexts, seeds)


def refine(env_id: str, *, primitive: str | None = None, mode: str = "per_context",
           learn: tuple[str, ...] = ("weights", "goal", "duration"),
           context: npt.ArrayLike | None = None, n_contexts: int = 4, budget: int = 300,
           seed: int = 0, target_success: float | None = 1.0, sigma0: float = 0.2,
           search_scale: str = "task", objective: str = "success",
           output_dir: str | os.PathLike[str] | None = None, resume: bool = False,
           evaluator: str = "serial", n_workers: int | None = None,
           progress: bool | None = None, env_kwargs: dict[str, Any] | None = None) -> Any:
    """Refine θ with CMA-ES, starting from the imitation (θ = 0).

    Parameters
    ----------
    env_id : str
        Task id, e.g. ``"mp_gym/PandaReach-v0"``.
    primitive, mode, learn
        As for :func:`mp_gym.make_episodic`.
    context : array-like, shape (context_size,), optional
        Refine on this one context (per-context refinement). Without it, every candidate is
        scored on ``n_contexts`` contexts sampled per generation (one contextual policy).
    budget : int
        Maximum number of episodes.
    target_success : float, optional
        Stop once the best candidate's success rate reaches this.
    sigma0 : float
        CMA-ES step size in half-widths of the θ bounds (``search_scale="uniform"``), else
        only the reference of the reported step size.
    search_scale : {"task", "uniform"}
        ``"task"``: initial standard deviations per θ entry from the task's success
        tolerances (``EpisodicMPEnv.search_stdevs``: goal offsets about a fifth of the
        tolerance, weights at most as much as moves the path by that); ``"uniform"``:
        ``sigma0`` half-widths everywhere (±2 cm on a 0.1 m goal bound: too coarse for a
        1 cm tolerance).
    objective : {"success", "return"}
        What CMA-ES maximises: the success-aligned objective (success bonus minus the
        terminal errors over their tolerances, see ``mp_gym._episodic._search``) or the
        task's dense episode return (which can rise while success falls).
    output_dir : path, optional
        Writes ``results.json``, ``learning_curve.png`` and ``checkpoint.pkl`` there (the
        checkpoint every 5 generations); ``resume=True`` continues from the checkpoint.
    env_kwargs : dict, optional
        Options of the step-based task, e.g. ``{"episode_duration": 2.0}`` (a deadline the
        demonstrated speed misses).

    Returns
    -------
    OptimizeResult
    """
    from mp_gym.optimize import optimize

    check_choice(search_scale, "search_scale", SEARCH_SCALES)
    factory = _factory(env_id, primitive, mode, learn, objective, env_kwargs)
    probe = factory.make_env()
    if context is not None:
        contexts: Any = probe.check_contexts(np.atleast_2d(check_array(context, "context",
                                                                       (None,))))
        per_candidate = None
    else:
        def contexts(rng: np.random.Generator, n: int) -> np.ndarray:
            return np.array([probe.reset(seed=int(s))[0]
                             for s in rng.integers(0, HELD_OUT_SEED, size=n)])
        per_candidate = check_int(n_contexts, "n_contexts", minimum=1)
    paths: dict[str, Path | None] = {"checkpoint_path": None, "results_path": None,
                                     "plot_path": None}
    if output_dir is not None:
        out = Path(output_dir)
        out.mkdir(parents=True, exist_ok=True)
        paths = {"checkpoint_path": out / "checkpoint.pkl", "results_path": out / "results.json",
                 "plot_path": out / "learning_curve.png"}
    task_id = f"{env_id}|{probe.primitive_name}|{mode}|{','.join(learn)}|{probe.objective}"
    if env_kwargs:
        task_id += f"|{sorted(env_kwargs.items())}"
    stdevs = probe.search_stdevs if search_scale == "task" else None
    with make_evaluator(factory, evaluator, n_workers) as runner:
        return optimize(runner, factory.space, contexts, budget=budget, n_contexts=per_candidate,
                        sigma0=sigma0, theta_stdevs=stdevs, seed=seed,
                        target_success=target_success, task_id=task_id, resume=resume,
                        progress=progress, **paths)
