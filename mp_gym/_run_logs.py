"""Run logs next to the results: ``progress.csv`` always, TensorBoard scalars on request.

- :func:`write_progress_csv`: the per-generation (CMA-ES) or per-evaluation (RL) history rows
  of ``results.json`` as a CSV table, written atomically next to it;
- :class:`TensorBoardLog`: scalars into a TensorBoard event file through the ``tensorboard``
  package's own writer (no torch needed; optional extra ``tensorboard``);
- :class:`OptimizeTensorBoard`: the ``callback`` of :func:`mp_gym.optimize.optimize` that writes
  one point per generation (x = episodes): best, mean and best-so-far objective, success rate
  of the best candidate and of the population, CMA-ES σ, episodes per second;
- :func:`attach_sb3_tensorboard`: stable-baselines3's own logger writes the event file (its
  ``rollout/*``, ``train/*``, ``time/*`` scalars) and :class:`SB3Scalars` adds, per rollout,
  the same ``mp_gym/*`` quantities and the held-out evaluation rows (``eval/*``).
"""

from __future__ import annotations

import csv
import io
import math
import os
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from mp_gym._files import atomic_write_bytes

__all__ = ["OptimizeTensorBoard", "SB3Scalars", "TensorBoardLog", "attach_sb3_tensorboard",
           "progress_csv_path", "tensorboard_callback", "write_progress_csv"]

INSTALL = 'pip install "mp_gym[tensorboard]"'


def progress_csv_path(results_path: str | os.PathLike[str]) -> Path:
    """``progress.csv`` in the folder of a ``results.json``."""
    return Path(results_path).with_name("progress.csv")


def write_progress_csv(path: str | os.PathLike[str], rows: Sequence[Any]) -> Path:
    """Write history rows (NamedTuples or dicts) as CSV, one row per line (atomic).

    The columns are the keys of the rows in first-seen order; a missing or ``None`` entry is
    an empty cell. Floats keep their full ``repr`` (the CSV reads back to the same numbers).
    """
    dicts = [r._asdict() if hasattr(r, "_asdict") else dict(r) for r in rows]
    columns: list[str] = []
    for row in dicts:
        columns += [k for k in row if k not in columns]
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(columns)
    for row in dicts:
        writer.writerow(["" if row.get(k) is None else repr(row[k])
                         if isinstance(row[k], float) else row[k] for k in columns])
    path = Path(path)
    atomic_write_bytes(path, buffer.getvalue().encode(), make_parents=True)
    return path


class TensorBoardLog:
    """Scalars into one TensorBoard event file under ``logdir`` (created if missing).

    Parameters
    ----------
    logdir : path
        TensorBoard's ``--logdir`` (one run per folder; a resumed run adds a second file).
    """

    def __init__(self, logdir: str | os.PathLike[str]) -> None:
        try:
            from tensorboard.compat.proto import event_pb2, summary_pb2
            from tensorboard.summary.writer.event_file_writer import EventFileWriter
        except ImportError as exc:
            raise ImportError(f"--tensorboard needs the 'tensorboard' extra: {INSTALL}") from exc
        self.logdir = Path(logdir)
        self.logdir.mkdir(parents=True, exist_ok=True)
        self._event, self._summary = event_pb2.Event, summary_pb2.Summary
        self._writer = EventFileWriter(os.fspath(self.logdir))

    def scalars(self, values: dict[str, float], step: int) -> None:
        """One point per tag at ``step``; non-finite values are skipped."""
        items = [self._summary.Value(tag=tag, simple_value=float(v))
                 for tag, v in values.items() if v is not None and math.isfinite(v)]
        self._writer.add_event(self._event(wall_time=time.time(), step=int(step),
                                           summary=self._summary(value=items)))
        self._writer.flush()

    def close(self) -> None:
        """Flush and close the event file."""
        self._writer.close()

    def __enter__(self) -> TensorBoardLog:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


