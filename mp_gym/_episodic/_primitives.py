"""The imitated primitives of an episodic env, and θ → pose targets as a pure function.

:class:`ImitationTable` builds, per context, the primitive whose θ = 0 is the imitation there
(oracle: the demonstration of that context; contextual: one shared imitation per reference
context with the start and goal of the context) and caches it, never to be changed again:
:meth:`ImitationTable.poses` rolls θ out without changing it (a compiled primitive
from θ's configuration directly, any other on a fresh :func:`copy_primitive`).
"""

from __future__ import annotations

import copy
from collections import OrderedDict
from collections.abc import Sequence
from typing import Any

import numpy as np

from mp_gym._specs._task import TaskAdapter
from mp_gym.policies._kernel_primitive import KernelPrimitive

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
        """Pose targets (len(times), n_arms, 7) of θ applied to the imitation at ``context``
        (``times``: the control-step grid from 0); nothing cached changes.

        A compiled primitive (:class:`~mp_gym.policies._kernel_primitive.KernelPrimitive`,
        no coupling or a compiled one) rolls out θ's weights, goal and duration directly
        (``open_loop_batch`` of one member: no copy, bit-identical to ``open_loop`` of a
        configured copy); any other primitive is applied to a fresh :func:`copy_primitive`.
        """
        base, space, coupling = self.entry(context)
        run_t = float(times[-1])
        if _batchable(base, coupling):
            weights, goal, tau = space.config(theta)
            _, Y = base.open_loop_batch(weights[None], goal[None], np.array([tau]),
                                        run_t=run_t, coupling_term=coupling)
            Y = Y[0]
        else:
            primitive = space.apply(copy_primitive(base), theta)
            _, Y = primitive.open_loop(run_t=run_t, coupling_term=coupling)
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
        if isinstance(base, KernelPrimitive):  # θ's duration without a copy (as apply sets it)
            return float(space.config(theta).execution_time / space.base_execution_time)
        primitive = space.apply(copy_primitive(base), theta)
        return float(primitive.execution_time_ / space.base_execution_time)


def _batchable(primitive: Any, coupling: Any) -> bool:
    """Whether ``open_loop_batch`` can roll out θ (a compiled primitive and coupling)."""
    return isinstance(primitive, KernelPrimitive) and (
        coupling is None or getattr(coupling, "_kernel_spec", None) is not None)
