"""The end-to-end pipeline run of ``mp-gym demo`` on ``PandaReach`` (fit, evaluate, refine, render).

Stages (each prints one progress line):

1. **fit**: a :class:`~mp_gym.policies.CartesianDMP` imitates every shipped demonstration of
   ``assets/demos/panda_reach.npz`` (the fitted primitive of demonstration 0 is saved as JSON);
   the episodic env imitates its task's demonstration the same way (θ = 0 is the imitation);
2. **evaluate** the imitation, one contextual policy (goal from the context), on seeded
   held-out contexts (:func:`mp_gym.pipeline.evaluate`);
3. **refine** it with a short CMA-ES run over contexts sampled per generation
   (:func:`mp_gym.pipeline.refine`; its results, learning curve and checkpoint go to
   ``<output>/refine/``);
4. **evaluate** the refined θ on the same held-out contexts;
5. **plot and render**: learning curve, desired vs. measured TCP trajectory of one held-out
   context before and after refinement, and a GIF of the refined episode run closed loop
   through the step-based env (fast render preset, headless).
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

__all__ = ["DEMO_ENV_ID", "DemoConfig", "fit_shipped_demos", "render_episode", "run_demo"]

DEMO_ENV_ID = "mp_gym/PandaReach-v0"
_MODE = "contextual"


class DemoConfig(NamedTuple):
    """Settings of :func:`run_demo` (the CLI defaults; ``--quick`` shrinks them).

    Attributes
    ----------
    n_contexts : int
        Held-out contexts of each evaluation.
    budget : int
        CMA-ES episodes.
    contexts_per_candidate : int
        Contexts sampled per candidate and generation.
    seed : int
        Seed of CMA-ES and of its context sampler.
    evaluator : {"serial", "pool"}
    render_every : int
        Keep every n-th control step in the GIF (50 Hz control).
    size : (int, int)
        GIF frame width and height.
    """

    n_contexts: int = 100
    budget: int = 1200
    contexts_per_candidate: int = 4
    seed: int = 0
    evaluator: str = "pool"
    render_every: int = 2
    size: tuple[int, int] = (320, 240)


def fit_shipped_demos(n_weights_per_dim: int = 10) -> tuple[Any, dict[str, Any]]:
    """Imitate every shipped PandaReach demonstration with a CartesianDMP.

    Returns
    -------
    dmp : CartesianDMP
        The primitive fitted to demonstration 0 (noise-free, context ``reset(seed=1000)``).
    summary : dict
        ``n_demos``, ``max_position_error_m`` and ``max_rotation_error_rad`` of the open-loop
        reproduction over all demonstrations.
    """
    from mp_gym.assets import asset_path
    from mp_gym.policies import CartesianDMP
    from mp_gym.policies._rotations import quaternion_angle
    from mp_gym.specs import task_spec

    with np.load(asset_path("demos", task_spec(DEMO_ENV_ID).demo_file),
                 allow_pickle=False) as data:
        T, Y = data["T"], data["Y"]
    dt = float(T[1] - T[0])
    pos_err, rot_err, first = 0.0, 0.0, None
    for demo in Y:
        dmp = CartesianDMP(execution_time=float(T[-1]), dt=dt,
                           n_weights_per_dim=n_weights_per_dim).imitate(T, demo)
        _, R = dmp.open_loop()
        n = min(len(R), len(demo))
        pos_err = max(pos_err, float(np.abs(R[:n, :3] - demo[:n, :3]).max()))
        rot_err = max(rot_err, float(quaternion_angle(R[:n, 3:], demo[:n, 3:]).max()))
        first = dmp if first is None else first
    return first, {"n_demos": int(Y.shape[0]), "n_weights_per_dim": n_weights_per_dim,
                   "max_position_error_m": pos_err, "max_rotation_error_rad": rot_err}


def render_episode(theta: np.ndarray, context: np.ndarray, path: Path, *, every: int = 2,
                   size: tuple[int, int] = (320, 240)) -> tuple[Path, dict[str, Any]]:
    """GIF/MP4 of the episode of θ at ``context``, run closed loop (``env.step`` per control
    step) through the step-based env with the fast render preset.

    Returns the path and the episode's info.
    """
    os.environ.setdefault("MUJOCO_GL", "egl")
    from mp_gym._video import caption_frames, goal_caption, write_video
    from mp_gym.episodic import make_episodic

    env = make_episodic(DEMO_ENV_ID, mode=_MODE, render_mode="rgb_array", env_kwargs={
        "width": size[0], "height": size[1], "render_quality": "fast"})
    try:
        frames, fps, info = env.render_episode(theta, context, every=every)
        caption = goal_caption(DEMO_ENV_ID)
        path = write_video(path, frames, fps, caption=caption)
        if frames:  # mid-move: the arm on its way, the goal still in sight
            _write_frame(path.with_name(path.stem + "_frame.png"),
                         caption_frames([frames[len(frames) // 5]], caption)[0])
    finally:
        env.close()
    return path, info


def _write_frame(path: Path, frame: np.ndarray) -> None:
    import imageio

    imageio.v3.imwrite(path, frame)


def _plot_trajectories(path: Path, runs: list[tuple[str, dict[str, Any]]],
                       goal: np.ndarray) -> None:
    """Desired (dashed) and measured (solid) TCP position of each run against time."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(9.0, 3.4), layout="constrained")
    axes = fig.subplots(1, 3, sharex=True)
    for i, (label, traj) in enumerate(runs):
        T, Y, tcp = traj["T"], traj["Y"][:, 0], traj["tcp"][:, 0]
        n = min(len(T), len(tcp))
        for d, ax in enumerate(axes):
            ax.plot(T[:n], Y[:n, d], color=f"C{i}", ls="--", lw=1.0)
            ax.plot(T[:n], tcp[:n, d], color=f"C{i}", lw=1.5,
                    label=f"{label} (measured)" if d == 0 else None)
    for d, ax in enumerate(axes):
        ax.axhline(goal[d], color="k", lw=0.8, ls=":", label="goal" if d == 0 else None)
        ax.set(xlabel="time (s)", ylabel=f"{'xyz'[d]} (m)")
    axes[0].legend(fontsize=7)
    fig.suptitle("TCP position, one held-out context (dashed: desired)", fontsize=10)
    fig.savefig(path, dpi=90)