class OptimizeTensorBoard:
    """``callback`` of :func:`mp_gym.optimize.optimize`: one TensorBoard point per generation.

    Tags (x axis: episodes so far): ``optimize/best``, ``optimize/mean`` (the objective of this
    generation's best and mean candidate), ``optimize/best_so_far``,
    ``optimize/success_rate`` (of the best candidate), ``optimize/mean_success_rate``,
    ``optimize/sigma`` (CMA-ES step size, normalised units), ``optimize/episodes_per_s``
    (this generation's episodes over the wall time since the previous one).
    """

    def __init__(self, logdir: str | os.PathLike[str]) -> None:
        self.log = TensorBoardLog(logdir)
        self._last: tuple[float, int] | None = None

    def __call__(self, stats: Any) -> None:
        now = time.monotonic()
        rate = float("nan")
        if self._last is not None and now > self._last[0]:
            rate = (stats.n_episodes - self._last[1]) / (now - self._last[0])
        self._last = (now, stats.n_episodes)
        self.log.scalars({"optimize/best": stats.best_return, "optimize/mean": stats.mean_return,
                          "optimize/best_so_far": stats.best_so_far_return,
                          "optimize/success_rate": stats.best_success_rate,
                          "optimize/mean_success_rate": stats.mean_success_rate,
                          "optimize/sigma": stats.sigma, "optimize/episodes_per_s": rate},
                         stats.n_episodes)

    def close(self) -> None:
        """Close the event file."""
        self.log.close()


def tensorboard_callback(logdir: str | os.PathLike[str] | None) -> OptimizeTensorBoard | None:
    """An :class:`OptimizeTensorBoard` for ``logdir``, or None without one (CLI helper).

    Every point is flushed to disk as it is written, so a run that stops early (Ctrl-C, an
    error) keeps its scalars without an explicit ``close``.
    """
    return None if logdir is None else OptimizeTensorBoard(logdir)


def attach_sb3_tensorboard(model: Any, logdir: str | os.PathLike[str]) -> None:
    """Make stable-baselines3's own logger write TensorBoard event files to ``logdir``."""
    try:
        import tensorboard  # noqa: F401  (torch's SummaryWriter needs it)
    except ImportError as exc:
        raise ImportError(f"--tensorboard needs the 'tensorboard' extra: {INSTALL}") from exc
    from stable_baselines3.common.logger import configure

    Path(logdir).mkdir(parents=True, exist_ok=True)
    model.set_logger(configure(os.fspath(logdir), ["tensorboard"]))


try:
    from stable_baselines3.common.callbacks import BaseCallback
except ImportError:  # importable without the 'rl' extra
    BaseCallback = object  # type: ignore[assignment,misc]


class SB3Scalars(BaseCallback):
    """Per rollout: ``mp_gym/*`` scalars into SB3's logger; held-out rows as ``eval/*``.

    ``mp_gym/best``, ``mp_gym/mean``, ``mp_gym/success_rate`` over the training episodes that
    ended in the rollout (with exploration noise), ``mp_gym/episodes_per_s`` and
    ``mp_gym/sigma`` (mean standard deviation of a state-independent Gaussian policy: PPO; SAC's
    is state-dependent and not logged). ``history`` is the run's evaluation rows
    (:class:`~mp_gym._rl._callbacks.RunMonitor`); each new one is recorded as ``eval/*``.
    SB3 writes the recorded values when it dumps its logs (PPO: every rollout).
    """

    def __init__(self, history: list[dict[str, Any]]) -> None:
        super().__init__()
        self.history = history
        self._seen = len(history)  # a resumed run logged its earlier rows already
        self._returns: list[float] = []
        self._successes: list[bool] = []

    def _on_training_start(self) -> None:
        self._running = np.zeros(self.training_env.num_envs)
        self._clock = time.perf_counter()

    def _on_step(self) -> bool:
        self._running += np.asarray(self.locals["rewards"], dtype=float)
        for i in np.flatnonzero(np.asarray(self.locals["dones"], dtype=bool)):
            self._returns.append(float(self._running[i]))
            self._successes.append(bool(self.locals["infos"][i].get("is_success", False)))
            self._running[i] = 0.0
        return True

    def _on_rollout_end(self) -> None:
        record = self.logger.record
        if self._returns:
            now = time.perf_counter()
            record("mp_gym/best", max(self._returns))
            record("mp_gym/mean", float(np.mean(self._returns)))
            record("mp_gym/success_rate", float(np.mean(self._successes)))
            record("mp_gym/episodes_per_s", len(self._returns) / max(now - self._clock, 1e-9))
            self._clock, self._returns, self._successes = now, [], []
        log_std = getattr(self.model.policy, "log_std", None)
        if log_std is not None:
            record("mp_gym/sigma", float(log_std.detach().exp().mean()))
        self._record_eval()

    def _record_eval(self) -> bool:
        for row in self.history[self._seen:]:
            for key in ("success_rate", "mean_return", "mean_task_return"):
                self.logger.record(f"eval/{key}", row[key])
        new = len(self.history) > self._seen
        self._seen = len(self.history)
        return new

    def _on_training_end(self) -> None:
        # the last evaluation row comes after SB3's last dump: write it out here
        if self._record_eval():
            self.logger.dump(self.num_timesteps)
