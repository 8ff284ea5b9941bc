"""The stable-baselines3 callback of a training run: episode statistics, evaluation, checkpoints."""

from __future__ import annotations

import time
from collections import deque
from collections.abc import Callable
from typing import Any

import numpy as np

try:
    from stable_baselines3.common.callbacks import BaseCallback
except ImportError:  # importable without the 'rl' extra; train_rl names the install first
    BaseCallback = object  # type: ignore[assignment,misc]

__all__ = ["TRAIN_WINDOW", "RunMonitor"]

TRAIN_WINDOW = 100
"""Training episodes averaged in a history row's ``train_*`` entries."""


class RunMonitor(BaseCallback):
    """Logs training episodes, evaluates the deterministic policy, writes checkpoints.

    Once ``eval_every`` environment steps have passed, ``evaluate(model)`` runs on the
    held-out contexts at the start of the next rollout, i.e. after the update that follows
    those steps (PPO: at a multiple of ``n_steps``; SAC: the next step), and a row is
    appended to ``history`` (also before the first step, which scores the imitation start,
    and after the last)::

        {"timesteps", "episodes", "success_rate", "mean_return", "mean_task_return",
         "train_success_rate", "train_mean_return", "wall_time_s"}

    (``train_*``: the last :data:`TRAIN_WINDOW` training episodes, with exploration noise).
    ``on_row(history)`` is called after each row (writes results and the plot);
    ``checkpoint(self)`` every ``checkpoint_every`` steps.

    Parameters
    ----------
    budget : int
        Environment steps of the whole run (for the progress bar).
    evaluate : callable
        ``evaluate(model) -> dict`` with ``success_rate``, ``mean_return``, ``mean_task_return``.
    eval_every, checkpoint_every : int
    history : list of dict
        Rows so far (a resumed run continues it).
    state : dict
        ``episodes``, ``wall_time_s`` and the training window so far (resumed runs).
    """

    def __init__(self, *, budget: int, evaluate: Callable[[Any], dict[str, float]],
                 eval_every: int, checkpoint_every: int | None,
                 checkpoint: Callable[[RunMonitor], None] | None,
                 on_row: Callable[[list[dict[str, Any]]], None],
                 history: list[dict[str, Any]], state: dict[str, Any] | None = None,
                 progress: bool | None = False) -> None:
        super().__init__()
        state = state or {}
        self.budget = budget
        self._evaluate = evaluate
        self.eval_every = eval_every
        self.checkpoint_every = checkpoint_every
        self._checkpoint = checkpoint
        self._on_row = on_row
        self.history = history
        self.episodes = int(state.get("episodes", 0))
        self.wall_time = float(state.get("wall_time_s", 0.0))
        self.window: deque[tuple[float, bool]] = deque(
            (tuple(x) for x in state.get("window", [])), maxlen=TRAIN_WINDOW)
        self._progress = progress
        self._due_eval = self._due_checkpoint = False
        self._bar: Any = None
        self._line: Any = None  # progress=None: one line every 10 s at most (no terminal)
        self._running: np.ndarray | None = None

    # ------------------------------------------------------------------ state
    def state(self) -> dict[str, Any]:
        """What a checkpoint stores to continue the statistics."""
        return {"episodes": self.episodes, "wall_time_s": self._elapsed(),
                "window": [list(x) for x in self.window]}

    def _elapsed(self) -> float:
        return self.wall_time + (time.perf_counter() - self._start)

    # ------------------------------------------------------------------ hooks
    def _on_training_start(self) -> None:
        self.num_timesteps = self.model.num_timesteps  # SB3 sets it per step only
        self._start = time.perf_counter()
        self._running = np.zeros(self.training_env.num_envs)
        done = self.num_timesteps
        self._next_eval = (done // self.eval_every + 1) * self.eval_every
        every = self.checkpoint_every
        self._next_checkpoint = None if every is None else (done // every + 1) * every
        if self._progress:
            from tqdm.auto import tqdm

            self._bar = tqdm(total=self.budget, initial=done, unit="step", desc="train-rl",
                             dynamic_ncols=True)
        elif self._progress is None:
            from mp_gym._progress import ProgressLine

            self._line = ProgressLine("train-rl", self.budget, unit="steps")
        if not self.history:
            self._row()

    def _on_step(self) -> bool:
        rewards = np.asarray(self.locals["rewards"], dtype=float)
        dones = np.asarray(self.locals["dones"], dtype=bool)
        self._running += rewards
        for i in np.flatnonzero(dones):
            info = self.locals["infos"][i]
            self.window.append((float(self._running[i]), bool(info.get("is_success", False))))
            self._running[i] = 0.0
            self.episodes += 1
        if self._bar is not None:
            self._bar.update(self.num_timesteps - self._bar.n)
            if self.history:
                self._bar.set_postfix(success=f"{self.history[-1]['success_rate']:.2f}",
                                      episodes=self.episodes, refresh=False)
        if self._line is not None:
            fields = {"episodes": float(self.episodes)}
            if self.history:
                fields["success"] = float(self.history[-1]["success_rate"])
            self._line.update(int(self.num_timesteps), **fields)
        if self.num_timesteps >= self._next_eval:
            self._due_eval = True
            self._next_eval += self.eval_every * max(
                1, (self.num_timesteps - self._next_eval) // self.eval_every + 1)
        if self._next_checkpoint is not None and self.num_timesteps >= self._next_checkpoint:
            self._due_checkpoint = True
            self._next_checkpoint += self.checkpoint_every * max(
                1, (self.num_timesteps - self._next_checkpoint) // self.checkpoint_every + 1)
        return True

    def _on_rollout_start(self) -> None:
        # due rows and checkpoints wait for the update that follows the rollout (PPO trains
        # after collecting, SAC after each step): a row then scores the model as trained
        self._run_due()

    def _run_due(self) -> None:
        if self._due_eval:
            self._due_eval = False
            self._row()
        if self._due_checkpoint:
            self._due_checkpoint = False
            self.save_checkpoint()

    def _on_training_end(self) -> None:
        self.num_timesteps = self.model.num_timesteps
        self._due_checkpoint = False  # the caller writes the final checkpoint and model
        self._due_eval = not self.history or self.history[-1]["timesteps"] != self.num_timesteps
        self._run_due()
        if self._bar is not None:
            self._bar.close()
            self._bar = None

    # ------------------------------------------------------------------ actions
    def save_checkpoint(self) -> None:
        """Write a checkpoint now (also called on interruption)."""
        if self._checkpoint is not None:
            self._checkpoint(self)

    def _row(self) -> None:
        scores = self._evaluate(self.model)
        train = list(self.window)
        self.history.append({
            "timesteps": int(self.num_timesteps), "episodes": int(self.episodes),
            "success_rate": float(scores["success_rate"]),
            "mean_return": float(scores["mean_return"]),
            "mean_task_return": float(scores["mean_task_return"]),
            "train_success_rate": float(np.mean([s for _, s in train])) if train else None,
            "train_mean_return": float(np.mean([r for r, _ in train])) if train else None,
            "wall_time_s": self._elapsed(),
        })
        self._on_row(self.history)
