"""Shared behaviour of DMP-like primitives: meta-parameters, time, weights."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, Self

import numpy as np
import numpy.typing as npt

from mp_gym._checks import check_array, check_int, check_positive, check_real
from mp_gym.errors import NotImitatedError
from mp_gym.policies._compat_utils import length_message

__all__ = [
    "DMP_STEP_FUNCTIONS",
    "PointToPointMovement",
    "WeightsMixin",
    "check_dt_pair",
    "check_gains",
    "resolve_step_function",
]

#: Step-function names of the DMP family and the compiled integrator each selects.
#: Every name runs compiled code; the ``-cython`` aliases exist for compatibility.
DMP_STEP_FUNCTIONS: Mapping[str, int] = {"rk4": 1, "euler": 0, "rk4-cython": 1, "euler-cython": 0}


def resolve_step_function(name: Any, valid: Mapping[str, int] = DMP_STEP_FUNCTIONS,
                          argument: str = "step_function") -> int:
    """Integrator code of a step-function name; ``ValueError`` listing the valid names.

    The message opens with the peer's words ("Step function must be in ...") and names the
    argument, the valid values and the given one.
    """
    try:
        return valid[name]
    except (KeyError, TypeError):
        names = ", ".join(repr(k) for k in valid)
        raise ValueError(
            f"Step function must be in [{names}]: `{argument}` must be one of {names}; "
            f"got {name!r}") from None


def check_meta_array(value: Any, name: str, length: int) -> np.ndarray:
    """A meta-parameter vector; a wrong length opens with the peer's "Expected NAME with N
    element(s), got M." and goes on with mp_gym's detail."""
    try:
        return check_array(value, name, (length,))
    except ValueError as exc:
        if np.ndim(value) == 1 and len(value) != length:
            raise ValueError(f"{length_message(name, length, len(value))} {exc}") from None
        raise


def _meta_property(name: str, length_attr: str) -> property:
    """A validated, copy-in-place property for a meta-parameter vector (start_y, goal_y...)."""
    private = "_" + name

    def getter(self: Any) -> np.ndarray:
        return getattr(self, private)

    def setter(self: Any, value: npt.ArrayLike) -> None:
        array = getattr(self, private)
        array[...] = check_meta_array(value, name, getattr(self, length_attr))
        self._meta_changed()

    return property(getter, setter, doc=f"Meta-parameter ``{name}`` (copied in place).")


class PointToPointMovement:
    """Base of discrete (point-to-point) primitives with start and goal meta-parameters.

    Parameters
    ----------
    n_pos_dims : int
        Size of the state ``y`` (7 for a pose with a quaternion).
    n_vel_dims : int
        Size of the velocity ``yd`` (6 for a pose).

    Attributes
    ----------
    t : float
        Current time of the stepwise execution.
    last_t : float or None
        Time of the previous step.
    """

    start_y = _meta_property("start_y", "n_dims")
    start_yd = _meta_property("start_yd", "n_vel_dims")
    start_ydd = _meta_property("start_ydd", "n_vel_dims")
    goal_y = _meta_property("goal_y", "n_dims")
    goal_yd = _meta_property("goal_yd", "n_vel_dims")
    goal_ydd = _meta_property("goal_ydd", "n_vel_dims")

    def __init__(self, n_pos_dims: int, n_vel_dims: int) -> None:
        self.n_dims = n_pos_dims
        self.n_vel_dims = n_vel_dims
        self._shape = (n_pos_dims,)  # cached for the hot paths of step()
        self._vel_shape = (n_vel_dims,)
        self.t = 0.0
        self.last_t: float | None = None
        self._start_y = np.zeros(n_pos_dims)
        self._start_yd = np.zeros(n_vel_dims)
        self._start_ydd = np.zeros(n_vel_dims)
        self._goal_y = np.zeros(n_pos_dims)
        self._goal_yd = np.zeros(n_vel_dims)
        self._goal_ydd = np.zeros(n_vel_dims)

    def _meta_changed(self) -> None:
        """Hook called after a meta-parameter changed (recompute derived quantities)."""

    def configure(
        self,
        t: float | None = None,
        start_y: npt.ArrayLike | None = None,
        start_yd: npt.ArrayLike | None = None,
        start_ydd: npt.ArrayLike | None = None,
        goal_y: npt.ArrayLike | None = None,
        goal_yd: npt.ArrayLike | None = None,
        goal_ydd: npt.ArrayLike | None = None,
    ) -> Self:
        """Set meta-parameters; the given arrays are copied (never aliased).

        Parameters
        ----------
        t : float, optional
            Current time of the stepwise execution.
        start_y, goal_y : array-like, shape (n_dims,), optional
            Start and goal state.
        start_yd, start_ydd, goal_yd, goal_ydd : array-like, shape (n_vel_dims,), optional
            Start and goal velocity and acceleration.

        Returns
        -------
        self

        Raises
        ------
        ValueError
            If a value has the wrong shape or is not finite; nothing is changed then.
        """
        values = {
            "start_y": (start_y, self.n_dims),
            "start_yd": (start_yd, self.n_vel_dims),
            "start_ydd": (start_ydd, self.n_vel_dims),
            "goal_y": (goal_y, self.n_dims),
            "goal_yd": (goal_yd, self.n_vel_dims),
            "goal_ydd": (goal_ydd, self.n_vel_dims),
        }
        checked = {
            name: self._check_meta(name, check_meta_array(value, name, length))
            for name, (value, length) in values.items()
            if value is not None
        }
        new_t = None if t is None else check_real(t, "t")
        for name, array in checked.items():
            getattr(self, "_" + name)[...] = array
        if new_t is not None:
            self.t = new_t
        if checked:
            self._meta_changed()
        return self

    def n_steps_open_loop(self, last_y: npt.ArrayLike, last_yd: npt.ArrayLike, n_steps: int
                          ) -> tuple[np.ndarray, np.ndarray]:
        """Call :meth:`step` ``n_steps`` times, feeding each result back; the last state.

        Returns
        -------
        y, yd : array
            State after the last step (``last_y``, ``last_yd`` for ``n_steps == 0``).
        """
        for _ in range(check_int(n_steps, "n_steps", minimum=0)):
            last_y, last_yd = self.step(last_y, last_yd)
        return np.asarray(last_y), np.asarray(last_yd)

    def _check_meta(self, name: str, value: np.ndarray) -> np.ndarray:
        """Extra validation of one meta-parameter (e.g. unit quaternions); returns it."""
        return value

    # goal offsets used by ParameterSpace; pose primitives override these three
    @property
    def _goal_offset_dims(self) -> int:
        return self.n_dims

    @staticmethod
    def _apply_goal_offset(goal: np.ndarray, offset: np.ndarray) -> np.ndarray:
        return goal + offset

    @staticmethod
    def _goal_offset_of(base_goal: np.ndarray, goal: np.ndarray) -> np.ndarray:
        return goal - base_goal


