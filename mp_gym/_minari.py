"""Demonstrations as Minari datasets (the Farama standard for offline data; optional ``minari``).

Three ways in and one way out, all local (nothing is downloaded: Minari's dataset root is
pointed at a local folder for the duration of each call):

- :func:`record_demonstrations`: run a task's scripted demonstrator
  (:data:`mp_gym.envs.demonstrator_success.DEMONSTRATORS`) on ``reset(seed=s)`` for N training
  seeds and write every step it takes;
- :func:`mp_gym._minari_shipped.export_demo_set`: re-execute a shipped demonstration set
  (``assets/demos/*.npz``) in its task, step by step, and write those episodes;
- :func:`load_demonstrations`: the pose demonstrations of a dataset (a folder or a dataset id
  under ``MINARI_DATASETS_PATH``), in the layout :func:`mp_gym.pipeline.fit` imitates.

Layout of an episode (n control steps; the Minari conventions plus mp_gym's infos):

- ``observations`` (n + 1, obs_size), ``actions`` (n, action_size), ``rewards``,
  ``terminations``, ``truncations`` (n,): exactly what the step-based env returned;
- episode ``seed`` and ``options = {"context": c}``: ``env.reset(seed=seed, options=options)``
  restarts the episode;
- ``infos`` (n + 1 rows per key, row 0 from ``reset``): ``time`` (s), ``context``,
  ``target_pose`` (n_arms · 7: the controller's commanded TCP pose per arm, position and
  quaternion wxyz with the shipped sets' sign convention — the demonstration a primitive
  imitates), and every numeric
  or boolean entry of the step ``info`` (reward terms, ``is_success``, metrics); row 0 of those
  is NaN (numbers) or False (flags), since ``reset`` has none. Text entries are not stored.

The dataset's metadata carries the env spec, so ``dataset.recover_environment()`` rebuilds the
task (``import mp_gym`` registers it).
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from mp_gym._checks import check_int

__all__ = ["DEFAULT_FIRST_SEED", "Demonstration", "dataset_id_for", "load_demonstrations",
           "open_dataset", "record_demonstrations", "require_minari"]

#: First reset seed of :func:`record_demonstrations` (the shipped sets use 1000 + i too).
DEFAULT_FIRST_SEED = 1000
INSTALL = 'pip install "mp_gym[minari]"'


def require_minari() -> Any:
    """Import :mod:`minari` or fail with the install command."""
    try:
        import minari
    except ImportError as exc:
        raise ImportError(f"Minari datasets need the 'minari' extra: {INSTALL}") from exc
    return minari


class Demonstration(NamedTuple):
    """One demonstration of a dataset.

    Attributes
    ----------
    T : array, shape (n,)
        Times (s), from 0.
    Y : array, shape (n, n_arms * 7)
        Commanded TCP poses (position, quaternion wxyz) per arm.
    context : array, shape (context_size,)
    seed : int or None
        Reset seed of the episode.
    success : bool
        ``info["is_success"]`` of the last step.
    """

    T: np.ndarray
    Y: np.ndarray
    context: np.ndarray
    seed: int | None
    success: bool


def dataset_id_for(env_id: str, name: str = "scripted") -> str:
    """Minari dataset id of a task's demonstrations: ``mp_gym/<Task>/<name>-v0``."""
    task = env_id.split("/")[-1].rsplit("-v", 1)[0]
    return f"mp_gym/{task}/{name}-v0"


@contextlib.contextmanager
def _dataset_root(root: str | os.PathLike[str]) -> Iterator[Path]:
    """Point Minari's dataset root (``MINARI_DATASETS_PATH``) at ``root`` for a while."""
    root = Path(root).resolve()
    old = os.environ.get("MINARI_DATASETS_PATH")
    os.environ["MINARI_DATASETS_PATH"] = os.fspath(root)
    try:
        yield root
    finally:
        if old is None:
            del os.environ["MINARI_DATASETS_PATH"]
        else:
            os.environ["MINARI_DATASETS_PATH"] = old


