"""Randomised physics per episode: seeded ranges, on by default, fixable through ``reset``.

Every task declares its ranges as a :class:`PhysicsRanges` (name -> ``(low, high, nominal)``)
and mixes in :class:`RandomisedPhysics`. At each ``reset`` the parameters are drawn uniformly
from ``self.np_random`` (after the context), so the same seed gives the same physics; they are
written into the *compiled* model (masses, inertias, friction, geom sizes) and into the initial
state (joint noise) by the task's ``_apply_physics`` — the model is never rebuilt.

Control through ``reset(options=...)``:

- ``options={"physics": {"object_mass": 1.1}}`` fixes some parameters (the others are drawn);
- ``options={"physics": "nominal"}`` uses every nominal value (no randomisation);
- the constructor argument ``randomise=False`` makes ``"nominal"`` the default.

A value outside its range, an unknown name or a non-finite value raises ``ValueError`` naming
the parameter, its range and the value. ``reset`` returns the parameters in
``info["physics"]`` and they stay in ``env.physics``.

Joint noise parameters (``joint_noise``) are the *standard deviation* (rad) of a zero-mean
normal perturbation of the arm's start configuration, drawn after the other parameters; the
perturbation is bounded to ±2 standard deviations.
"""

from __future__ import annotations

import abc
import math
from collections.abc import Mapping
from typing import Any

import numpy as np

__all__ = ["PhysicsRanges", "RandomisedPhysics", "refresh_constants"]


def refresh_constants(model: Any, data: Any) -> None:
    """Recompute the model's derived constants after a mass change (``mj_setConst``).

    ``mj_setConst`` uses ``data`` as scratch space; the integration state is saved and
    restored around it, so the call is safe at any time (no rebuild, about 0.1 ms).
    """
    import mujoco

    kind = mujoco.mjtState.mjSTATE_INTEGRATION
    state = np.zeros(mujoco.mj_stateSize(model, kind))
    mujoco.mj_getState(model, data, state, kind)
    mujoco.mj_setConst(model, data)
    mujoco.mj_setState(model, data, state, kind)


class PhysicsRanges:
    """Named uniform ranges with a nominal value each.

    Parameters
    ----------
    ranges : mapping of str to (float, float, float)
        ``name -> (low, high, nominal)`` with ``low <= nominal <= high``.
    """

    def __init__(self, ranges: Mapping[str, tuple[float, float, float]]) -> None:
        self.ranges: dict[str, tuple[float, float, float]] = {}
        for name, (low, high, nominal) in ranges.items():
            low, high, nominal = float(low), float(high), float(nominal)
            if not (low <= nominal <= high):
                raise ValueError(f"range {name!r}: need low <= nominal <= high; got "
                                 f"({low}, {high}, {nominal})")
            self.ranges[name] = (low, high, nominal)

    def nominal(self) -> dict[str, float]:
        """Every parameter at its nominal value."""
        return {name: r[2] for name, r in self.ranges.items()}

    def check(self, name: str, value: Any) -> float:
        """``value`` as a float inside the range of ``name``; ``ValueError`` otherwise."""
        if name not in self.ranges:
            raise ValueError(
                f"unknown physics parameter {name!r}; the task's parameters are "
                f"{sorted(self.ranges)}"
            )
        low, high, _ = self.ranges[name]
        try:
            v = float(value)
        except (TypeError, ValueError):
            raise ValueError(f"physics parameter {name!r} must be a real number; got {value!r}"
                             ) from None
        if not math.isfinite(v) or not (low <= v <= high):
            raise ValueError(
                f"physics parameter {name!r} must lie in [{low}, {high}]; got {value!r}"
            )
        return v

    def draw(self, rng: np.random.Generator, fixed: Any = None) -> dict[str, float]:
        """Draw every parameter uniformly from ``rng``; ``fixed`` overrides some (or all).

        ``fixed`` is ``None`` (all drawn), ``"nominal"`` (none drawn) or a mapping of names to
        values. The generator is advanced by one draw per parameter in every case, so fixing a
        parameter leaves the others' values unchanged.
        """
        if fixed is not None and not isinstance(fixed, (str, Mapping)):
            raise ValueError(
                f"`options['physics']` must be a dict of parameters or 'nominal'; got {fixed!r}"
            )
        if isinstance(fixed, str) and fixed != "nominal":
            raise ValueError(f"`options['physics']` must be a dict or 'nominal'; got {fixed!r}")
        overrides = {} if not isinstance(fixed, Mapping) else {
            name: self.check(name, value) for name, value in fixed.items()
        }
        out = {}
        for name, (low, high, nominal) in self.ranges.items():
            drawn = float(rng.uniform(low, high))
            if fixed == "nominal":
                drawn = nominal
            out[name] = overrides.get(name, drawn)
        return out

    def describe(self) -> str:
        """A table (markdown rows) of the ranges, for documentation."""
        return "\n".join(
            f"| `{n}` | [{lo:g}, {hi:g}] | {nom:g} |" for n, (lo, hi, nom) in self.ranges.items()
        )