class WeightsMixin:
    """Access to the forcing-term weights for optimisation (black-box search, RL).

    A new primitive has zero weights, as in ``movement_primitives``: before :meth:`imitate`
    or :meth:`set_weights` it is a plain spring-damper towards its goal (configure start and
    goal, then ``step`` or ``open_loop``).
    """

    _weights_ready: bool = True

    def _weights_array(self) -> np.ndarray:
        return self.forcing_term.weights_

    def _require_weights(self) -> None:
        if not self._weights_ready:
            name = type(self).__name__
            raise NotImitatedError(
                f"{name} has no weights yet: call imitate(T, Y) or set_weights(w) first "
                f"(set_weights(np.zeros({name.lower()}.n_weights)) gives a plain spring-damper)"
            )

    @property
    def n_weights(self) -> int:
        """Total number of forcing-term weights."""
        return int(self._weights_array().size)

    @property
    def weights_(self) -> np.ndarray:
        """Forcing-term weights, shape (n_weight_dims, n_weights_per_dim) (a view)."""
        self._require_weights()
        return self._weights_array()

    def get_weights(self) -> np.ndarray:
        """Flat copy of the weights, shape (n_weights,).

        Zeros before :meth:`imitate` or :meth:`set_weights`.
        """
        self._require_weights()
        return self._weights_array().ravel().copy()

    def set_weights(self, weights: npt.ArrayLike) -> Self:
        """Set the weights from a flat vector of shape (n_weights,) (copied).

        Returns
        -------
        self
        """
        array = self._weights_array()
        array[...] = check_array(weights, "weights", (array.size,)).reshape(array.shape)
        self._weights_ready = True
        self._weights_changed()
        return self

    def _weights_changed(self) -> None:
        """Hook called after the weights changed (e.g. to drop cached forcing terms)."""

    def parameter_space(self, learn: Any = ("weights", "goal", "duration"), **kwargs: Any
                        ) -> Any:
        """The flat parameter vector θ of this primitive for search and RL.

        See :class:`~mp_gym.policies.ParameterSpace` (θ = 0 is the primitive as it is now).
        """
        from mp_gym.policies._parameters import ParameterSpace

        return ParameterSpace(self, learn, **kwargs)


def check_gains(value: Any, n_dims: int, name: str) -> np.ndarray:
    """A gain given as a scalar or per dimension, as a positive vector of length n_dims."""
    array = check_array(value, name, None)
    if array.ndim == 0:
        array = np.full(n_dims, float(array))
    if array.shape != (n_dims,):
        raise ValueError(f"`{name}` must be a scalar or have shape ({n_dims},); got {array.shape}")
    if np.any(array <= 0.0):
        raise ValueError(f"`{name}` must be > 0; got {array.tolist()}")
    return array


def check_dt_pair(dt: Any, int_dt: Any) -> tuple[float, float]:
    """Validate the step size and the Euler sub-step (both > 0)."""
    return check_positive(dt, "dt"), check_positive(int_dt, "int_dt")