# ---------------------------------------------------------------------- recording
class _EpisodeRecorder:
    """Records every ``reset`` and ``step`` of an (unwrapped) env while code drives it."""

    def __init__(self, env: Any) -> None:
        self.env = env
        self.episodes: list[dict[str, Any]] = []

    def _targets(self) -> np.ndarray:
        return np.concatenate([np.concatenate(self.env.target_pose(k))
                               for k in range(len(self.env.arms))])

    def __enter__(self) -> _EpisodeRecorder:
        env, reset, step = self.env, self.env.reset, self.env.step

        def recording_reset(*, seed: int | None = None, options: dict[str, Any] | None = None
                            ) -> Any:
            obs, info = reset(seed=seed, options=options)
            self.episodes.append({"seed": seed, "obs": [obs.copy()], "actions": [],
                                  "rewards": [], "terminated": [], "truncated": [],
                                  "infos": [dict(info)], "targets": [self._targets()],
                                  "context": env.context.copy()})
            return obs, info

        def recording_step(action: Any) -> Any:
            obs, reward, terminated, truncated, info = step(action)
            episode = self.episodes[-1]
            episode["obs"].append(obs.copy())
            episode["actions"].append(np.array(action, dtype=np.float64))
            episode["rewards"].append(float(reward))
            episode["terminated"].append(bool(terminated))
            episode["truncated"].append(bool(truncated))
            episode["infos"].append(dict(info))
            episode["targets"].append(self._targets())
            return obs, reward, terminated, truncated, info

        env.reset, env.step = recording_reset, recording_step
        return self

    def __exit__(self, *exc: object) -> None:
        del self.env.reset, self.env.step  # the instance attributes; the methods show again


