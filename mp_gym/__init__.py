"""mp_gym: imitation learning and refinement of Cartesian robot movements.

The package has three pillars:

- :mod:`mp_gym.policies`: movement primitives (DMP, Cartesian DMP, dual Cartesian DMP,
  ProMP, ProDMP) as parametric policies with compiled kernels;
- :mod:`mp_gym.envs`: MuJoCo Gymnasium environments for single- and dual-arm tasks;
- this package: the glue (episodic environments, fit-then-optimize pipelines, the ``mp-gym``
  command).

Importing :mod:`mp_gym` imports neither gymnasium nor mujoco. Its side effects: the
Gymnasium ids (``mp_gym/PandaReach-v0``, ...) are registered, at once if gymnasium is already
imported, else when it is (see :mod:`mp_gym._registration`); and on a Linux machine without a
display and without ``MUJOCO_GL`` it sets ``MUJOCO_GL=egl`` (or ``osmesa``) so that
``render()`` works headless (:mod:`mp_gym._gl`; a ``MUJOCO_GL`` of your own always wins).
"""

from mp_gym import _gl

_gl.select_platform()  # before anything imports mujoco

from mp_gym import _registration  # noqa: E402  (registers the Gymnasium ids)
from mp_gym._version import __version__  # noqa: E402
from mp_gym.errors import (  # noqa: E402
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

_registration.install()


def __getattr__(name: str) -> object:
    # lazy: the episodic env imports mujoco, ``import mp_gym`` must not
    if name == "make_episodic":
        from mp_gym.episodic import make_episodic

        return make_episodic
    raise AttributeError(f"module 'mp_gym' has no attribute {name!r}")
