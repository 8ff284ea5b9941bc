"""Base class of the mp_gym MuJoCo tasks (Gymnasium 1.x API, model built from a spec).

A task subclasses :class:`MPGymEnv` and implements the hooks of
:class:`~mp_gym.envs._task_hooks.TaskHooks` (scene, context, success, reward terms; see
there). This module is the machinery around them: construction, ``reset``, ``step``,
``run_targets``, rendering and pickling.

Observation and action conventions (TASKS.md): see :mod:`mp_gym.envs._layout`.

Reward variants: ``dense`` (task dense terms + safety), ``temporal_sparse`` (task terminal terms
on the last step, zero before, + per-step safety), ``sparse`` (``success`` = 1 on the last step
of a successful episode). ``info`` carries every term as ``reward_<name>``; the reward is their
sum (``sum(terms.values())``, exactly). Safety terms: ``joint_limit``, ``joint_velocity``,
``collision`` (arm contacts with anything but the allowed geoms), ``action_rate`` (squared change
of the clipped action against the previous step's, zero before the first; in absolute mode the
rotation entries count as the squared angle between consecutive commanded orientations
``exp(r)``, which is sign- and wrap-free where rotation vectors jump near |r| = π).

Episodes last ``episode_steps`` steps and end with ``truncated=True``; ``terminated`` is
always False (no terminal states). A diverged simulation ends the episode with
``truncated=True`` and ``info["error"]``; the observation then repeats the last finite one.
``reset(options={"context": c})`` uses a given context instead of sampling.

One episode loop: ``run_targets(poses, gripper)`` runs a whole trajectory of absolute pose
targets (n, n_arms, 7) and returns an :class:`~mp_gym.envs._episode.EpisodeOutcome`; it equals
``step`` with the equivalent absolute actions (position, rotation vector ``r`` with target
quaternion ``exp(r)``, gripper entry) bit for bit, sharing ``step``'s tail
(:func:`~mp_gym.envs._episode.finish_steps`). The control steps run in compiled code; a task
that implements ``_batch_terms(record) -> BatchTerms`` (its reward terms, success and metrics
vectorised over an :class:`~mp_gym.envs._episode.EpisodeRecord`) is scored once per episode,
other tasks by their per-step hooks after every control step.

Controller flags in every step's ``info`` (``target_clipped``, ``joint_limit_saturated``,
``ik_unreachable``, ``ik_residual``, ``ik_residual_angle``): see :mod:`mp_gym.envs._episode`.

Per-physics-step peaks: after every control step ``self.sensor_peaks`` (ndarray,
(model.nsensordata,)) holds the elementwise maximum of ``|data.sensordata|`` over that step's
``frame_skip`` physics steps (``run_targets`` records it per control step in
``EpisodeRecord.sensor_peaks``), so a task can check e.g. a force/torque sensor limit at every
physics step; add the sensors in ``_build_scene``.
"""

from __future__ import annotations

from typing import Any, ClassVar

import gymnasium as gym
import mujoco
import numpy as np

from mp_gym._checks import check_choice, check_int, check_positive, check_vector
from mp_gym.envs._controller import CartesianController
from mp_gym.envs._controller_kernels import FLAG_ACTION_CLIPPED, FLAG_DIVERGED, STATUS_BAD_INPUT
from mp_gym.envs._env_state import env_state, restore_env_state
from mp_gym.envs._episode import (
    SAFETY_WEIGHTS,
    BatchTerms,
    EpisodeOutcome,
    finish_steps,
    run_targets,
)
from mp_gym.envs._layout import (
    PENALTY_BAND,
    VELOCITY_FRACTION,
    make_renderer,
    render_image,
    setup_layout,
)
from mp_gym.envs._scene import Scene
from mp_gym.envs._task_hooks import TaskHooks
from mp_gym.envs._visual_meshes import visual_meshes_enabled

