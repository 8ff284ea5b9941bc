"""``train_rl``: a seeded stable-baselines3 run with evaluation, checkpoints and result files."""

from __future__ import annotations

import contextlib
import os
from pathlib import Path
from typing import Any, NamedTuple

from mp_gym._checks import check_int

__all__ = ["RLResult", "train_rl"]


class RLResult(NamedTuple):
    """Result of :func:`train_rl`.

    Attributes
    ----------
    model : stable_baselines3 PPO or SAC
    config : RLConfig
    history : list of dict
        Evaluation rows (see :class:`~mp_gym._rl._callbacks.RunMonitor`), the first at step 0
        (the imitation start).
    timesteps : int
        Environment steps trained (episodes in episodic mode).
    episodes : int
        Training episodes.
    model_path : Path or None
        The saved ``model.zip`` (with ``model.json``) when ``output_dir`` was given.
    """

    model: Any
    config: Any
    history: list[dict[str, Any]]
    timesteps: int
    episodes: int
    model_path: Path | None

    @property
    def success_rate(self) -> float:
        """Held-out success rate of the final policy."""
        return float(self.history[-1]["success_rate"])

    @property
    def files(self) -> list[Path]:
        """The files the run wrote to its ``output_dir`` (none without one): the results,
        the progress table, the learning curve and the saved model with its sidecar."""
        if self.model_path is None:
            return []
        out = self.model_path.parent
        return [out / "results.json", out / "progress.csv", out / "learning_curve.png",
                self.model_path, self.model_path.with_suffix(".json")]

    def summary(self, rows: bool = False) -> str:
        """One line: the held-out success of the imitation (the first row) and of the final
        policy, the steps and episodes trained and the wall time; with ``rows`` one more line
        per evaluation row (held-out success, task return, training success with noise)."""
        first, last = self.history[0], self.history[-1]
        lines = [f"held-out success {first['success_rate']:.0%} at step {first['timesteps']} "
                 f"(the imitation) -> {last['success_rate']:.0%} at step {last['timesteps']}; "
                 f"{self.timesteps} steps, {self.episodes} episodes, "
                 f"{last['wall_time_s']:.1f} s"]
        for row in self.history if rows else ():
            train = row["train_success_rate"]
            lines.append(f"  episodes {row['episodes']:5d}: held-out {row['success_rate']:.0%}, "
                         f"task return {row['mean_task_return']:.2f}, training (with noise) "
                         f"{'—' if train is None else f'{train:.0%}'}")
        return "\n".join(lines)


def _results_document(config: Any, history: list[dict[str, Any]], budget: int,
                      n_eval: int, first_seed: int, status: str) -> dict[str, Any]:
    return {"format": "mp_gym.rl.results", "format_version": 1, "config": config.to_json(),
            "hyperparameters": _jsonable(config.hyperparameters()), "budget": budget,
            "evaluation": {"n_contexts": n_eval, "first_seed": first_seed}, "status": status,
            "history": history}


def _jsonable(value: Any) -> Any:
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_jsonable(v) for v in value]
    if isinstance(value, bool | int | float | str) or value is None:
        return value
    return repr(value)


