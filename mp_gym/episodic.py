"""Episodic MP environments: one action = one primitive parameter vector θ = one episode.

``make_episodic(env_id, primitive=..., learn=..., reward_variant=..., mode=..., execution=...)``
returns an :class:`EpisodicMPEnv`; registered ids ``mp_gym/<Task>-<Primitive>-v0`` build the
same env through ``gymnasium.make``. :class:`EpisodeFactory` is the picklable recipe for the
evaluators of :mod:`mp_gym.evaluators` and :func:`mp_gym.optimize.optimize`.
"""

from mp_gym._episodic._env import MODES, PRIMITIVES, EpisodeBatch, EpisodicMPEnv
from mp_gym._episodic._factory import EpisodeFactory, EpisodeRunner, make_episodic

__all__ = [
    "MODES",
    "PRIMITIVES",
    "EpisodeBatch",
    "EpisodeFactory",
    "EpisodeRunner",
    "EpisodicMPEnv",
    "make_episodic",
]
