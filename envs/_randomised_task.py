"""``RandomisedTask``: the constructor option and pickling of a task with randomised physics.

Mixed in before :class:`~mp_gym.envs._randomise.RandomisedPhysics` by the tasks whose
``randomise`` is a constructor option and whose episode physics travels with a pickled env
(re-applied to the model on unpickling). Task-specific state extends ``__init__`` (set its
attributes, then ``super().__init__(randomise=randomise, **kwargs)``), ``__getstate__`` and
``__setstate__`` (after ``super()``: the physics is then restored and ``mj_forward`` run).
"""

from __future__ import annotations

from typing import Any

import mujoco

from mp_gym.envs._randomise import RandomisedPhysics

__all__ = ["RandomisedTask"]


class RandomisedTask(RandomisedPhysics):
    """A task with randomised physics (mixed in before :class:`~mp_gym.envs._base.MPGymEnv`).

    Parameters
    ----------
    randomise : bool
        Draw the physics parameters at every reset (default); ``False`` uses the nominal ones.
    **kwargs
        Options of :class:`~mp_gym.envs._base.MPGymEnv`.
    """

    def __init__(self, *, randomise: bool = True, **kwargs: Any) -> None:
        self._init_physics(randomise)
        super().__init__(**kwargs)  # type: ignore[call-arg]
        self._init_kwargs.update(randomise=self.randomise)  # type: ignore[attr-defined]

    def __getstate__(self) -> dict[str, Any]:
        state = super().__getstate__()  # type: ignore[misc]
        state["physics"] = self._physics_state()
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        super().__setstate__(state)  # type: ignore[misc]
        self._restore_physics(state["physics"])
        mujoco.mj_forward(self.model, self.data)  # type: ignore[attr-defined]