def _canonical_targets(targets: np.ndarray) -> np.ndarray:
    """Quaternion signs per arm as the shipped sets have them (``canonical_quaternions``)."""
    from mp_gym.envs._demo_tools import canonical_quaternions

    out = targets.copy()
    for a in range(out.shape[1] // 7):
        out[:, 7 * a + 3:7 * a + 7] = canonical_quaternions(out[:, 7 * a + 3:7 * a + 7])
    return out


def _infos(episode: dict[str, Any], dt: float) -> dict[str, np.ndarray]:
    rows = episode["infos"]
    n = len(rows)
    infos: dict[str, np.ndarray] = {
        "time": dt * np.arange(n),
        "context": np.tile(episode["context"], (n, 1)),
        "target_pose": _canonical_targets(np.array(episode["targets"])),
    }
    keys: list[str] = []
    for row in rows[1:]:
        keys += [k for k in row if k not in keys and k not in infos]
    for key in keys:
        values = [row.get(key) for row in rows[1:]]
        if all(isinstance(v, bool | np.bool_) for v in values):
            infos[key] = np.array([False, *values], dtype=bool)
        elif all(isinstance(v, int | float | np.number) and not isinstance(v, bool)
                 for v in values):
            infos[key] = np.array([np.nan, *values], dtype=np.float64)
    return infos


def _buffers(episodes: list[dict[str, Any]], dt: float) -> list[Any]:
    from minari.data_collector import EpisodeBuffer

    return [EpisodeBuffer(id=i, seed=e["seed"], options={"context": e["context"]},
                          observations=np.array(e["obs"]), actions=np.array(e["actions"]),
                          rewards=e["rewards"], terminations=e["terminated"],
                          truncations=e["truncated"], infos=_infos(e, dt))
            for i, e in enumerate(episodes)]


def _write(env: Any, episodes: list[dict[str, Any]], output: str | os.PathLike[str],
           dataset_id: str, algorithm: str, description: str) -> Any:
    import warnings

    minari = require_minari()
    with _dataset_root(output), warnings.catch_warnings():
        # Minari recommends a code permalink, an e-mail and a separate evaluation env
        warnings.filterwarnings("ignore", message=r"`(code_permalink|author_email|eval_env)`")
        return minari.create_dataset_from_buffers(
            dataset_id=dataset_id, buffer=_buffers(episodes, env.unwrapped.dt), env=env,
            algorithm_name=algorithm, author="mp_gym", description=description,
            requirements=[f"mp_gym=={_version()}"])


def _version() -> str:
    from mp_gym._version import __version__

    return __version__


def _make(env_id: str, env_kwargs: dict[str, Any] | None) -> Any:
    import gymnasium as gym

    import mp_gym  # noqa: F401  (registers the ids)

    return gym.make(env_id, **dict(env_kwargs or {}))


def _target_path(output: str | os.PathLike[str], dataset_id: str) -> Path:
    path = Path(output).resolve() / dataset_id
    if path.exists():
        raise ValueError(f"{os.fspath(path)!r} already holds a dataset; choose another "
                              "--output or dataset id, or remove it")
    return path


def record_demonstrations(env_id: str, n_episodes: int, output: str | os.PathLike[str], *,
                          first_seed: int = DEFAULT_FIRST_SEED, dataset_id: str | None = None,
                          env_kwargs: dict[str, Any] | None = None) -> Any:
    """Run the task's scripted demonstrator on N training seeds and write a Minari dataset.

    Parameters
    ----------
    env_id : str
        Step-based task id, e.g. ``"mp_gym/PandaReach-v0"``.
    n_episodes : int
        Episodes, on the contexts of ``reset(seed=first_seed + i)``.
    output : path
        Minari dataset root; the dataset goes to ``output / dataset_id``.
    first_seed : int
        First reset seed; the seeds must stay below the held-out seeds
        (:data:`mp_gym.pipeline.HELD_OUT_SEED`): demonstrations come from training contexts.
    dataset_id : str, optional
        Default :func:`dataset_id_for` (``mp_gym/<Task>/scripted-v0``).
    env_kwargs : dict, optional
        Options of the task (stored in the env spec).

    Returns
    -------
    minari.MinariDataset
    """
    import importlib

    from mp_gym._checks import check_choice
    from mp_gym.envs.demonstrator_success import DEMONSTRATORS
    from mp_gym.pipeline import HELD_OUT_SEED

    require_minari()
    check_choice(env_id, "env_id", tuple(DEMONSTRATORS))
    n_episodes = check_int(n_episodes, "n_episodes", minimum=1)
    first_seed = check_int(first_seed, "first_seed", minimum=0)
    if first_seed + n_episodes > HELD_OUT_SEED:
        raise ValueError(f"the seeds {first_seed}..{first_seed + n_episodes - 1} must stay "
                         f"below the held-out seeds (>= {HELD_OUT_SEED}); lower `first_seed` "
                         "or `n_episodes`")
    dataset_id = dataset_id or dataset_id_for(env_id)
    _target_path(output, dataset_id)
    module, name = DEMONSTRATORS[env_id].split(":")
    demonstrator: Callable[[Any, int], Any] = getattr(importlib.import_module(module), name)
    env = _make(env_id, env_kwargs)
    seeds = range(first_seed, first_seed + n_episodes)
    # the context of each seed, drawn first: the episode then resets with (seed, context),
    # exactly the seed and options the dataset stores, so recover_environment() replays it
    contexts = [env.unwrapped.reset(seed=seed)[1]["context"] for seed in seeds]
    with _EpisodeRecorder(env.unwrapped) as recorder:
        for seed, context in zip(seeds, contexts, strict=True):
            demonstrator(env.unwrapped, seed, context=context)
    try:
        return _write(env, recorder.episodes, output, dataset_id, f"mp_gym scripted "
                      f"demonstrator ({DEMONSTRATORS[env_id]})",
                      f"{n_episodes} scripted demonstrations of {env_id} on the contexts of "
                      f"reset(seed={first_seed} + i)")
    finally:
        env.close()


# ---------------------------------------------------------------------- reading
def open_dataset(path_or_id: str | os.PathLike[str]) -> Any:
    """A Minari dataset from a folder (the dataset's or its ``data`` folder) or a dataset id.

    An id is looked up under Minari's local root (``MINARI_DATASETS_PATH``, default
    ``~/.minari/datasets``); nothing is downloaded.
    """
    minari = require_minari()
    from minari.dataset.minari_dataset import MinariDataset

    path = Path(path_or_id)
    if path.is_dir():
        data = path / "data" if (path / "data").is_dir() else path
        if not (data / "metadata.json").is_file():
            raise FileNotFoundError(f"{os.fspath(path)!r} is not a Minari dataset folder (no "
                                    "data/metadata.json)")
        return MinariDataset(data)
    try:
        return minari.load_dataset(os.fspath(path_or_id), download=False)
    except FileNotFoundError:
        raise FileNotFoundError(
            f"no Minari dataset {os.fspath(path_or_id)!r}: neither a folder nor a dataset id "
            f"under {os.environ.get('MINARI_DATASETS_PATH', '~/.minari/datasets')} "
            "(MINARI_DATASETS_PATH)") from None


def load_demonstrations(path_or_id: str | os.PathLike[str], env_id: str | None = None
                        ) -> list[Demonstration]:
    """The pose demonstrations of a dataset written by mp_gym (one per episode).

    Parameters
    ----------
    path_or_id : path or str
        See :func:`open_dataset`.
    env_id : str, optional
        Refuse a dataset of another task.

    Returns
    -------
    list of Demonstration
    """
    from mp_gym.errors import PersistenceError

    dataset = open_dataset(path_or_id)
    spec = dataset.spec.env_spec
    if env_id is not None and spec is not None and spec.id != env_id:
        raise PersistenceError(f"dataset {os.fspath(path_or_id)!r} holds demonstrations of "
                               f"{spec.id}, not of {env_id}")
    out = []
    for episode in dataset.iterate_episodes():
        infos = episode.infos or {}
        missing = [k for k in ("time", "target_pose", "context") if k not in infos]
        if missing:
            raise PersistenceError(f"dataset {os.fspath(path_or_id)!r}: episode {episode.id} "
                                   f"has no infos {missing} (not written by mp_gym?)")
        success = infos.get("is_success")
        meta = next(iter(dataset.storage.get_episode_metadata([episode.id])))
        out.append(Demonstration(
            np.asarray(infos["time"], dtype=float), np.asarray(infos["target_pose"], float),
            np.asarray(infos["context"], dtype=float)[0], meta.get("seed"),
            bool(success[-1]) if success is not None else False))
    if not out:
        raise PersistenceError(f"dataset {os.fspath(path_or_id)!r} holds no episodes")
    return out
