"""The hooks of an mp_gym task: what a subclass of :class:`~mp_gym.envs._base.MPGymEnv`
implements.

A task subclasses :class:`~mp_gym.envs._base.MPGymEnv` and implements these hooks (the
abstract ones, plus optional ones):

- ``_build_scene(self) -> Scene``: compose the scene with :class:`~mp_gym.envs._scene.SceneBuilder`
  (arms, objects) and compile it. Called once in ``__init__``.
- ``_sample_context(self) -> ndarray``: draw the context vector from ``self.np_random``
  (shape ``(len(context_low),)``, within ``[context_low, context_high]``).
- ``success_tolerances(self) -> dict``: terminal metric -> tolerance of the success criterion.
- ``_success(self) -> bool``: the instantaneous success condition (the base class judges it at
  the end after ``hold_time`` seconds and reports ``success_any``).
- ``_task_reward_terms(self) -> (dense, terminal)``: two dicts of float reward terms; the
  base class adds the safety terms and composes them per reward variant (below).

Subclasses set their own attributes before calling ``super().__init__(**kwargs)`` (the scene
is built inside it). Optional hooks: ``_after_observe(self)`` (shared per-step quantities),
``_reset_task(self)`` (put objects/goal markers into ``self.data`` for
``self.context``; called after the home keyframe is loaded, before ``mj_forward``),
``_task_obs(self) -> ndarray`` (object poses; shape fixed per task), ``_metrics(self) -> dict``
(task metrics for ``info``), ``_allowed_contact_geoms(self) -> set[int]`` (geoms the arms may
touch without the collision penalty, e.g. the pushed box). Class attributes: ``context_low`` /
``context_high`` (required), ``context_names``, ``default_episode_duration`` (s),
``workspace_low`` / ``workspace_high`` (target-position box, m), ``static_task_obs`` (True when
``_task_obs`` only changes at reset). During ``step`` the measured TCP states are in
``self._tcp`` (narm, 13: pos, quat, linear and angular velocity) before ``_after_observe``.

Vectorised scoring: a task that implements ``_batch_terms(record) -> BatchTerms`` (its reward
terms, success and metrics vectorised over the control steps of an
:class:`~mp_gym.envs._episode.EpisodeRecord`) is scored once per episode by ``run_targets``;
other tasks by their per-step hooks after every control step.
"""

from __future__ import annotations

import abc
from typing import ClassVar

import numpy as np

from mp_gym.envs._episode import BatchTerms, EpisodeRecord
from mp_gym.envs._scene import Scene

__all__ = ["TaskHooks"]


class TaskHooks(abc.ABC):
    """The task interface of :class:`~mp_gym.envs._base.MPGymEnv` (see the module docstring).

    The class attributes are the task's context box and names, its default episode
    duration, target workspace and whether its task observation is static.
    """

    default_episode_duration: ClassVar[float] = 3.0
    context_low: ClassVar[np.ndarray]
    context_high: ClassVar[np.ndarray]
    context_names: ClassVar[tuple[str, ...]] = ()
    static_task_obs: ClassVar[bool] = False
    """True when ``_task_obs`` only changes at reset (then it is not recomputed per step)."""
    workspace_low: ClassVar[tuple[float, float, float]] = (0.1, -0.6, 0.01)
    workspace_high: ClassVar[tuple[float, float, float]] = (0.9, 0.6, 0.9)

    @abc.abstractmethod
    def _build_scene(self) -> Scene:
        """Compose and compile the task's scene."""

    @abc.abstractmethod
    def _sample_context(self) -> np.ndarray:
        """Draw a context vector from ``self.np_random``."""

    def sample_context(self, rng: np.random.Generator | None = None) -> np.ndarray:
        """A context of the task's distribution drawn with ``rng`` (default: the env's own
        ``np_random``, as ``reset`` draws it); the env's state is left unchanged."""
        if rng is None:
            return np.array(self._sample_context(), dtype=float)
        own = self._np_random
        self._np_random = rng
        try:
            return np.array(self._sample_context(), dtype=float)
        finally:
            self._np_random = own

    @abc.abstractmethod
    def success_tolerances(self) -> dict[str, float]:
        """Terminal metric (``info`` key) -> tolerance of this env's success criterion (the
        episodic success objective and the error margins read it; a task must state it)."""

    @abc.abstractmethod
    def _success(self) -> bool:
        """Instantaneous success condition."""

    @abc.abstractmethod
    def _task_reward_terms(self) -> tuple[dict[str, float], dict[str, float]]:
        """Dense and terminal task reward terms (floats; same keys every step)."""

    def _reset_task(self) -> None:
        """Place objects and markers for ``self.context`` (default: nothing)."""
        return None

    def _task_obs(self) -> np.ndarray:
        """Task observation (object poses); default empty."""
        return np.zeros(0)

    def _after_observe(self) -> None:
        """Compute quantities shared by ``_success``, the rewards and the metrics (default none).

        Called after every observation (in ``reset`` and ``step``); ``self._tcp`` then holds the
        measured TCP states (narm, 13).
        """
        return None

    def _metrics(self) -> dict[str, float]:
        """Task metrics for ``info`` (default none)."""
        return {}

    def _allowed_contact_geoms(self) -> set[int]:
        """Geoms the arms may touch without the collision penalty (default none)."""
        return set()

    def _batch_terms(self, record: EpisodeRecord) -> BatchTerms | None:
        """Task terms vectorised over the control steps of ``record`` (optional hook).

        Must equal the per-step hooks (``_after_observe``, ``_success``,
        ``_task_reward_terms``, ``_metrics``) row by row, bit for bit; ``None`` (the default)
        makes ``run_targets`` call those hooks after every control step instead. The
        record's arrays may be the env's reusable buffers: valid during the call only (keep
        copies, never the arrays).
        """
        return None