__all__ = ["PENALTY_BAND", "REWARD_VARIANTS", "SAFETY_WEIGHTS", "VELOCITY_FRACTION",
           "EpisodeOutcome", "MPGymEnv"]

REWARD_VARIANTS = ("dense", "temporal_sparse", "sparse")
ACTION_MODES = ("delta", "absolute")
RENDER_MODES = ("rgb_array", "depth_array")
_DIVERGED = "simulation diverged (non-finite state or bad acceleration)"


class MPGymEnv(TaskHooks, gym.Env[np.ndarray, np.ndarray]):
    """Common machinery of the mp_gym tasks; the hooks a task implements are those of
    :class:`~mp_gym.envs._task_hooks.TaskHooks`.

    Parameters
    ----------
    reward_variant : {"dense", "temporal_sparse", "sparse"}
    action_mode : {"delta", "absolute"}
    frame_skip : int
        Physics steps per env step (default 10: 50 Hz at dt = 0.002).
    episode_duration : float or None
        Episode length (s); ``None`` uses the task's ``default_episode_duration``.
    max_delta_pos, max_delta_rot : float
        Per-step limits of the target pose (m, rad).
    hold_time : float
        Success must hold for this long (s) at the end of the episode.
    render_mode : {"rgb_array", "depth_array"} or None
    width, height : int
        Image size (at most 640 × 480).
    camera : str, optional
        Camera name of the scene (``front``, ``side``, ``top``, and ``task``: the task's view
        framing its arm(s), object and goal, the default when the task defines one).
    render_quality : {"fast", "high"}
        ``fast`` turns off shadows, reflections and antialiasing (about 16× faster on CPU).
    """

    metadata: ClassVar[dict[str, Any]] = {"render_modes": list(RENDER_MODES), "render_fps": 50}

    def __new__(cls, *args: Any, **kwargs: Any) -> MPGymEnv:
        # Constructor arguments are kept for pickling (rebuild, then restore the state).
        self = super().__new__(cls)
        self._init_kwargs = dict(kwargs)
        return self

    def __init__(
        self,
        *,
        reward_variant: str = "dense",
        action_mode: str = "delta",
        frame_skip: int = 10,
        episode_duration: float | None = None,
        max_delta_pos: float = 0.02,
        max_delta_rot: float = 0.1,
        hold_time: float = 0.5,
        render_mode: str | None = None,
        width: int = 480,
        height: int = 480,
        camera: str | None = None,
        render_quality: str = "fast",
    ) -> None:
        self.reward_variant = check_choice(reward_variant, "reward_variant", REWARD_VARIANTS)
        self.action_mode = check_choice(action_mode, "action_mode", ACTION_MODES)
        self.frame_skip = check_int(frame_skip, "frame_skip", minimum=1)
        duration = self.default_episode_duration if episode_duration is None else episode_duration
        self.max_delta_pos = check_positive(max_delta_pos, "max_delta_pos")
        self.max_delta_rot = check_positive(max_delta_rot, "max_delta_rot")
        self.hold_time = check_positive(hold_time, "hold_time", allow_zero=True)
        self.render_mode = render_mode and check_choice(render_mode, "render_mode", RENDER_MODES)
        self.width = check_int(width, "width", minimum=1)
        self.height = check_int(height, "height", minimum=1)
        if self.width > 640 or self.height > 480:
            raise ValueError(f"`width`/`height` must be at most 640/480; got {width}/{height}")
        self.camera = camera
        self.render_quality = check_choice(render_quality, "render_quality", ("fast", "high"))

        with visual_meshes_enabled(render_mode is not None):  # drawn envs only
            self.scene: Scene = self._build_scene()
        self.model = self.scene.model
        self.data = mujoco.MjData(self.model)
        mujoco.mj_resetDataKeyframe(self.model, self.data, self.scene.home_key)
        mujoco.mj_forward(self.model, self.data)
        self.arms = self.scene.arms
        self.n_arms = len(self.arms)
        cameras = [self.model.camera(i).name for i in range(self.model.ncam)]
        if camera is None:  # the task's own view (SceneBuilder.add_camera), else the front one
            camera = self.camera = "task" if "task" in cameras else "front"
        if camera not in cameras:
            raise ValueError(f"`camera` {camera!r} is not a camera of the scene; cameras: "
                             f"{cameras}")
        self.controller = CartesianController(self.model, self.data, self.arms)
        self.dt = float(self.model.opt.timestep) * self.frame_skip
        duration = check_positive(duration, "episode_duration")
        self.episode_steps = check_int(round(duration / self.dt), "episode steps", minimum=1)
        self.hold_steps = round(self.hold_time / self.dt)
        self.metadata = {**type(self).metadata, "render_fps": round(1.0 / self.dt)}
        setup_layout(self)
        for a in range(len(self.arms)):  # quaternion sign: hemisphere of the home orientation
            self._kernel.set_obs_reference(a, self.controller.target(a)[1])
        self._renderer: mujoco.Renderer | None = None
        self._needs_reset = True
        self.context = np.zeros(len(self.context_low))

    # ------------------------------------------------------------------ Gymnasium API
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Start an episode; ``options={"context": c}`` fixes the context."""
        super().reset(seed=seed)
        options = options or {}
        if options.get("context") is not None:
            context = check_vector(options["context"], "context", len(self.context_low))
            if np.any(context < self.context_low) or np.any(context > self.context_high):
                raise ValueError(
                    f"`context` must lie in [{self.context_low}, {self.context_high}]; "
                    f"got {context}"
                )
            self.context = context
        else:
            self.context = np.array(self._sample_context(), dtype=float)
        mujoco.mj_resetDataKeyframe(self.model, self.data, self.scene.home_key)
        self._reset_task()
        mujoco.mj_forward(self.model, self.data)
        self.controller.reset()
        self._step_count = 0
        self._hold = 0
        self._success_any = False
        self._prev_action[:] = 0.0
        self._kernel.reset_rate()
        self._allowed[:] = 0  # shared with the env kernel: filled in place
        self._allowed[list(self._allowed_contact_geoms())] = 1
        self._needs_reset = False
        self._safety[:] = 0.0
        self._peaks[:] = 0.0
        obs = self._observe()
        self._last_obs = obs.copy()
        return obs.copy(), {"context": self.context.copy()}

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """Advance one control step (``frame_skip`` physics steps)."""
        if self._needs_reset:
            raise gym.error.ResetNeeded("call reset() before step() (and after an episode ends)")
        a = action
        if not (type(a) is np.ndarray and a.dtype == np.float64 and a.flags.c_contiguous):
            try:
                a = np.ascontiguousarray(action, dtype=np.float64)
            except (TypeError, ValueError) as exc:
                raise ValueError(
                    f"`action` must be an array of real numbers; got {action!r}"
                ) from exc
        if a.shape != self._act_low.shape:
            raise ValueError(
                f"`action` must have shape {self._act_low.shape}; got {a.shape} "
                "(layout per arm: 6 pose entries, then 1 gripper entry if the arm has a gripper)"
            )
        flags = self._kernel.step(a)
        if flags == STATUS_BAD_INPUT:
            raise ValueError("`action` must contain only finite values (no NaN or inf)")
        if flags & FLAG_DIVERGED:
            return self._diverged(flags)
        obs = self._obs
        if not self.static_task_obs:
            obs[self._task_slice] = self._task_obs()
        rewards, info = self._finish_step(
            np.array([flags]), self._kernel.residual()[None], self._safety[None],
            self._step_terms())
        self._last_obs = out = obs.copy()
        return out, float(rewards[0]), False, self._needs_reset, info

    def _step_terms(self) -> BatchTerms:
        """The per-step hooks' terms of the current state, as a one-row :class:`BatchTerms`."""
        self._after_observe()
        success = np.array([bool(self._success())])
        if self.reward_variant == "sparse":
            dense = terminal = {}
        else:
            dense, terminal = self._task_reward_terms()
            dense = {k: np.array([v], dtype=float) for k, v in dense.items()}
            terminal = {k: np.array([v], dtype=float) for k, v in terminal.items()}
        metrics = {k: np.array([v]) for k, v in self._metrics().items()}
        return BatchTerms(success, dense, terminal, metrics)

    def _finish_step(
        self, flags: np.ndarray, residual: np.ndarray, safety: np.ndarray, terms: BatchTerms
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """The step tail shared by ``step`` and ``run_targets`` (n >= 1 control steps)."""
        rewards, info = finish_steps(self, flags, residual, safety, terms)
        if self._step_count >= self.episode_steps:
            self._needs_reset = True
        return rewards, info

    def _diverged(self, flags: int) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        self._step_count += 1
        self._needs_reset = True
        info = {"action_clipped": bool(flags & FLAG_ACTION_CLIPPED), "error": _DIVERGED,
                "is_success": False, "success_any": self._success_any}
        self._obs[:] = self._last_obs
        return self._last_obs.copy(), 0.0, False, True, info  # last finite observation

    def run_targets(
        self, poses: Any, gripper: Any = 1.0, *, record: bool = False
    ) -> EpisodeOutcome:
        """Run control steps to absolute pose targets, from the current state (after ``reset``).

        Parameters
        ----------
        poses : array-like, shape (n, n_arms, 7)
            Target TCP pose of every arm at the end of each control step: position (m) and
            unit quaternion wxyz. Positions outside the workspace are clipped (flagged).
        gripper : float or array-like, shape (n,) or (n, n_arms)
            Gripper command (−1 closed … +1 open) per step and arm (ignored without gripper).
        record : bool
            Keep the :class:`~mp_gym.envs._episode.EpisodeRecord` in the outcome.

        Runs ``min(n, episode_steps - steps so far)`` steps (fewer if the simulation diverges:
        ``info["error"]``), bit-identical to ``step`` with the equivalent absolute actions.
        """
        if self._needs_reset:
            raise gym.error.ResetNeeded("call reset() before run_targets()")
        batch = type(self)._batch_terms is not TaskHooks._batch_terms
        return run_targets(self, poses, gripper, record, batch)

    def _observe(self) -> np.ndarray:
        """Full observation from the current data (reset path; ``step`` updates in place)."""
        obs = self._obs
        self._kernel.observe()
        obs[self._task_slice] = self._task_obs()
        obs[self._context_slice] = self.context
        self._after_observe()
        return obs

    def _arm_names(self) -> list[str]:  # the observation layout's key prefixes, arm order
        return [arm.prefix for arm in self.arms]

    def tcp_state(self, arm_index: int = 0) -> np.ndarray:
        """Measured TCP state of one arm after the last step: pos (3), quat (4), lin/ang vel."""
        return self._tcp[arm_index].copy()

    def target_pose(self, arm_index: int = 0) -> tuple[np.ndarray, np.ndarray]:
        """The controller's current target pose of one arm (pos, quat wxyz)."""
        return self.controller.target(arm_index)

    # ------------------------------------------------------------------ rendering
    def render(self) -> np.ndarray | None:
        """Image of the current state (``rgb_array``: uint8 H×W×3, ``depth_array``: float H×W)."""
        if self.render_mode is None:
            gym.logger.warn("render() called without render_mode; pass render_mode='rgb_array'")
            return None
        if self._renderer is None:
            self._renderer = make_renderer(self)
        return render_image(self, self._renderer)

    def close(self) -> None:
        """Release the renderer."""
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    def __getstate__(self) -> dict[str, Any]:
        return env_state(self)

    def __setstate__(self, state: dict[str, Any]) -> None:
        restore_env_state(self, state)
