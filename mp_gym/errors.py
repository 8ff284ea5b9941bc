"""Exceptions of mp_gym.

Every exception derives from :class:`MPGymError` and from the built-in exception it refines,
so ``except ValueError`` keeps working for callers that do not know mp_gym.
This module is a leaf: it imports nothing, so every sub-package may use it.
"""

__all__ = [
    "EvaluatorError",
    "MPGymError",
    "NonFiniteStateError",
    "NotImitatedError",
    "PersistenceError",
    "SimulationDivergedError",
]


class MPGymError(Exception):
    """Base class of all errors raised by mp_gym."""


class NotImitatedError(MPGymError, ValueError, AttributeError):
    """Learned state (``weights_``, ...) was used before ``imitate`` or ``set_weights``."""


class NonFiniteStateError(MPGymError, ValueError):
    """A primitive's integrated state became NaN or infinite (gains, weights or steps too large)."""


class PersistenceError(MPGymError, ValueError):
    """A file or dictionary could not be turned back into an mp_gym object."""


class SimulationDivergedError(MPGymError, RuntimeError):
    """The physics produced non-finite state."""


class EvaluatorError(MPGymError, RuntimeError):
    """An evaluator could not run episodes at all (e.g. the worker factory failed)."""
