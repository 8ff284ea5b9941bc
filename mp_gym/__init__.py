"""mp_gym: imitation learning and refinement of Cartesian robot movements.

The package has three pillars:

- :mod:`mp_gym.policies`: movement primitives (DMP, Cartesian DMP, dual Cartesian DMP,
  ProMP, ProDMP) as parametric policies with compiled kernels;
- :mod:`mp_gym.envs`: MuJoCo Gymnasium environments for single- and dual-arm tasks;
- this package: the glue (episodic environments, fit-then-optimize pipelines, the ``mp-gym``
  command).

Importing :mod:`mp_gym` has no side effect beyond registering the Gymnasium environment ids.
"""

from mp_gym import _registration  # noqa: F401  (registers the Gymnasium ids)
from mp_gym._version import __version__
from mp_gym.errors import (
    MPGymError,
    NonFiniteStateError,
    NotImitatedError,
    PersistenceError,
    SimulationDivergedError,
)

__all__ = [
    "MPGymError",
    "NonFiniteStateError",
    "NotImitatedError",
    "PersistenceError",
    "SimulationDivergedError",
    "__version__",
    "make_episodic",
]


def __getattr__(name: str) -> object:
    # lazy: the episodic env imports mujoco, ``import mp_gym`` must not
    if name == "make_episodic":
        from mp_gym.episodic import make_episodic

        return make_episodic
    raise AttributeError(f"module 'mp_gym' has no attribute {name!r}")
