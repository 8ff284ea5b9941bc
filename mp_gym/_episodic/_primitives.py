"""The imitated primitives of an episodic env, and θ → pose targets as a pure function.

:class:`ImitationTable` builds, per context, the primitive whose θ = 0 is the imitation there
(oracle: the demonstration of that context; contextual: one shared imitation per reference
context with the start and goal of the context) and caches it, never to be changed again:
:meth:`ImitationTable.poses` applies θ to a fresh :func:`copy_primitive`.
"""

from __future__ import annotations

import copy
from collections import OrderedDict
from collections.abc import Sequence
from typing import Any

import numpy as np

from mp_gym._specs._task import TaskAdapter

__all__ = ["ImitationTable", "copy_primitive"]

_CACHE_SIZE = 512
"""Imitated primitives kept per env (oracle mode), least recently used dropped."""


def copy_primitive(primitive: Any) -> Any:
    """An independent copy of an imitated primitive (rollouts bit-identical to the original).

    The compiled DMPs copy through their own dictionary form (``to_dict``/``from_dict``, the
    persistence format); :class:`~mp_gym._episodic._promp_pose.PoseProMP` is plain Python.
    """
    if hasattr(primitive, "to_dict"):
        return type(primitive).from_dict(primitive.to_dict())
    return copy.deepcopy(primitive)


class ImitationTable:
    """Context -> (θ = 0 primitive, its parameter space, coupling term), built on demand.

    Parameters
    ----------
    adapter : TaskAdapter
    env : MPGymEnv
        The step-based task (read only).
    primitive_name : str
        ``"ProMP"``, ``"ProDMP"``, ``"DualProMP"``, ``"DualProDMP"`` (the pose wrappers of
        :mod:`mp_gym._episodic._kinds`) or a class name of :mod:`mp_gym.policies`.
    mode : {"contextual", "oracle"}
    learn : sequence of str
    n_weights_per_dim : int
    space_kwargs : dict
        ``weight_bound``, ``goal_bound``, ``duration_bounds`` of the parameter space.
    """

    def __init__(self, adapter: TaskAdapter, env: Any, primitive_name: str, mode: str,
                 learn: Sequence[str], n_weights_per_dim: int,
                 space_kwargs: dict[str, Any]) -> None:
        self.adapter, self.env = adapter, env
        self.primitive_name, self.mode, self.learn = primitive_name, mode, tuple(learn)
        self.n_weights_per_dim = n_weights_per_dim
        self._space_kwargs = dict(space_kwargs)
        # never mutated after insertion
        self._cache: OrderedDict[bytes, tuple[Any, Any, Any]] = OrderedDict()
        self._shared: dict[bytes, Any] = {}  # contextual: reference context -> imitation

    def _imitate(self, context: np.ndarray, demo: tuple[np.ndarray, np.ndarray] | None = None
                 ) -> Any:
        from mp_gym import policies

        T, Y = self.adapter.demonstration(self.env, context) if demo is None else demo
        from mp_gym._episodic._kinds import pose_primitive_class

        cls = pose_primitive_class(self.primitive_name) or getattr(policies, self.primitive_name)
        dmp = cls(execution_time=float(T[-1]), dt=self.env.dt,
                  n_weights_per_dim=self.n_weights_per_dim)
        return dmp.imitate(T, Y)

    def entry(self, context: np.ndarray) -> tuple[Any, Any, Any]:
        """(primitive, parameter space, coupling) whose θ = 0 is the imitation at ``context``.

        The primitive is the cached original: apply θ only to a :func:`copy_primitive`.
        """
        key = np.asarray(context, dtype=float).tobytes()
        hit = self._cache.get(key)
        if hit is not None:
            self._cache.move_to_end(key)
            return hit
        moved = None if self.mode == "oracle" else \
            self.adapter.contextual_demonstration(self.env, context)
        if self.mode == "oracle" or moved is not None:
            primitive = self._imitate(context, moved)
        else:
            reference = self.adapter.contextual_reference(self.env, context)
            shared = self._shared.get(reference.tobytes())
            if shared is None:
                shared = self._shared[reference.tobytes()] = self._imitate(reference)
            primitive = copy_primitive(shared)
            primitive.configure(start_y=self.adapter.start(self.env, context),
                                goal_y=self.adapter.goal(self.env, context))
        entry = (primitive, primitive.parameter_space(self.learn, **self._space_kwargs),
                 self.adapter.coupling(self.env, context))
        self._cache[key] = entry
        if len(self._cache) > _CACHE_SIZE:
            self._cache.popitem(last=False)
        return entry

    def poses(self, theta: np.ndarray, context: np.ndarray, times: np.ndarray) -> np.ndarray:
        """Pose targets (len(times), n_arms, 7) of θ applied to a fresh copy of the imitation
        at ``context`` (``times``: the control-step grid from 0)."""
        base, space, coupling = self.entry(context)
        primitive = space.apply(copy_primitive(base), theta)
        _, Y = primitive.open_loop(run_t=float(times[-1]), coupling_term=coupling)
        n = times.size
        if Y.shape[0] < n:  # the time grid may end one sample early
            Y = np.vstack([Y, np.repeat(Y[-1:], n - Y.shape[0], axis=0)])
        return Y[:n].reshape(n, self.env.n_arms, 7)

    def applied(self, theta: np.ndarray, context: np.ndarray) -> Any:
        """A fresh copy of the imitation at ``context`` with θ applied (for replanning)."""
        base, space, _ = self.entry(context)
        return space.apply(copy_primitive(base), theta)

    def time_scale(self, theta: np.ndarray, context: np.ndarray) -> float:
        """θ's execution-time scale of the imitation at ``context`` (1 without a ``duration``
        part), from a copy: the cached primitive is not changed."""
        base, space, _ = self.entry(context)
        if "duration" not in space.slices:
            return 1.0
        primitive = space.apply(copy_primitive(base), theta)
        return float(primitive.execution_time_ / space.base_execution_time)