class RandomisedPhysics(abc.ABC):
    """Mixin for :class:`~mp_gym.envs._base.MPGymEnv` tasks with randomised physics.

    The task sets ``physics_ranges`` (class attribute, :class:`PhysicsRanges`), calls
    :meth:`_init_physics` in ``__init__`` before ``super().__init__``, calls
    :meth:`_draw_physics` at the start of ``_reset_task`` and implements
    ``_apply_physics(params)`` (write the parameters into ``self.model`` / ``self.data``).
    """

    physics_ranges: PhysicsRanges

    def _init_physics(self, randomise: bool) -> None:
        if not isinstance(randomise, (bool, np.bool_)):
            raise ValueError(f"`randomise` must be True or False; got {randomise!r}")
        self.randomise = bool(randomise)
        self.physics = self.physics_ranges.nominal()
        self._physics_request: Any = None
        self._physics_pending = False

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None
              ) -> tuple[np.ndarray, dict[str, Any]]:
        """Gymnasium reset; ``options["physics"]`` fixes physics parameters (module doc)."""
        request = (options or {}).get("physics")
        if request is None and not self.randomise:
            request = "nominal"
        if isinstance(request, Mapping):  # validate before anything changes
            for name, value in request.items():
                self.physics_ranges.check(name, value)
        elif request is not None and request != "nominal":
            raise ValueError(
                f"`options['physics']` must be a dict of parameters or 'nominal'; got {request!r}"
            )
        self._physics_request = request
        self._physics_pending = True
        obs, info = super().reset(seed=seed, options=options)  # type: ignore[misc]
        info["physics"] = dict(self.physics)
        return obs, info

    def _draw_physics(self, n_noise: int = 0) -> dict[str, float]:
        """Draw (once per reset) and apply the episode's physics; returns the parameters.

        With ``n_noise > 0`` also draws the start-configuration noise
        ``self.start_noise`` (n_noise,): standard normal, bounded to ±2, to be scaled by the
        task's ``joint_noise`` parameter (rad).
        """
        if self._physics_pending:
            rng = self.np_random  # type: ignore[attr-defined]
            self.physics = self.physics_ranges.draw(rng, self._physics_request)
            self.start_noise = np.clip(rng.standard_normal(n_noise), -2.0, 2.0)
            self._physics_pending = False
        elif getattr(self, "start_noise", None) is None or len(self.start_noise) != n_noise:
            self.start_noise = np.zeros(n_noise)
        self._apply_physics(self.physics)
        return self.physics

    @abc.abstractmethod
    def _apply_physics(self, params: dict[str, float]) -> None:
        """Write the episode's physics parameters (:class:`PhysicsRanges` names -> values)
        into ``self.model`` / ``self.data``; a task that lacks it cannot be instantiated."""

    def _physics_state(self) -> tuple[dict[str, float], np.ndarray]:
        """Picklable physics of the episode."""
        return dict(self.physics), np.array(getattr(self, "start_noise", np.zeros(0)))

    def _restore_physics(self, state: tuple[dict[str, float], np.ndarray]) -> None:
        """Restore :meth:`_physics_state` and write it into the model."""
        self.physics, self.start_noise = dict(state[0]), np.array(state[1])
        self._apply_physics(self.physics)