def run_demo(output: str | os.PathLike[str], config: DemoConfig | None = None, *,
             log: Callable[[str], Any] = print) -> dict[str, Any]:
    """The whole pipeline run; writes into ``output`` and returns the results document.

    Files: ``demo_results.json`` (atomic), ``learning_curve.png``, ``trajectory.png``,
    ``episode.gif`` (+ ``episode_frame.png``), ``fitted_cartesian_dmp.json`` and the
    refinement's own ``refine/results.json``, ``refine/learning_curve.png``,
    ``refine/checkpoint.npz``. Sets ``MUJOCO_GL=egl`` (headless) unless it is set.
    """
    os.environ.setdefault("MUJOCO_GL", "egl")  # before mujoco loads (rendering at the end)
    from mp_gym._checks import check_choice, check_int
    from mp_gym._files import atomic_write_json
    from mp_gym._learning_curve import OBJECTIVE_LABELS, save_learning_curve
    from mp_gym.episodic import make_episodic
    from mp_gym.pipeline import evaluate, held_out_contexts, refine
    from mp_gym.policies import write_json

    config = DemoConfig() if config is None else config
    n_contexts = check_int(config.n_contexts, "n_contexts", minimum=1)
    budget = check_int(config.budget, "budget", minimum=1)
    check_int(config.contexts_per_candidate, "contexts_per_candidate", minimum=1)
    check_choice(config.evaluator, "evaluator", ("serial", "pool"))  # the demo: one machine
    out = Path(output)
    out.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    times: dict[str, float] = {}

    def stage(name: str, t0: float) -> float:
        times[name] = time.perf_counter() - t0
        return time.perf_counter()

    t0 = time.perf_counter()
    log(f"[1/5] fit: CartesianDMP on the shipped demonstrations of {DEMO_ENV_ID}")
    dmp, fit = fit_shipped_demos()
    write_json(out / "fitted_cartesian_dmp.json", dmp)
    log(f"      {fit['n_demos']} demonstrations, reproduction error up to "
        f"{fit['max_position_error_m'] * 1000:.2f} mm / "
        f"{np.rad2deg(fit['max_rotation_error_rad']):.2f} deg")
    t0 = stage("fit", t0)

    log(f"[2/5] evaluate the imitation (θ = 0, one contextual policy) on {n_contexts} "
        "held-out contexts")
    contexts, seeds = held_out_contexts(DEMO_ENV_ID, n_contexts)
    before = evaluate(DEMO_ENV_ID, mode=_MODE, contexts=contexts)
    log(f"      success {before.success_rate:.0%}, mean return {before.mean_return:.2f}")
    t0 = stage("evaluate_imitation", t0)

    log(f"[3/5] refine with CMA-ES: {budget} episodes, {config.contexts_per_candidate} "
        f"sampled contexts per candidate, {config.evaluator} evaluator")
    result = refine(DEMO_ENV_ID, mode=_MODE, n_contexts=config.contexts_per_candidate,
                    budget=budget, seed=config.seed, target_success=None,
                    output_dir=out / "refine", overwrite=True, evaluator=config.evaluator,
                    n_workers=2 if config.evaluator == "pool" else None)
    log(f"      {result.n_episodes} episodes, {result.n_generations} generations "
        f"(stop: {result.stop_reason}); best candidate: success "
        f"{result.best_success_rate:.0%}, refinement objective {result.best_return:.2f}")
    t0 = stage("refine", t0)

    log(f"[4/5] evaluate the refined θ on the same {n_contexts} held-out contexts")
    after = evaluate(DEMO_ENV_ID, result.theta, mode=_MODE, contexts=contexts)
    log(f"      success {after.success_rate:.0%}, mean return {after.mean_return:.2f} "
        f"(imitation: {before.success_rate:.0%}, {before.mean_return:.2f})")
    t0 = stage("evaluate_refined", t0)

    log("[5/5] plots and a GIF of one refined episode (closed loop, fast render preset)")
    save_learning_curve(result.history, out / "learning_curve.png",
                        title="CMA-ES on PandaReach: CartesianDMP, one contextual policy",
                        objective_label=OBJECTIVE_LABELS["success"])
    env = make_episodic(DEMO_ENV_ID, mode=_MODE)
    context = contexts[0]
    runs = [(label, env.run_episode(theta, context, return_trajectory=True)[1]["trajectory"])
            for label, theta in (("imitation", np.zeros(env.theta_size)),
                                 ("refined", result.theta))]
    goal = env.env.goal_pose(context)[0]
    env.close()
    _plot_trajectories(out / "trajectory.png", runs, np.asarray(goal))
    video, video_info = render_episode(result.theta, context, out / "episode.gif",
                                       every=config.render_every, size=config.size)
    stage("plots_and_video", t0)
    elapsed = time.perf_counter() - start
    document = {
        "demo": "fit-then-optimize pipeline on PandaReach (mp-gym demo)",
        "env_id": DEMO_ENV_ID, "mode": _MODE, "config": config._asdict(), "fit": fit,
        "held_out_seeds": seeds.tolist(),
        "imitation": {"success_rate": before.success_rate, "mean_return": before.mean_return},
        "refined": {"success_rate": after.success_rate, "mean_return": after.mean_return},
        "refinement": {"n_episodes": result.n_episodes, "n_generations": result.n_generations,
                       "stop_reason": result.stop_reason,
                       "best_success_rate": result.best_success_rate,
                       "best_return": result.best_return, "theta": result.theta.tolist()},
        "rendered_episode": {"context": context.tolist(),
                             "is_success": bool(video_info.get("is_success", False))},
        "files": sorted({"demo_results.json", *(p.relative_to(out).as_posix()
                                                for p in out.rglob("*") if p.is_file()
                                                and not p.name.endswith(".tmp"))}),
        "seconds": {**times, "total": elapsed},
    }
    atomic_write_json(out / "demo_results.json", document, indent=2)
    log(f"wrote {video}, {out / 'learning_curve.png'}, {out / 'trajectory.png'} and "
        f"{out / 'demo_results.json'} in {elapsed:.1f} s")
    return document
