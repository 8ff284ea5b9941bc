"""``make_episodic`` and the picklable episode factory for the evaluators and the optimiser."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt

from mp_gym._episodic._env import EpisodicMPEnv
from mp_gym.specs import task_spec

__all__ = ["EpisodeRunner", "EpisodicFactory", "make_episodic"]


def make_episodic(env_id: str, primitive: str | None = None, *,
                  learn: tuple[str, ...] = ("weights", "goal", "duration"),
                  reward_variant: str = "dense", **kwargs: Any) -> EpisodicMPEnv:
    """The episodic MP environment of a task (see :class:`EpisodicMPEnv`).

    Parameters
    ----------
    env_id : str
        The step-based task's id or name, e.g. ``"mp_gym/PandaReach-v0"`` or ``"PandaReach"``.
    primitive : {"CartesianDMP", "DualCartesianDMP", "ProMP"}, optional
        Default: the task's natural primitive.
    learn : tuple of {"weights", "goal", "duration"}
    reward_variant : {"dense", "temporal_sparse", "sparse"}
    **kwargs
        ``mode``, ``execution``, ``n_weights_per_dim``, ``weight_bound``, ``goal_bound``,
        ``duration_bounds``, ``env_kwargs`` of :class:`EpisodicMPEnv`.

    Examples
    --------
    >>> import numpy as np
    >>> from mp_gym import make_episodic
    >>> env = make_episodic("mp_gym/PandaReach-v0", learn=("goal",))
    >>> context, _ = env.reset(seed=2)  # a near goal: the imitation keeps the speed limit
    >>> _, ret, terminated, _, info = env.step(np.zeros(env.action_space.shape))
    >>> terminated, bool(info["is_success"])
    (True, True)
    """
    return EpisodicMPEnv(task_spec(env_id).name, primitive, learn=learn,
                         reward_variant=reward_variant, **kwargs)


class EpisodeRunner:
    """Per-worker object of :class:`EpisodicFactory`: ``run`` and ``run_batch`` episodes."""

    def __init__(self, env: EpisodicMPEnv) -> None:
        self.env = env

    def run(self, theta: npt.ArrayLike, context: npt.ArrayLike, seed: int
            ) -> tuple[float, dict[str, Any]]:
        """One episode (deterministic: ``seed`` does not change it)."""
        return self.env.run_episode(theta, context)

    def run_batch(self, thetas: npt.ArrayLike, contexts: npt.ArrayLike, seeds: npt.ArrayLike
                  ) -> list[tuple[float, dict[str, Any]]]:
        """Several episodes; equals ``run`` one by one."""
        returns, infos = self.env.evaluate(thetas, contexts, seeds)
        return list(zip(returns.tolist(), infos, strict=True))

    def close(self) -> None:
        """Close the episodic env."""
        self.env.close()


@dataclass(frozen=True)
class EpisodicFactory:
    """Picklable recipe of an episodic env; ``factory()`` builds an :class:`EpisodeRunner`.

    An episode factory of :mod:`mp_gym.evaluators` (a callable without arguments that builds
    the per-worker :class:`~mp_gym.evaluators.Episodes`).

    Parameters
    ----------
    env_id : str
        As for :func:`make_episodic`.
    primitive : str
    kwargs : dict
        Further arguments of :func:`make_episodic`.

    Examples
    --------
    >>> from mp_gym.episodic import EpisodicFactory
    >>> from mp_gym.evaluators import SerialEvaluator
    >>> factory = EpisodicFactory("mp_gym/PandaReach-v0", kwargs={"learn": ("goal",)})
    >>> evaluator = SerialEvaluator(factory, theta_size=factory.theta_size)
    """

    env_id: str
    primitive: str | None = None
    kwargs: dict[str, Any] = field(default_factory=dict)

    def __call__(self) -> EpisodeRunner:
        """Build the episodic env (once per worker)."""
        return EpisodeRunner(self.make_env())

    def make_env(self) -> EpisodicMPEnv:
        """A new episodic env of this recipe."""
        return make_episodic(self.env_id, self.primitive, **self.kwargs)

    def probe(self) -> EpisodicMPEnv:
        """This process's env of the recipe (built once, for sizes, checks and context
        sampling; not for episodes); :meth:`close` closes it."""
        env = self.__dict__.get("_env")
        if env is None:
            env = self.make_env()
            object.__setattr__(self, "_env", env)
        return env

    def close(self) -> None:
        """Close the env of :meth:`probe` (built again on the next use)."""
        env = self.__dict__.pop("_env", None)
        if env is not None:
            env.close()

    def __getstate__(self) -> dict[str, Any]:
        return {k: v for k, v in self.__dict__.items() if k != "_env"}

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)

    @property
    def theta_size(self) -> int:
        """Length of θ."""
        return self.probe().theta_size

    @property
    def space(self) -> Any:
        """``size``, ``lower``, ``upper`` of θ (for :func:`mp_gym.optimize.optimize`)."""
        box = self.probe().action_space
        return _Bounds(int(box.shape[0]), box.low.copy(), box.high.copy())

    def check_contexts(self, contexts: np.ndarray) -> None:
        """``ValueError`` for contexts outside the task's context box."""
        self.probe().check_contexts(contexts)


@dataclass(frozen=True)
class _Bounds:
    size: int
    lower: np.ndarray
    upper: np.ndarray
