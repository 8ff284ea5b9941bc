"""Episodic MP environments: one action = one primitive parameter vector θ = one episode.

``make_episodic(env_id, primitive=..., learn=..., reward_variant=..., mode=..., execution=...)``
returns an :class:`EpisodicMPEnv`; registered ids ``mp_gym/<Task>-<Primitive>-v0`` build the
same env through ``gymnasium.make``. :class:`EpisodicFactory` is the picklable recipe (an
episode factory in the sense of :mod:`mp_gym.evaluators`) for the evaluators and
:func:`mp_gym.optimize.optimize`; :meth:`EpisodicMPEnv.evaluate` returns the evaluators'
:class:`~mp_gym.evaluators.Evaluation`.
"""

from mp_gym._episodic._env import MODES, PRIMITIVES, EpisodicMPEnv
from mp_gym._episodic._factory import EpisodeRunner, EpisodicFactory, make_episodic
from mp_gym._episodic._primitives import copy_primitive
from mp_gym._evaluators._base import Evaluation

__all__ = [
    "MODES",
    "PRIMITIVES",
    "EpisodeRunner",
    "EpisodicFactory",
    "EpisodicMPEnv",
    "Evaluation",
    "copy_primitive",
    "make_episodic",
]
