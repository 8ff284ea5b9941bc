"""The episodic MP environment: one action = one primitive parameter vector θ = one episode."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import gymnasium as gym
import numpy as np
import numpy.typing as npt
from gymnasium import spaces

from mp_gym import _registration
from mp_gym._checks import check_array, check_choice, check_int
from mp_gym._episodic._primitives import ImitationTable, copy_primitive
from mp_gym._episodic._replan import replan_settings, run_replanning
from mp_gym._episodic._rollout import EpisodeOutcome, run_closed_loop, run_poses
from mp_gym._episodic._search import OBJECTIVES, search_stdevs, success_objective
from mp_gym._evaluators._base import Evaluation
from mp_gym._specs._run import MODES, check_mode
from mp_gym._specs._task import TaskAdapter, TaskSpec
from mp_gym.policies._rotations import quaternion_angle

__all__ = ["MODES", "PRIMITIVES", "EpisodicMPEnv"]

PRIMITIVES = ("CartesianDMP", "DualCartesianDMP", "ProMP", "ProDMP", "DualProMP", "DualProDMP")
EXECUTIONS = ("fast", "closed_loop")
_MAX_DELTA_POS = 10.0
"""Per-step target limit (m) of the inner env: never binds, so θ alone shapes the motion."""


class EpisodicMPEnv(gym.Env[np.ndarray, np.ndarray]):
    """One ``step(θ)`` runs a whole episode of a task with a movement primitive.

    Observation: the task's context vector (Box ``[context_low, context_high]`` of the task).
    Action: θ, a Box with the finite bounds of the primitive's
    :class:`~mp_gym.policies.ParameterSpace`; layout (parts in ``learn``, in this order):

    - ``weights`` (n_weights = 6 × ``n_weights_per_dim`` per arm for the DMPs, 7 × for the
      ProMP): weight offsets in units of the imitated weights' RMS per dimension, bound
      ± ``weight_bound``;
    - ``goal`` (6 per arm): position offset (m, 3) and world-frame rotation vector (rad, 3) of
      the goal, bound ± ``goal_bound``;
    - ``duration`` (1): log of the execution-time scale, within ``log(duration_bounds)``.

    θ = 0 reproduces the imitated primitive for the current context: in ``mode="contextual"``
    (default: the held-out protocol) one shared primitive, imitated at the task's reference
    context, gets its start and goal (and, for the panel, the coupling's relative pose) from
    the context (the panel imitates one reference per rotation direction; one θ drives both);
    in ``mode="oracle"`` the primitive imitates the task's scripted demonstration *for that
    context itself* (an upper bound: never report it as held out; formerly ``per_context``).
    Each episode applies θ to a fresh copy of the imitated primitive, so θ → poses is a pure
    function and nothing cached changes.
    θ outside the Box is **clipped** to it (``info["theta_clipped"]`` is then True); NaN, inf
    or a wrong length raise ``ValueError``.

    Episode: the primitive's pose trajectory sampled at the task's control rate (50 Hz) becomes
    the absolute target of the step-based task's Cartesian controller; the reward is the task's
    episode return (sum of the per-step rewards of ``reward_variant``; with
    ``objective="success"`` instead the success-aligned
    :func:`~mp_gym._episodic._search.success_objective`, the task return then in
    ``info["episode_return"]``), ``terminated=True``, and
    ``info`` holds ``is_success``, ``success_any``, the task metrics, the reward terms of the
    last step, ``theta_clipped`` and, with ``options``/``return_trajectory=True``, the
    ``trajectory`` (``T`` (n,), desired ``Y`` (n, n_arms, 7), measured ``tcp`` (n, n_arms, 7)).
    ``step`` needs a ``reset`` before each episode (else ``gymnasium.error.ResetNeeded``).

    Rendering: with ``render_mode="rgb_array"`` (e.g. ``gym.make(id, render_mode="rgb_array")``)
    :meth:`render` returns the last episode's final frame; :meth:`render_episode` returns every
    frame of one episode, for a GIF::

        frames, fps, info = env.render_episode(theta, context)
        mp_gym._video.write_video("episode.gif", frames, fps)

    Execution: ``"fast"`` (default) is the open-loop fast path (the primitive does not read
    the measured state, so the whole trajectory and the joint references are computed first and
    the physics runs without Python per physics step); ``"closed_loop"`` calls the step-based
    env's ``step`` per control step. Both give the same returns to round-off.

    Parameters
    ----------
    task : str
        Task name: ``"PandaReach"``, ``"DualPandaPanelRotate"`` or ``"PandaBoxPush"``.
    primitive : {"CartesianDMP", "DualCartesianDMP", "ProMP", "ProDMP", "DualProMP", \
"DualProDMP", "ProDMP-Replan", "DualProDMP-Replan"}, optional
        (those of the task's spec; the ProDMP and dual wrappers: :mod:`mp_gym._episodic._kinds`)
        Default: the task's natural primitive (CartesianDMP for PandaReach, which also takes
        ``"ProMP"``: the mean of a ProMP over the pose with a goal offset and a duration scale,
        see :mod:`mp_gym._episodic._promp_pose`, whose weight layout is 7 × n per dimension
        including the 4 quaternion components; DualCartesianDMP
        with :class:`~mp_gym.policies.CouplingTermDualCartesianPose`, desired relative pose
        from the panel width, for DualPandaPanelRotate; CartesianDMP imitating the executed
        demonstration for PandaBoxPush).
    learn : sequence of {"weights", "goal", "duration"}
    mode : {"contextual", "oracle"}
    reward_variant : {"dense", "temporal_sparse", "sparse"}
    objective : {"return", "success"}
        The episode's reward: the task's episode return, or the success-aligned objective
        (bonus for success minus the terminal errors in units of their tolerances) that
        :func:`mp_gym.pipeline.refine` optimises.
    execution : {"fast", "closed_loop"}
    n_weights_per_dim : int, optional
        Basis functions per dimension; default the task's (10; 60 for PandaBoxPush).
    weight_bound, goal_bound : float
    duration_bounds : (float, float)
    env_kwargs : dict, optional
        More options of the step-based task (e.g. ``episode_duration``).
    render_mode : {None, "rgb_array"}
        Passed to the step-based task (``width``, ``height``, ``camera`` go in ``env_kwargs``).
    replan_every : int, optional
        Re-plan from the measured TCP state every this many control steps (a divisor of the
        episode; ProDMP kinds only; the ``-Replan`` primitives default to 25), one θ shared
        by all segments: :mod:`mp_gym._episodic._replan`.
    n_threads : int
        Threads of :meth:`evaluate`: each runs its own copy of the env (built on first use)
        on a contiguous share of the episodes; the physics and the controller release the
        GIL, so on several cores the episodes overlap. Results do not depend on it.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 50}  # noqa: RUF012

    def __init__(self, task: str = "PandaReach", primitive: str | None = None, *,
                 learn: Sequence[str] = ("weights", "goal", "duration"),
                 mode: str = "contextual", reward_variant: str = "dense",
                 objective: str = "return", execution: str = "fast",
                 n_weights_per_dim: int | None = None,
                 weight_bound: float = 3.0, goal_bound: float = 0.1,
                 duration_bounds: tuple[float, float] = (0.5, 2.0),
                 env_kwargs: dict[str, Any] | None = None, render_mode: str | None = None,
                 n_threads: int = 1, replan_every: int | None = None) -> None:
        from mp_gym.specs import TASKS

        self._init_args = {k: v for k, v in locals().items()
                           if k not in ("self", "n_threads", "render_mode", "TASKS")}
        self.n_threads = check_int(n_threads, "n_threads", minimum=1)
        self._workers: list[EpisodicMPEnv] = []
        check_choice(task, "task", tuple(TASKS))
        self.task_spec: TaskSpec = TASKS[task]
        self.adapter: TaskAdapter = self.task_spec.adapter()
        self.task = task
        primitive = self.task_spec.default_primitive if primitive is None else primitive
        primitive = check_choice(primitive, "primitive", self.task_spec.primitives)
        self.mode = check_mode(mode)
        self.objective = check_choice(objective, "objective", OBJECTIVES)
        self.execution = check_choice(execution, "execution", EXECUTIONS)
        if render_mode is not None:
            check_choice(render_mode, "render_mode", tuple(self.metadata["render_modes"]))
        self.render_mode = render_mode
        if n_weights_per_dim is None:
            n_weights_per_dim = self.task_spec.n_weights_per_dim
        self.n_weights_per_dim = check_int(n_weights_per_dim, "n_weights_per_dim", minimum=2)
        self.learn = tuple(learn)
        self._space_kwargs = {"weight_bound": weight_bound, "goal_bound": goal_bound,
                              "duration_bounds": tuple(duration_bounds)}
        kwargs = {"reward_variant": reward_variant, **(env_kwargs or {})}
        kwargs.update(action_mode="absolute", max_delta_pos=_MAX_DELTA_POS,
                      max_delta_rot=math.pi)
        if render_mode is not None:
            kwargs["render_mode"] = render_mode
        _registration.register_environments()
        self.env = gym.make(self.task_spec.env_id, **kwargs).unwrapped
        self.primitive_name, self.replan_every = replan_settings(primitive, replan_every,
                                                                 self.env)
        self.metadata = {**self.metadata, "render_fps": self.env.metadata.get("render_fps", 50)}
        self.reward_variant = self.env.reward_variant
        self.success_tolerances = self.task_spec.success_tolerances(self.env)
        """Terminal metric -> tolerance of the built task's success criterion (read from it)."""
        self.context_low = np.asarray(self.env.context_low, dtype=float)
        self.context_high = np.asarray(self.env.context_high, dtype=float)
        self.observation_space = spaces.Box(self.context_low, self.context_high,
                                            dtype=np.float64)
        self.imitations = ImitationTable(self.adapter, self.env, self.primitive_name,
                                         self.mode, self.learn, self.n_weights_per_dim,
                                         self._space_kwargs)
        _, space, _ = self.imitations.entry(self.adapter.reference_context(self.env))
        self.theta_size = space.size
        self.theta_names = list(space.names)
        self.action_space = spaces.Box(space.lower.copy(), space.upper.copy(),
                                       dtype=np.float64)
        self._times = np.arange(self.env.episode_steps + 1) * self.env.dt
        self.context = self.adapter.reference_context(self.env)
        self._return_trajectory = False
        self._needs_reset = True
        self._episode_ran = False

    @property
    def search_stdevs(self) -> np.ndarray:
        """Initial CMA-ES standard deviations (theta_size,) in θ units from the task's
        search scales (:func:`~mp_gym._episodic._search.search_stdevs`)."""
        context = self.adapter.reference_context(self.env)
        _, space, _ = self.imitations.entry(context)
        stdevs = search_stdevs(space, self.task_spec.search_scales)
        if "weights" in space.slices:
            stdevs[space.slices["weights"]] = np.minimum(
                stdevs[space.slices["weights"]], self._weight_stdev_cap(space, context))
        return stdevs

    def _weight_stdev_cap(self, space: Any, context: np.ndarray) -> float:
        """Largest weight std whose effect on the pose trajectory stays within the goal's
        search scales (m, rad), probed with one seeded normal draw of all weights: the RMS
        unit of the weights can be far too coarse (PandaBoxPush, 60 narrow basis functions
        per dimension: 0.02 RMS on one weight moves the TCP 1.1 m).
        """
        from mp_gym._episodic._search import DEFAULT_SEARCH_SCALES

        scales = {**DEFAULT_SEARCH_SCALES, **self.task_spec.search_scales}
        base = self._poses(np.zeros(space.size), context)
        index = space.slices["weights"]
        probe = 1e-4  # θ units: small, so the response is about linear in the weights
        theta = np.zeros(space.size)
        theta[index] = probe * np.random.default_rng(0).standard_normal(index.stop - index.start)
        moved = self._poses(theta, context)
        position = np.linalg.norm(moved[..., :3] - base[..., :3], axis=-1).max()
        angle = quaternion_angle(moved[..., 3:], base[..., 3:]).max()
        worst = max(position / scales["goal_position"], angle / scales["goal_rotation"])
        return probe / worst if worst > 0 else float("inf")

    def imitated_primitive(self, context: npt.ArrayLike) -> Any:
        """A copy of the primitive that θ = 0 stands for at ``context`` (yours to change)."""
        primitive, _, _ = self.imitations.entry(self.check_context(context))
        return copy_primitive(primitive)

    def pose_trajectory(self, theta: npt.ArrayLike, context: npt.ArrayLike) -> np.ndarray:
        """Desired TCP poses (n_steps + 1, n_arms, 7) of θ at ``context``, one per control step."""
        theta, _ = self._check_theta(theta)
        return self._poses(theta, self.check_context(context))

    def gripper_commands(self, theta: npt.ArrayLike, context: npt.ArrayLike
                         ) -> float | np.ndarray:
        """Gripper action of θ at ``context`` per control step: a float (the task's constant
        command) or (n_steps,) (its timed events, moved with θ's duration scale), as the
        episode passes them to ``run_targets`` with :meth:`pose_trajectory` ``[1:]``."""
        theta, _ = self._check_theta(theta)
        return self._gripper(theta, self.check_context(context))

    def _poses(self, theta: np.ndarray, context: np.ndarray) -> np.ndarray:
        return self.imitations.poses(theta, context, self._times)

    def _gripper(self, theta: np.ndarray, context: np.ndarray) -> float | np.ndarray:
        """Gripper action per control step: the task's timed events (moved with θ's duration
        scale), or the spec's constant gripper action."""
        if type(self.adapter).gripper_commands is TaskAdapter.gripper_commands:
            return self.task_spec.gripper
        commands = self.adapter.gripper_commands(self.env, context, self._times[1:],
                                                 self.imitations.time_scale(theta, context))
        return self.task_spec.gripper if commands is None else commands

    # ------------------------------------------------------------------ checks
    def _check_theta(self, theta: npt.ArrayLike) -> tuple[np.ndarray, bool]:
        theta = check_array(theta, "theta", (self.theta_size,),
                            hint=f"(θ layout: {', '.join(self.learn)})")
        clipped = np.clip(theta, self.action_space.low, self.action_space.high)
        return clipped, bool(np.any(clipped != theta))

    def check_context(self, context: npt.ArrayLike) -> np.ndarray:
        """``context`` as a vector within the task's context box; ``ValueError`` otherwise."""
        return self.check_contexts(np.atleast_2d(check_array(
            context, "context", (self.context_low.size,))))[0]

    def check_contexts(self, contexts: npt.ArrayLike) -> np.ndarray:
        """Contexts (n, context_size) within the task's context box; ``ValueError`` otherwise."""
        contexts = check_array(contexts, "contexts", (None, self.context_low.size),
                               hint="(one context per row)")
        bad = np.flatnonzero(np.any((contexts < self.context_low)
                                    | (contexts > self.context_high), axis=1))
        if bad.size:
            raise ValueError(f"`contexts` rows {bad.tolist()[:10]} lie outside the context box "
                             f"[{self.context_low}, {self.context_high}]")
        invalid, reason = self.adapter.invalid(contexts)
        if np.any(invalid):
            raise ValueError(f"`contexts` rows {np.flatnonzero(invalid).tolist()[:10]} are "
                             f"invalid: {reason}")
        return contexts

    # ------------------------------------------------------------------ episodes
    def run_episode(self, theta: npt.ArrayLike, context: npt.ArrayLike, *,
                    execution: str | None = None, return_trajectory: bool = False
                    ) -> tuple[float, dict[str, Any]]:
        """One episode of θ at ``context``; returns ``(episode_return, info)``."""
        theta, clipped = self._check_theta(theta)
        context = self.check_context(context)
        execution = self.execution if execution is None else check_choice(
            execution, "execution", EXECUTIONS)
        poses = self._poses(theta, context)
        env = self.env
        from mp_gym.envs.protocol import context_seed  # physics fixed per context (#11)

        env.reset(seed=context_seed(context), options={"context": context})
        runner = run_poses if execution == "fast" else run_closed_loop
        replans = None
        if self.replan_every is None:
            outcome: EpisodeOutcome = runner(env, poses, self._gripper(theta, context),
                                             record=return_trajectory)
        else:
            outcome, replans = run_replanning(
                env, self.imitations.applied(theta, context), poses, self._times,
                self._gripper(theta, context), self.replan_every, runner,
                record=return_trajectory)
            poses = replans.pop("poses")
        info = {k: v for k, v in outcome.info.items() if k != "action_clipped"}
        info["theta_clipped"] = clipped
        info.setdefault("is_success", False)
        episode_return = float(outcome.episode_return)
        if self.objective == "success":
            info["episode_return"] = episode_return
            episode_return = success_objective(info, self.success_tolerances)
        if return_trajectory:
            n = outcome.tcp.shape[0]
            info["trajectory"] = {"T": self._times[:n].copy(), "Y": poses[:n].copy(),
                                  "tcp": outcome.tcp}
            if replans is not None:
                info["trajectory"]["replans"] = replans
        return episode_return, info

    def evaluate(self, thetas: npt.ArrayLike, contexts: npt.ArrayLike,
                 seeds: npt.ArrayLike | None = None) -> Evaluation:
        """Episodes of many θ (n, theta_size) at ``contexts`` (n, context_size).

        ``seeds`` (n,) are accepted for the evaluator interface; the episodes are deterministic
        given θ and the context, so they do not change the result. All inputs are checked
        before the first episode runs.
        """
        thetas = check_array(thetas, "thetas", (None, self.theta_size), hint="(one θ per row)")
        contexts = self.check_contexts(contexts)
        if contexts.shape[0] != thetas.shape[0]:
            raise ValueError(f"`contexts` must have {thetas.shape[0]} rows (one per θ); got "
                             f"{contexts.shape[0]}")
        n_threads = min(self.n_threads, thetas.shape[0])
        if n_threads <= 1:
            results = [self.run_episode(t, c) for t, c in zip(thetas, contexts, strict=True)]
            return Evaluation(np.array([r for r, _ in results]), [i for _, i in results])
        from concurrent.futures import ThreadPoolExecutor

        while len(self._workers) < n_threads - 1:
            self._workers.append(EpisodicMPEnv(**self._init_args))
        envs = [self, *self._workers[:n_threads - 1]]
        shares = np.array_split(np.arange(thetas.shape[0]), n_threads)

        def run(w: int) -> list[tuple[float, dict[str, Any]]]:
            return [envs[w].run_episode(thetas[i], contexts[i]) for i in shares[w]]

        with ThreadPoolExecutor(n_threads) as pool:
            results = [r for part in pool.map(run, range(n_threads)) for r in part]
        return Evaluation(np.array([r for r, _ in results]), [i for _, i in results])

    # ------------------------------------------------------------------ Gymnasium API
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None
              ) -> tuple[np.ndarray, dict[str, Any]]:
        """Sample a context with the task's distribution (or take ``options["context"]``);
        the observation is the context. ``options["return_trajectory"]`` adds the trajectory
        to the next ``step``'s info."""
        super().reset(seed=seed)
        options = options or {}
        if options.get("context") is not None:
            self.context = self.check_context(options["context"])
        else:
            self.context = self.env.sample_context(self.np_random)
        self._return_trajectory = bool(options.get("return_trajectory", False))
        self._needs_reset = False
        return self.context.copy(), {"context": self.context.copy()}

    def step(self, action: npt.ArrayLike) -> tuple[np.ndarray, float, bool, bool, dict]:
        """Run the episode of θ = ``action`` at the current context (one step per reset)."""
        if self._needs_reset:
            raise gym.error.ResetNeeded("call reset() before step(): one step is one episode")
        ret, info = self.run_episode(action, self.context,
                                     return_trajectory=self._return_trajectory)
        self._needs_reset = True
        self._episode_ran = True
        return self.context.copy(), ret, True, False, info

    def render(self) -> np.ndarray | None:
        """The final frame of the last episode (``render_mode="rgb_array"``; before the first
        episode: the task at the current context)."""
        if self.render_mode is None:
            return None
        if not self._episode_ran:
            self.env.reset(options={"context": self.context})
        return self.env.render()

    def render_episode(self, theta: npt.ArrayLike, context: npt.ArrayLike | None = None, *,
                       every: int = 2) -> tuple[list[np.ndarray], float, dict[str, Any]]:
        """Frames of one episode of θ (at ``context``, default the current one), run closed
        loop, every ``every``-th control step: ``(frames, fps, info)`` for
        ``mp_gym._video.write_video(path, frames, fps)`` (a GIF or MP4)."""
        from mp_gym._episodic._render import render_episode

        return render_episode(self, theta, self.context if context is None else context, every)

    def close(self) -> None:
        """Close the inner step-based env (and those of the evaluation threads)."""
        self.env.close()
        for worker in self._workers:
            worker.close()
        self._workers = []
