"""What a run is, in one frozen record: :class:`RunSpec`, to and from JSON and YAML.

A run spec is everything that decides a run's result: the task, the primitive, the mode, the
θ layout, the objective, the step-based env's options, the seed, the budget and the
settings of the method (CMA-ES or RL). It replaces the ``|``-joined ``task_id``/``run_id``
strings: ``results.json`` carries :attr:`RunSpec.run_id` (canonical JSON of
:meth:`RunSpec.identity`), every run folder a ``config.yaml`` (:meth:`RunSpec.to_yaml`) that
reproduces the run with ``mp-gym optimize --config`` or ``mp-gym train-rl --config``.

Validation is at the boundary: unknown keys and wrong types are refused naming the key and
the expected type; values are checked as the constructor checks them.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Mapping
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Any, ClassVar

__all__ = ["MODES", "PARTS", "RunSpec"]

MODES = ("contextual", "oracle")
"""Episodic modes: one shared imitation whose start and goal follow the context (the held-out
protocol), or the oracle that imitates the scripted demonstrator on each test context itself
(an upper bound, never held out)."""
PARTS = ("weights", "goal", "duration")
METHODS = ("cmaes", "rl")
OBJECTIVES = ("success", "return")
RL_MODES = ("episodic", "residual")
ALGOS = ("ppo", "sac")
DEFAULT_ALGO = {"episodic": "ppo", "residual": "sac"}
DEFAULT_BUDGET = {"cmaes": 300}
MAX_FILE_BYTES = 1_000_000
"""Largest run spec file read (bytes)."""

_RENAMED_MODES = {"per_context": "oracle"}


def check_mode(mode: Any, name: str = "mode") -> str:
    """``mode`` as one of :data:`MODES`; the old name ``per_context`` gets a pointer to the
    new one (``oracle``)."""
    if isinstance(mode, str) and mode in _RENAMED_MODES:
        raise ValueError(f"`{name}` {mode!r} was renamed {_RENAMED_MODES[mode]!r} (it imitates "
                         "the demonstrator on the test context itself: an oracle, not held "
                         f"out); use {name}={_RENAMED_MODES[mode]!r} or 'contextual'")
    if not isinstance(mode, str) or mode not in MODES:
        raise ValueError(f"`{name}` must be one of {MODES}; got {mode!r}")
    return mode


# (types, description) of every field; None in the types: the field may be null
_NUMBER = (int, float)
_TYPES: dict[str, tuple[tuple[type | None, ...], str]] = {
    "env_id": ((str,), "a task id string"),
    "method": ((str,), "a string"),
    "primitive": ((str, None), "a primitive name string or null"),
    "mode": ((str,), "a string"),
    "learn": ((list, tuple), "a list of strings"),
    "objective": ((str,), "a string"),
    "env_kwargs": ((dict,), "a mapping"),
    "seed": ((int,), "an integer"),
    "budget": ((int, None), "an integer"),
    "context_seed": ((int, None), "an integer or null"),
    "contexts_per_candidate": ((int,), "an integer"),
    "sigma0": (_NUMBER, "a number"),
    "target_success": ((*_NUMBER, None), "a number or null"),
    "search_scale": ((str,), "a string"),
    "algo": ((str, None), "a string or null"),
    "rl_mode": ((str,), "a string"),
    "residual_position": (_NUMBER, "a number"),
    "residual_rotation": (_NUMBER, "a number"),
    "residual_cost": (_NUMBER, "a number"),
    "algo_kwargs": ((dict,), "a mapping"),
}


def _check_type(key: str, value: Any) -> None:
    types, what = _TYPES[key]
    ok = (value is None and None in types) or (
        value is not None and not isinstance(value, bool)
        and isinstance(value, tuple(t for t in types if t is not None)))
    if not ok:
        raise ValueError(f"run spec key `{key}` must be {what}; got {type(value).__name__} "
                         f"{value!r}")


def _json_value(value: Any, where: str) -> Any:
    """``value`` if it is plain JSON data (round trips exactly), else ``ValueError``."""
    try:
        text = json.dumps(value, sort_keys=True, allow_nan=False)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"run spec key `{where}` must hold JSON data (strings, numbers, lists, "
                         f"mappings); {exc}") from None
    return json.loads(text)


@dataclass(frozen=True)
class RunSpec:
    """One CMA-ES or RL run of a task, frozen.

    Parameters
    ----------
    env_id : str
        Task id, e.g. ``"mp_gym/PandaReach-v0"`` (stored as the step-based id).
    method : {"cmaes", "rl"}
    primitive : str, optional
        Default (and stored): the task's own primitive.
    mode : {"contextual", "oracle"}
        How θ = 0 is built, see :class:`~mp_gym.episodic.EpisodicMPEnv`.
    learn : tuple of {"weights", "goal", "duration"}
    objective : {"success", "return"}
    env_kwargs : dict
        Options of the step-based task (JSON values), e.g. ``{"episode_duration": 2.0}``.
    seed : int
    budget : int, optional
        Episodes (CMA-ES, default 300) or environment steps (RL, required).
    context_seed : int, optional
        CMA-ES: refine on the context of ``reset(seed=context_seed)`` only.
    contexts_per_candidate : int
        CMA-ES without ``context_seed``: contexts sampled per candidate.
    sigma0, target_success, search_scale
        CMA-ES settings of :func:`mp_gym.pipeline.refine`.
    algo : {"ppo", "sac"}, optional
        RL: default ``ppo`` for ``rl_mode="episodic"``, ``sac`` for ``"residual"``.
    rl_mode : {"episodic", "residual"}
    residual_position, residual_rotation, residual_cost, algo_kwargs
        RL settings of :class:`~mp_gym._rl._setup.RLConfig`.

    Examples
    --------
    >>> from mp_gym.specs import RunSpec
    >>> spec = RunSpec("mp_gym/PandaReach-v0", budget=64)
    >>> spec.primitive, spec.mode
    ('CartesianDMP', 'contextual')
    >>> RunSpec.from_json(spec.to_json()) == spec
    True
    """

    env_id: str
    method: str = "cmaes"
    primitive: str | None = None
    mode: str = "contextual"
    learn: tuple[str, ...] = PARTS
    objective: str = "success"
    env_kwargs: Mapping[str, Any] = field(default_factory=dict)
    seed: int = 0
    budget: int | None = None
    context_seed: int | None = None
    contexts_per_candidate: int = 4
    sigma0: float = 0.2
    target_success: float | None = 1.0
    search_scale: str = "task"
    algo: str | None = None
    rl_mode: str = "episodic"
    residual_position: float = 0.01
    residual_rotation: float = 0.05
    residual_cost: float = 0.5
    algo_kwargs: Mapping[str, Any] = field(default_factory=dict)

    COMMON: ClassVar[tuple[str, ...]] = ("env_id", "method", "primitive", "mode", "learn",
                                         "objective", "env_kwargs", "seed", "budget")
    METHOD_KEYS: ClassVar[dict[str, tuple[str, ...]]] = {
        "cmaes": ("context_seed", "contexts_per_candidate", "sigma0", "target_success",
                  "search_scale"),
        "rl": ("algo", "rl_mode", "residual_position", "residual_rotation", "residual_cost",
               "algo_kwargs"),
    }
    RESUMABLE: ClassVar[tuple[str, ...]] = ("budget", "target_success")
    """Keys a resumed run may change (not part of :meth:`identity`)."""

    def __post_init__(self) -> None:
        from mp_gym.specs import task_spec

        for f in fields(self):
            value = getattr(self, f.name)
            if isinstance(value, list) and f.name == "learn":
                value = tuple(value)
            _check_type(f.name, value)
            object.__setattr__(self, f.name, value)
        task = task_spec(self.env_id)
        object.__setattr__(self, "env_id", task.env_id)
        if self.method not in METHODS:
            raise ValueError(f"run spec key `method` must be one of {METHODS}; got "
                             f"{self.method!r}")
        primitive = task.default_primitive if self.primitive is None else self.primitive
        if primitive not in task.primitives:
            raise ValueError(f"run spec key `primitive` must be one of {task.primitives} for "
                             f"{task.env_id}; got {primitive!r}")
        object.__setattr__(self, "primitive", primitive)
        check_mode(self.mode)
        if not self.learn or any(not isinstance(p, str) or p not in PARTS for p in self.learn):
            raise ValueError(f"run spec key `learn` must be a non-empty list of {PARTS}; got "
                             f"{list(self.learn)!r}")
        if len(set(self.learn)) != len(self.learn):
            raise ValueError(f"run spec key `learn` repeats a part: {list(self.learn)!r}")
        for key, choices in (("objective", OBJECTIVES), ("search_scale", ("task", "uniform")),
                             ("rl_mode", RL_MODES)):
            if getattr(self, key) not in choices:
                raise ValueError(f"run spec key `{key}` must be one of {choices}; got "
                                 f"{getattr(self, key)!r}")
        algo = DEFAULT_ALGO[self.rl_mode] if self.algo is None else self.algo
        if algo not in ALGOS:
            raise ValueError(f"run spec key `algo` must be one of {ALGOS}; got {algo!r}")
        object.__setattr__(self, "algo", algo)
        budget = DEFAULT_BUDGET.get(self.method) if self.budget is None else self.budget
        if budget is None:
            raise ValueError(f"run spec key `budget` is required for method {self.method!r}")
        if budget < 1:
            raise ValueError(f"run spec key `budget` must be >= 1; got {budget}")
        object.__setattr__(self, "budget", budget)
        for key, low in (("seed", 0), ("contexts_per_candidate", 1), ("context_seed", 0)):
            value = getattr(self, key)
            if value is not None and value < low:
                raise ValueError(f"run spec key `{key}` must be >= {low}; got {value}")
        for key in ("sigma0", "residual_position", "residual_rotation", "residual_cost",
                    "target_success"):
            value = getattr(self, key)
            if value is None:
                continue
            zero_ok = key in ("residual_cost", "target_success")
            if not math.isfinite(value) or value < 0 or (value == 0 and not zero_ok):
                raise ValueError(f"run spec key `{key}` must be a finite number "
                                 f"{'>= 0' if zero_ok else '> 0'}; got {value}")
            object.__setattr__(self, key, float(value))
        for key in ("env_kwargs", "algo_kwargs"):
            value = _json_value(dict(getattr(self, key)), key)
            if any(not isinstance(k, str) for k in getattr(self, key)):
                raise ValueError(f"run spec key `{key}` must have string keys")
            object.__setattr__(self, key, value)

    # ------------------------------------------------------------------ equality, identity
    def __eq__(self, other: object) -> bool:
        return isinstance(other, RunSpec) and self.to_json() == other.to_json()

    def __hash__(self) -> int:
        return hash(self.run_id)

    def keys(self) -> tuple[str, ...]:
        """The keys of this run's method (common keys first)."""
        return (*self.COMMON, *self.METHOD_KEYS[self.method])

    def to_json(self) -> dict[str, Any]:
        """A JSON-able dict of the keys of this run's method (round trips through
        :meth:`from_json`)."""
        out = {}
        for key in self.keys():
            value = getattr(self, key)
            out[key] = list(value) if isinstance(value, tuple) else (
                dict(value) if isinstance(value, Mapping) else value)
        return out

    def identity(self) -> dict[str, Any]:
        """What a resumed run must match: :meth:`to_json` without :attr:`RESUMABLE` keys."""
        return {k: v for k, v in self.to_json().items() if k not in self.RESUMABLE}

    @property
    def run_id(self) -> str:
        """Canonical JSON of :meth:`identity` (sorted keys): the checkpoint's run key."""
        return json.dumps(self.identity(), sort_keys=True, separators=(",", ":"))

    def replace(self, **changes: Any) -> RunSpec:
        """A copy with ``changes`` (validated); ``None`` values leave a key unchanged."""
        return replace(self, **{k: v for k, v in changes.items() if v is not None})

    # ------------------------------------------------------------------ documents
    @classmethod
    def from_json(cls, document: Any, *, source: str = "run spec") -> RunSpec:
        """Inverse of :meth:`to_json`; ``ValueError`` naming the key for unknown keys, keys of
        the other method, wrong types and bad values."""
        if not isinstance(document, Mapping):
            raise ValueError(f"{source} must be a mapping of keys to values; got "
                             f"{type(document).__name__}")
        unknown = sorted(str(k) for k in document if k not in _TYPES)
        if unknown:
            raise ValueError(f"{source}: unknown key(s) {unknown}; known: "
                             f"{sorted(_TYPES)}")
        method = document.get("method", "cmaes")
        if method in cls.METHOD_KEYS:
            foreign = sorted(k for k in document
                             if k not in (*cls.COMMON, *cls.METHOD_KEYS[method]))
            if foreign:
                raise ValueError(f"{source}: key(s) {foreign} do not apply to method "
                                 f"{method!r}")
        if "env_id" not in document:
            raise ValueError(f"{source}: the key `env_id` is required")
        for key, value in document.items():
            _check_type(key, value)
        try:
            return cls(**dict(document))
        except ValueError as exc:
            raise ValueError(f"{source}: {exc}") from None

    @classmethod
    def from_run_id(cls, run_id: Any, *, source: str = "run id") -> RunSpec:
        """The spec of a :attr:`run_id` string (as ``results.json`` stores it)."""
        if not isinstance(run_id, str):
            raise ValueError(f"{source} must be a string; got {type(run_id).__name__} "
                             f"{run_id!r}")
        try:
            document = json.loads(run_id)
        except ValueError:
            raise ValueError(f"{source} {run_id[:80]!r} is not a run spec (results of an "
                             "older mp_gym? rerun the optimisation)") from None
        return cls.from_json(document, source=source)

    def to_yaml(self) -> str:
        """The spec as a YAML document (keys in :meth:`keys` order)."""
        import yaml

        return yaml.safe_dump(self.to_json(), sort_keys=False, default_flow_style=None)

    @classmethod
    def from_yaml(cls, text: str, *, source: str = "run spec") -> RunSpec:
        """Inverse of :meth:`to_yaml` (safe loader)."""
        import yaml

        if len(text) > MAX_FILE_BYTES:
            raise ValueError(f"{source} is larger than {MAX_FILE_BYTES} bytes")
        try:
            document = yaml.safe_load(text)
        except yaml.YAMLError as exc:
            raise ValueError(f"{source} is not valid YAML: {exc}") from None
        return cls.from_json(document, source=source)

    @classmethod
    def read(cls, path: str | os.PathLike[str]) -> RunSpec:
        """A spec from a ``.yaml``/``.yml`` or ``.json`` file; ``ValueError`` if unreadable."""
        path = Path(path)
        try:
            if path.stat().st_size > MAX_FILE_BYTES:
                raise ValueError(f"{path} is larger than {MAX_FILE_BYTES} bytes")
            text = path.read_text()
        except (OSError, UnicodeDecodeError) as exc:
            raise ValueError(f"cannot read the run spec {path}: {exc}") from None
        if path.suffix == ".json":
            try:
                document = json.loads(text)
            except ValueError as exc:
                raise ValueError(f"{path} is not valid JSON: {exc}") from None
            return cls.from_json(document, source=str(path))
        return cls.from_yaml(text, source=str(path))

    def write(self, path: str | os.PathLike[str]) -> None:
        """Write :meth:`to_yaml` to ``path`` atomically."""
        from mp_gym._files import atomic_write_bytes

        atomic_write_bytes(path, self.to_yaml().encode(), make_parents=True)
