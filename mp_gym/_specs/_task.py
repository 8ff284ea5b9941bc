"""What a task is, in one frozen record: :class:`TaskSpec`, and the adapter base class.

A task is a step-based MuJoCo env (``envs/<task>.py``) plus its spec module here
(``mp_gym/_specs/<task>.py``): one :class:`TaskSpec` and the task's :class:`TaskAdapter`.
Registration (:mod:`mp_gym._registration`), the episodic envs, the pipeline and the CLI read
the spec; nothing else lists the tasks. The success tolerances are *not* in the spec: they
are read from the built env (:meth:`TaskSpec.success_tolerances`), so an env option such as
``position_tolerance`` changes the success criterion and the success objective together.

Importing this module imports neither gymnasium nor mujoco.
"""

from __future__ import annotations

import abc
import re
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any

import numpy as np

__all__ = ["TaskAdapter", "TaskSpec"]


class TaskAdapter(abc.ABC):
    """Per-task knowledge of the episodic envs: a context's demonstration, goal and coupling.

    A :class:`TaskAdapter` turns a context into the pose demonstration that the primitive
    imitates (oracle mode), into the primitive's start and goal (contextual mode) and, for
    dual-arm tasks, into the coupling term of the rollout. Methods take the step-based env
    (read-only: an adapter must not change its state) and a context vector.
    """

    @abc.abstractmethod
    def demonstration(self, env: Any, context: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Times (n,) from 0 and poses (n, n_arms * 7) of the movement for ``context``.

        The last time is the primitive's execution time (the movement without the hold).
        """

    @abc.abstractmethod
    def goal(self, env: Any, context: np.ndarray) -> np.ndarray:
        """The primitive's goal (n_arms * 7,) for ``context`` (contextual mode)."""

    def start(self, env: Any, context: np.ndarray) -> np.ndarray:
        """The primitive's start (n_arms * 7,) for ``context`` (contextual mode)."""
        return self.demonstration(env, context)[1][0]

    def coupling(self, env: Any, context: np.ndarray) -> Any:
        """Coupling term of the rollout for ``context`` (default none)."""
        return None

    def contextual_demonstration(self, env: Any, context: np.ndarray
                                 ) -> tuple[np.ndarray, np.ndarray] | None:
        """Contextual mode: a reference demonstration moved to ``context``, to imitate there.

        Default ``None``: the contextual primitive is the reference imitation with its start
        and goal set from the context (:meth:`start`, :meth:`goal`).
        """
        return None

    @staticmethod
    def episode_demonstration(env: Any, context: np.ndarray, demonstrate: Callable[..., tuple]
                              ) -> tuple[np.ndarray, np.ndarray]:
        """Times from 0 and poses of ``demonstrate(env, context, duration=…, from_zero=True)``
        (a scripted demonstrator returning times, poses, gripper) over the whole episode."""
        T, Y, _ = demonstrate(env, context, duration=env.episode_steps * env.dt,
                              from_zero=True)
        return T, Y

    def reference_demonstration(self, env: Any, context: np.ndarray,
                                demonstrate: Callable[..., tuple] | None = None
                                ) -> tuple[np.ndarray, ...]:
        """The reference context of ``context`` (:meth:`contextual_reference`) and its
        demonstration (times, a copy of the poses, then any further items of
        ``demonstrate(env, reference)``, default :meth:`demonstration`), for
        :meth:`contextual_demonstration` to move to ``context``; each reference's
        demonstration is computed once per adapter."""
        reference = self.contextual_reference(env, context)
        cache = self.__dict__.setdefault("_references", {})
        key = reference.tobytes()
        if key not in cache:
            cache[key] = (demonstrate or self.demonstration)(env, reference)
        T, Y, *rest = cache[key]
        return (reference, T, Y.copy(), *rest)

    def reference_context(self, env: Any) -> np.ndarray:
        """The context whose demonstration the contextual primitive imitates (box centre)."""
        return 0.5 * (env.context_low + env.context_high)

    def contextual_reference(self, env: Any, context: np.ndarray) -> np.ndarray:
        """Reference context of the contextual primitive used at ``context`` (default: one)."""
        return self.reference_context(env)

    def invalid(self, contexts: np.ndarray) -> tuple[np.ndarray, str]:
        """Rows (n,) of in-box ``contexts`` the task still rejects, and why (default none)."""
        return np.zeros(len(contexts), dtype=bool), ""

    def gripper_commands(self, env: Any, context: np.ndarray, times: np.ndarray,
                         time_scale: float) -> np.ndarray | None:
        """Gripper action per control step at ``times`` (n,), or ``None`` for the spec's
        constant :attr:`TaskSpec.gripper` (the default).

        ``time_scale`` is θ's execution-time scale of the primitive (1 at θ = 0): timed
        gripper events move with the movement.
        """
        return None


def _frozen(mapping: Mapping[str, float]) -> Mapping[str, float]:
    return MappingProxyType(dict(mapping))


@dataclass(frozen=True)
class TaskSpec:
    """One task: its ids, entry point, episodic adapter, demonstrations and primitive defaults.

    Parameters
    ----------
    name : str
        Task name, e.g. ``"PandaReach"``; the step-based id is ``mp_gym/<name>-v<version>``.
    entry_point : str
        ``"module:Class"`` of the step-based env (a string: no import until ``gym.make``).
    adapter : type of TaskAdapter
        The episodic adapter class of the task.
    primitives : tuple of str
        Primitive names the episodic env supports, the first is the default; each gets the
        registered id ``mp_gym/<name>-<primitive>-v<version>``.
    demo_file : str
        File of the shipped demonstrations in ``mp_gym/assets/demos``.
    n_weights_per_dim : int
        Default basis functions per dimension of the primitive (long movements need more).
    gripper : float
        Constant gripper action (−1 closed … +1 open) of arms with a gripper.
    search_scales : mapping of str to float
        Initial CMA-ES standard deviations per θ part (``weights`` in RMS units,
        ``goal_position`` m, ``goal_rotation`` rad, ``duration`` log scale), see
        :func:`~mp_gym._episodic._search.search_stdevs`; missing parts take the defaults.
    version : int
        Version of the ids.

    Examples
    --------
    >>> from mp_gym.specs import task_spec
    >>> spec = task_spec("mp_gym/PandaReach-v0")
    >>> spec.name, spec.episodic_id("ProMP")
    ('PandaReach', 'mp_gym/PandaReach-ProMP-v0')
    """

    name: str
    entry_point: str
    adapter: type[TaskAdapter]
    primitives: tuple[str, ...]
    demo_file: str
    n_weights_per_dim: int = 10
    gripper: float = 1.0
    search_scales: Mapping[str, float] = field(default_factory=dict)
    version: int = 0

    def __post_init__(self) -> None:
        object.__setattr__(self, "primitives", tuple(self.primitives))
        object.__setattr__(self, "search_scales", _frozen(self.search_scales))

    def __reduce__(self) -> tuple[Any, tuple[Any, ...]]:
        # pickle, copy and cloudpickle (envs hold their spec): the frozen mapping as a dict
        return (type(self), (self.name, self.entry_point, self.adapter, self.primitives,
                             self.demo_file, self.n_weights_per_dim, self.gripper,
                             dict(self.search_scales), self.version))

    @classmethod
    def conventional(cls, name: str, adapter: type[TaskAdapter], primitives: tuple[str, ...],
                     **options: Any) -> TaskSpec:
        """The spec of a task laid out by the convention: its env class ``name`` in
        ``mp_gym.envs.<snake_name>`` and its demonstrations ``<snake_name>.npz``
        (``snake_name``: ``name`` in snake case, e.g. ``panda_reach``); ``options`` are the
        other fields."""
        snake = re.sub(r"(?<!^)(?=[A-Z])", "_", name).lower()
        return cls(name=name, entry_point=f"mp_gym.envs.{snake}:{name}", adapter=adapter,
                   primitives=primitives, demo_file=f"{snake}.npz", **options)

    @property
    def env_id(self) -> str:
        """Id of the step-based env, e.g. ``"mp_gym/PandaReach-v0"``."""
        return f"mp_gym/{self.name}-v{self.version}"

    @property
    def default_primitive(self) -> str:
        """The task's natural primitive (the first of :attr:`primitives`)."""
        return self.primitives[0]

    def episodic_id(self, primitive: str) -> str:
        """Registered id of the episodic env of ``primitive``."""
        return f"mp_gym/{self.name}-{primitive}-v{self.version}"

    def success_tolerances(self, env: Any) -> dict[str, float]:
        """Terminal metric (``info`` key) -> tolerance of the success criterion of the built
        step-based ``env`` (its ``success_tolerances()``): the terms of
        :func:`~mp_gym._episodic._search.success_objective`."""
        return {str(k): float(v) for k, v in env.unwrapped.success_tolerances().items()}