def train_rl(env_id: str, *, algo: str = "ppo", mode: str = "episodic", budget: int = 2000,
             seed: int = 0, primitive: str | None = None, context_mode: str = "contextual",
             objective: str = "success", residual_position: float = 0.01,
             residual_rotation: float = 0.05, residual_cost: float = 0.5,
             algo_kwargs: dict[str, Any] | None = None,
             env_kwargs: dict[str, Any] | None = None, n_envs: int = 1,
             eval_every: int | None = None, n_eval_contexts: int = 20,
             first_eval_seed: int | None = None, evaluator: str = "serial",
             n_workers: int | None = None, output_dir: str | os.PathLike[str] | None = None,
             checkpoint_every: int | None = None, resume: bool = False,
             overwrite: bool = False, trust_model: bool = False,
             ray_address: str | None = None,
             torch_threads: int | None = 1, progress: bool | None = None,
             verbose: int = 0, tensorboard: str | os.PathLike[str] | None = None) -> RLResult:
    """Refine a task's imitated primitive with stable-baselines3 PPO or SAC.

    Both modes start from the imitation: the policy's last layer is zeroed, so the initial
    deterministic action is θ = 0 (episodic) or no residual (residual mode).

    Parameters
    ----------
    env_id : str
        Task id, e.g. ``"mp_gym/PandaReach-v0"``.
    algo : {"ppo", "sac"}
    mode : {"episodic", "residual"}
        ``episodic``: one step = one episode, the policy maps the context to θ
        (:class:`~mp_gym._rl._episodic_rl.EpisodicRLEnv`); ``residual``: per control step a
        bounded residual on the primitive's set-points
        (:class:`~mp_gym._rl._residual.ResidualMPEnv`).
    budget : int
        Environment steps (episodic: episodes). PPO collects whole rollouts of ``n_steps``, so
        it may end up to ``n_steps - 1`` steps past the budget.
    seed : int
        Seeds torch, the algorithm and the training contexts; a seeded run repeats exactly on
        the same machine and library versions (single torch thread).
    primitive, context_mode, objective, residual_position, residual_rotation, residual_cost,
    algo_kwargs, env_kwargs
        See :class:`~mp_gym._rl._setup.RLConfig`.
    n_envs : int
        Parallel training envs (a ``SubprocVecEnv`` above 1).
    eval_every : int, optional
        Steps between held-out evaluations (default: budget / 10).
    n_eval_contexts : int
        Held-out contexts per evaluation (seeds ``first_eval_seed + i``, default 10000 + i:
        those of :func:`mp_gym.pipeline.evaluate`).
    evaluator : {"serial", "pool", "ray"}
        Runs the episodic evaluation episodes (as for CMA-ES).
    output_dir : path, optional
        Writes ``results.json``, ``progress.csv`` and ``learning_curve.png`` after every
        evaluation, a
        checkpoint every ``checkpoint_every`` steps (default: every evaluation) and
        ``model.zip`` + ``model.json`` at the end. An interruption (Ctrl-C) writes a checkpoint
        first, so no finished work is lost.
    resume : bool
        Continue from the checkpoint in ``output_dir`` (same options required); the learning
        curve continues where the checkpoint left it.
    overwrite : bool
        Replace a run already in ``output_dir``.
    ray_address : str, optional
        ``evaluator="ray"``: the cluster to join (default: a local Ray).
    trust_model : bool
        On resume, let stable-baselines3 unpickle the model entries mp_gym cannot rebuild
        from the config (can run code; see :mod:`mp_gym._rl._io`).
    torch_threads : int, optional
        ``torch.set_num_threads`` (default 1: small networks run far slower with more).
    progress : bool, optional
        Progress bar; default: a bar when stderr is a terminal, else one line on stdout
        every 10 s at most (steps, episodes, held-out success, ETA).
    tensorboard : path, optional
        TensorBoard folder: stable-baselines3's own logger writes its scalars there, plus the
        ``mp_gym/*`` and ``eval/*`` ones of :class:`mp_gym._run_logs.SB3Scalars` (needs the
        ``tensorboard`` extra).

    Returns
    -------
    RLResult
    """
    import sys

    from mp_gym._rl._setup import RLConfig, build_model, make_env, require_sb3
    from mp_gym.pipeline import HELD_OUT_SEED

    require_sb3()
    import torch
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

    from mp_gym._rl._callbacks import RunMonitor
    from mp_gym._rl._evaluate import PolicyEvaluator
    from mp_gym._rl._io import load_checkpoint, save_checkpoint, save_model

    config = RLConfig(env_id, algo=algo, mode=mode, primitive=primitive,
                      context_mode=context_mode, objective=objective,
                      residual_position=residual_position, residual_rotation=residual_rotation,
                      residual_cost=residual_cost,
                      seed=seed, algo_kwargs=dict(algo_kwargs or {}),
                      env_kwargs=dict(env_kwargs or {}))
    budget = check_int(budget, "budget", minimum=1)
    n_envs = check_int(n_envs, "n_envs", minimum=1)
    n_eval_contexts = check_int(n_eval_contexts, "n_eval_contexts", minimum=1)
    eval_every = max(1, budget // 10) if eval_every is None else check_int(
        eval_every, "eval_every", minimum=1)
    first_eval_seed = HELD_OUT_SEED if first_eval_seed is None else check_int(
        first_eval_seed, "first_eval_seed", minimum=0)
    if resume and output_dir is None:
        raise ValueError("`resume=True` needs the `output_dir` of the run to continue")
    out = None if output_dir is None else Path(output_dir)
    if out is not None and not resume and not overwrite and (
            (out / "results.json").exists() or (out / "checkpoint" / "checkpoint.json").exists()):
        raise ValueError(f"{os.fspath(out)!r} already holds a training run (results.json or a "
                         "checkpoint); pass resume=True (--resume) to continue it, "
                         "overwrite=True (--overwrite) to replace it, or another output folder")
    if checkpoint_every is None and out is not None:
        checkpoint_every = eval_every
    elif checkpoint_every is not None:
        checkpoint_every = check_int(checkpoint_every, "checkpoint_every", minimum=1)
    if torch_threads is not None:
        torch.set_num_threads(check_int(torch_threads, "torch_threads", minimum=1))
    if progress is None:  # a bar on a terminal, else one line every 10 s (None)
        progress = True if sys.stderr.isatty() else None
    torch.manual_seed(seed)

    def ended(rows: list[dict[str, Any]], status: str) -> None:
        if out is not None and out.is_dir():
            from mp_gym._files import atomic_write_json

            atomic_write_json(out / "results.json", _results_document(
                config, rows, budget, n_eval_contexts, first_eval_seed, status), indent=2)

    from mp_gym._files import RunLock

    with RunLock(out) if out is not None else contextlib.nullcontext():
        vec_cls = SubprocVecEnv if n_envs > 1 else DummyVecEnv
        vec_env = make_vec_env(lambda: make_env(config), n_envs=n_envs, seed=seed,
                               vec_env_cls=vec_cls)
        history: list[dict[str, Any]] = []
        state: dict[str, Any] = {}
        if resume:
            model, checkpoint = load_checkpoint(out / "checkpoint", config, vec_env,
                                                trust_model=trust_model)
            history = list(checkpoint.get("history", []))
            state = checkpoint.get("monitor", {})
            vec_env.seed(seed + int(model.num_timesteps))  # fresh training contexts after resume
        else:
            model = build_model(config, vec_env, verbose=verbose)
        callbacks: list[Any] = []
        if tensorboard is not None:
            from mp_gym._run_logs import SB3Scalars, attach_sb3_tensorboard

            attach_sb3_tensorboard(model, tensorboard)
            callbacks.append(SB3Scalars(history))

        def on_row(rows: list[dict[str, Any]]) -> None:
            if out is None:
                return
            from mp_gym._files import atomic_write_json
            from mp_gym._rl._plot import rl_title, save_rl_learning_curve
            from mp_gym._run_logs import write_progress_csv

            atomic_write_json(out / "results.json", _results_document(
                config, rows, budget, n_eval_contexts, first_eval_seed, "running"), indent=2)
            write_progress_csv(out / "progress.csv", rows)
            save_rl_learning_curve(
                rows, out / "learning_curve.png",
                objective=objective if mode == "episodic" else None,
                title=rl_title(env_id, primitive, context_mode, mode, algo, seed))

        def checkpoint(monitor: RunMonitor) -> None:
            if out is not None:
                save_checkpoint(out / "checkpoint", model, config,
                                {"history": monitor.history, "monitor": monitor.state()})

        with PolicyEvaluator(config, n_eval_contexts, first_seed=first_eval_seed,
                             evaluator=evaluator, n_workers=n_workers,
                             ray_address=ray_address) as scorer:
            monitor = RunMonitor(budget=budget, evaluate=scorer, eval_every=eval_every,
                                 checkpoint_every=checkpoint_every, checkpoint=checkpoint,
                                 on_row=on_row, history=history, state=state, progress=progress)
            remaining = budget - int(model.num_timesteps)
            try:
                if remaining > 0:
                    model.learn(remaining, callback=[monitor, *callbacks],
                                reset_num_timesteps=not resume)
                elif not history:
                    monitor.init_callback(model)
                    monitor.on_training_start(locals(), globals())
                    monitor.on_training_end()
            except KeyboardInterrupt:
                monitor.save_checkpoint()
                ended(monitor.history, "interrupted")
                raise
            except BaseException:
                ended(monitor.history, "failed")
                raise
            finally:
                vec_env.close()
        model_path = None
        if out is not None:
            checkpoint(monitor)
            model_path = save_model(model, out / "model.zip", config,
                                    {"episodes": monitor.episodes})
            from mp_gym._files import atomic_write_json

            atomic_write_json(out / "results.json", {**_results_document(
                config, history, budget, n_eval_contexts, first_eval_seed, "finished"),
                "model": model_path.name}, indent=2)
            from mp_gym._run_logs import write_progress_csv

            write_progress_csv(out / "progress.csv", history)
        return RLResult(model, config, history, int(model.num_timesteps), monitor.episodes,
                        model_path)
