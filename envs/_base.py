"""Base class of the mp_gym MuJoCo tasks (Gymnasium 1.x API, model built from a spec).

A task subclasses :class:`MPGymEnv` and implements four hooks (plus optional ones):

- ``_build_scene(self) -> Scene``: compose the scene with :class:`~mp_gym.envs._scene.SceneBuilder`
  (arms, objects) and compile it. Called once in ``__init__``.
- ``_sample_context(self) -> ndarray``: draw the context vector from ``self.np_random``
  (shape ``(len(context_low),)``, within ``[context_low, context_high]``).
- ``_success(self) -> bool``: the instantaneous success condition (the base class judges it at
  the end after ``hold_time`` seconds and reports ``success_any``).
- ``_task_reward_terms(self) -> (dense, terminal)``: two dicts of float reward terms; the
  base class adds the safety terms and composes them per reward variant (below).

Subclasses set their own attributes before calling ``super().__init__(**kwargs)`` (the scene
is built inside it). Optional hooks: ``_after_observe(self)`` (shared per-step quantities),
``_reset_task(self)`` (put objects/goal markers into ``self.data`` for
``self.context``; called after the home keyframe is loaded, before ``mj_forward``),
``_task_obs(self) -> ndarray`` (object poses; shape fixed per task), ``_metrics(self) -> dict``
(task metrics for ``info``), ``_allowed_contact_geoms(self) -> set[int]`` (geoms the arms may
touch without the collision penalty, e.g. the pushed box). Class attributes: ``context_low`` /
``context_high`` (required), ``context_names``, ``default_episode_duration`` (s),
``workspace_low`` / ``workspace_high`` (target-position box, m), ``static_task_obs`` (True when
``_task_obs`` only changes at reset). During ``step`` the measured TCP states are in
``self._tcp`` (narm, 13: pos, quat, linear and angular velocity) before ``_after_observe``.

Conventions (TASKS.md)
----------------------
Observation, per arm: joint positions (nj), joint velocities (nj), TCP position (3),
TCP quaternion wxyz (4; its sign puts it in the hemisphere of the home TCP orientation, so it
is continuous for every orientation within 180° of home), gripper opening (1, arms with a
gripper); then the task observation, then the context vector. ``observation_layout`` maps
names (``q``, ``qd``, ``tcp_pos``, ``tcp_quat``, ``gripper`` with the arm prefix, ``task``,
``context``) to slices.

Action, per arm: 6 pose entries then 1 gripper entry for arms with a gripper (−1 closed … +1
open, linear in the opening width).

- ``action_mode="delta"`` (default): ``(dx, dy, dz)`` in m and a world-frame rotation vector in
  rad applied to the previous *target* pose; the Box bounds are the per-step limits
  ``max_delta_pos`` / ``max_delta_rot`` (per component).
- ``action_mode="absolute"``: target position (within the task workspace) and orientation as a
  rotation vector (|r| ≤ π); the target moves at most ``max_delta_pos`` (m) and
  ``max_delta_rot`` (rad) per step towards it.

Out-of-bounds actions are clipped to the Box (``info["action_clipped"]`` is then True); target
positions are clipped to the workspace. NaN/inf or a wrong shape raise ``ValueError``. Within a
step the controller moves the target linearly (slerp) over ``frame_skip`` physics steps.

Reward variants: ``dense`` (task dense terms + safety), ``temporal_sparse`` (task terminal terms
on the last step, zero before, + per-step safety), ``sparse`` (``success`` = 1 on the last step
of a successful episode). ``info`` carries every term as ``reward_<name>``; the reward is their
sum (``sum(terms.values())``, exactly). Safety terms: ``joint_limit``, ``joint_velocity``,
``collision`` (arm contacts with anything but the allowed geoms), ``action_rate``.

Episodes last ``episode_steps`` steps and end with ``truncated=True``; ``terminated`` is
always False (no terminal states). A diverged simulation ends the episode with
``truncated=True`` and ``info["error"]``; the observation then repeats the last finite one.
``reset(options={"context": c})`` uses a given context instead of sampling.

Fast open-loop path: ``self.controller.track(..., physics=False)`` computes the joint references
of a whole pose trajectory and ``self.controller.play(ctrl)`` runs the physics without Python
per step (see :mod:`mp_gym.envs._controller`).
"""

from __future__ import annotations

import abc
import math
from typing import Any, ClassVar

import gymnasium as gym
import mujoco
import numpy as np
from gymnasium import spaces

from mp_gym._checks import check_choice, check_int, check_positive, check_vector
from mp_gym.envs._controller import CartesianController
from mp_gym.envs._env_state import env_state, restore_env_state
from mp_gym.envs._scene import Scene
from mp_gym.envs._visual_meshes import visual_meshes_enabled

__all__ = ["REWARD_VARIANTS", "MPGymEnv"]

REWARD_VARIANTS = ("dense", "temporal_sparse", "sparse")
ACTION_MODES = ("delta", "absolute")
RENDER_MODES = ("rgb_array", "depth_array")

LIMIT_MARGIN = 0.1
"""Joint-limit penalty band (rad) inside the joint ranges."""
VELOCITY_FRACTION = 0.9
"""Joint speeds above this fraction of the limits are penalised."""
SAFETY_WEIGHTS = {"joint_limit": 1.0, "joint_velocity": 0.1, "collision": 0.1, "action_rate": 0.01}
"""Weights of the common safety terms (each term is ``-weight * penalty``)."""


class MPGymEnv(gym.Env[np.ndarray, np.ndarray], abc.ABC):
    """Common machinery of the mp_gym tasks; see the module docstring for the hooks.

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
    default_episode_duration: ClassVar[float] = 3.0
    context_low: ClassVar[np.ndarray]
    context_high: ClassVar[np.ndarray]
    context_names: ClassVar[tuple[str, ...]] = ()
    static_task_obs: ClassVar[bool] = False
    """True when ``_task_obs`` only changes at reset (then it is not recomputed per step)."""
    workspace_low: ClassVar[tuple[float, float, float]] = (0.1, -0.6, 0.01)
    workspace_high: ClassVar[tuple[float, float, float]] = (0.9, 0.6, 0.9)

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
        if render_mode is not None:
            check_choice(render_mode, "render_mode", RENDER_MODES)
        self.render_mode = render_mode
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
        for a in range(len(self.arms)):  # quaternion sign: hemisphere of the home orientation
            self.controller._kernel.set_obs_reference(a, self.controller.target(a)[1])
        self.dt = float(self.model.opt.timestep) * self.frame_skip
        duration = check_positive(duration, "episode_duration")
        self.episode_steps = check_int(round(duration / self.dt), "episode steps", minimum=1)
        self.hold_steps = round(self.hold_time / self.dt)
        self._step_time_check = (self.frame_skip - 0.5) * float(self.model.opt.timestep)
        self.metadata = {**type(self).metadata, "render_fps": round(1.0 / self.dt)}
        self._setup_spaces()
        self._renderer: mujoco.Renderer | None = None
        self._needs_reset = True
        self.context = np.zeros(len(self.context_low))
        self._arm_geoms = self._collect_arm_geoms()

    # ------------------------------------------------------------------ hooks
    @abc.abstractmethod
    def _build_scene(self) -> Scene:
        """Compose and compile the task's scene."""

    @abc.abstractmethod
    def _sample_context(self) -> np.ndarray:
        """Draw a context vector from ``self.np_random``."""

    def sample_context(self, rng: np.random.Generator | None = None) -> np.ndarray:
        """A context of the task's distribution drawn with ``rng`` (default: the env's own
        ``np_random``, as ``reset`` draws it); the env's state is left unchanged."""
        if rng is None:
            return np.array(self._sample_context(), dtype=float)
        own = self._np_random
        self._np_random = rng
        try:
            return np.array(self._sample_context(), dtype=float)
        finally:
            self._np_random = own

    def success_tolerances(self) -> dict[str, float]:
        """Terminal metric (``info`` key) -> tolerance of this env's success criterion."""
        raise NotImplementedError(f"{type(self).__name__} does not state its success tolerances")

    @abc.abstractmethod
    def _success(self) -> bool:
        """Instantaneous success condition."""

    @abc.abstractmethod
    def _task_reward_terms(self) -> tuple[dict[str, float], dict[str, float]]:
        """Dense and terminal task reward terms (floats; same keys every step)."""

    def _reset_task(self) -> None:
        """Place objects and markers for ``self.context`` (default: nothing)."""

    def _task_obs(self) -> np.ndarray:
        """Task observation (object poses); default empty."""
        return np.zeros(0)

    def _after_observe(self) -> None:
        """Compute quantities shared by ``_success``, the rewards and the metrics (default none).

        Called after every observation (in ``reset`` and ``step``); ``self._tcp`` then holds the
        measured TCP states (narm, 13).
        """

    def _metrics(self) -> dict[str, float]:
        """Task metrics for ``info`` (default none)."""
        return {}

    def _allowed_contact_geoms(self) -> set[int]:
        """Geoms the arms may touch without the collision penalty (default none)."""
        return set()

    # ------------------------------------------------------------------ setup
    def _setup_spaces(self) -> None:
        lows, highs = [], []
        for arm in self.arms:
            if self.action_mode == "delta":
                low = [-self.max_delta_pos] * 3 + [-self.max_delta_rot] * 3
                high = [self.max_delta_pos] * 3 + [self.max_delta_rot] * 3
            else:
                low = [*self.workspace_low, -math.pi, -math.pi, -math.pi]
                high = [*self.workspace_high, math.pi, math.pi, math.pi]
            if arm.gripper_actuator_id >= 0:
                low, high = [*low, -1.0], [*high, 1.0]
            lows += low
            highs += high
        self._act_low = np.array(lows)
        self._act_high = np.array(highs)
        self.action_space = spaces.Box(self._act_low, self._act_high, dtype=np.float64)
        self._pose_index = []
        self._grip_index = []
        start = 0
        for arm in self.arms:
            self._pose_index.append(slice(start, start + 6))
            start += 6
            if arm.gripper_actuator_id >= 0:
                self._grip_index.append((start, arm.gripper_actuator_id, arm.robot.gripper_open))
                start += 1
        self._ws_lo = np.tile(np.array(self.workspace_low, dtype=float), (self.n_arms, 1))
        self._ws_hi = np.tile(np.array(self.workspace_high, dtype=float), (self.n_arms, 1))
        self._act6 = np.zeros((self.n_arms, 6))
        self._pos_buf = np.zeros((self.n_arms, 3))
        self._quat_buf = np.zeros((self.n_arms, 4))
        self._tcp = np.zeros((self.n_arms, 13))
        self._safety = np.zeros(3)  # joint-limit, velocity-limit, action-rate penalties
        self._clipped = np.zeros(len(self._act_low))
        self._prev_action = np.zeros(len(self._act_low))
        self.context_low = np.asarray(self.context_low, dtype=float)
        self.context_high = np.asarray(self.context_high, dtype=float)
        layout, start = {}, 0
        for arm, name in zip(self.arms, self._arm_names(), strict=True):
            n = arm.n_joints
            for key, size in (("q", n), ("qd", n), ("tcp_pos", 3), ("tcp_quat", 4)):
                layout[f"{name}{key}"] = slice(start, start + size)
                start += size
            if arm.gripper_actuator_id >= 0:
                layout[f"{name}gripper"] = slice(start, start + 1)
                start += 1
        self._n_robot_obs = start
        task = self._task_obs()
        layout["task"] = self._task_slice = slice(start, start + task.size)
        start += task.size
        layout["context"] = self._context_slice = slice(start, start + len(self.context_low))
        start += len(self.context_low)
        self.observation_layout = layout
        self._obs = np.zeros(start)
        self._last_obs = np.zeros(start)
        self.observation_space = spaces.Box(-np.inf, np.inf, shape=(start,), dtype=np.float64)
        grip_offsets = [-1] * self.n_arms
        grip_widths = [0.0] * self.n_arms
        k = 0
        for a, arm in enumerate(self.arms):
            if arm.gripper_actuator_id >= 0:
                grip_offsets[a], _, grip_widths[a] = self._grip_index[k]
                k += 1
        self.controller._kernel.env_configure(
            self._act_low, self._act_high, [ix.start for ix in self._pose_index], grip_offsets,
            grip_widths, self._ws_lo, self._ws_hi, self.max_delta_pos, self.max_delta_rot,
            self.frame_skip, self.action_mode == "absolute", self._clipped, self._prev_action,
            self._obs, self._tcp, self._safety, LIMIT_MARGIN, VELOCITY_FRACTION,
        )

    def _arm_names(self) -> list[str]:
        return [arm.prefix for arm in self.arms]

    def _collect_arm_geoms(self) -> np.ndarray:
        model = self.model
        mask = np.zeros(model.ngeom, dtype=bool)
        for arm in self.arms:
            root = arm.root_body_id
            for g in range(model.ngeom):
                body = model.geom_bodyid[g]
                while body not in (0, root):
                    body = model.body_parentid[body]
                if body == root:
                    mask[g] = True
        return mask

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
        self._allowed = np.zeros(self.model.ngeom, dtype=bool)
        self._allowed[list(self._allowed_contact_geoms())] = True
        self._needs_reset = False
        self._safety[:] = 0.0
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
        time_before = self.data.time
        flags = self.controller._kernel.env_step(a)
        if flags < 0:
            raise ValueError("`action` must contain only finite values (no NaN or inf)")
        # MuJoCo resets the data itself on a bad acceleration: the clock then jumps back.
        ok = not (flags & 1) and self.data.time > time_before + self._step_time_check
        self._step_count += 1
        truncated = self._step_count >= self.episode_steps
        info: dict[str, Any] = {"action_clipped": bool(flags & 2)}
        if not ok:
            self._needs_reset = True
            info["error"] = "simulation diverged (non-finite state or bad acceleration)"
            info["is_success"] = False
            info["success_any"] = self._success_any
            self._obs[:] = self._last_obs
            return self._last_obs.copy(), 0.0, False, True, info  # last finite observation
        obs = self._obs
        if not self.static_task_obs:
            task = self._task_obs()
            obs[self._task_slice] = task
        self._after_observe()
        success_now = bool(self._success())
        self._hold = self._hold + 1 if success_now else 0
        self._success_any = self._success_any or success_now
        is_success = success_now and self._hold >= self.hold_steps
        reward, terms = self._get_rew(self._clipped, truncated, is_success)
        for name, value in terms.items():
            info["reward_" + name] = value
        info["is_success"] = is_success
        info["success_any"] = self._success_any
        info.update(self._metrics())
        if truncated:
            self._needs_reset = True
        self._last_obs = out = obs.copy()
        return out, reward, False, truncated, info

    def _observe(self) -> np.ndarray:
        """Full observation from the current data (reset path; ``step`` updates in place)."""
        obs = self._obs
        self.controller._kernel.observe(
            obs, self._tcp, self._safety, LIMIT_MARGIN, VELOCITY_FRACTION
        )
        obs[self._task_slice] = self._task_obs()
        obs[self._context_slice] = self.context
        self._after_observe()
        return obs

    def _get_rew(
        self, action: np.ndarray, last: bool, is_success: bool
    ) -> tuple[float, dict[str, float]]:
        """Compose task and safety terms per reward variant; reward = sum of the terms."""
        terms: dict[str, float] = {}
        if self.reward_variant == "sparse":
            terms["success"] = 1.0 if (last and is_success) else 0.0
        else:
            dense, terminal = self._task_reward_terms()
            if self.reward_variant == "dense":
                terms.update(dense)
            else:
                for name, value in terminal.items():
                    terms[name] = float(value) if last else 0.0
            terms.update(self._safety_terms(action))
        return sum(terms.values()), terms

    def _safety_terms(self, action: np.ndarray) -> dict[str, float]:
        """Common per-step safety terms (penalties computed by the kernel, contacts here)."""
        w = SAFETY_WEIGHTS
        joint_limit, joint_velocity, action_rate = self._safety.tolist()
        n_bad = 0
        if self.data.ncon:
            contact = self.data.contact
            g1, g2 = contact.geom1, contact.geom2
            arm1, arm2 = self._arm_geoms[g1], self._arm_geoms[g2]
            involved = (arm1 & ~self._allowed[g2]) | (arm2 & ~self._allowed[g1])
            n_bad = int(np.count_nonzero(involved))
        return {
            "joint_limit": -w["joint_limit"] * joint_limit,
            "joint_velocity": -w["joint_velocity"] * joint_velocity,
            "collision": -w["collision"] * n_bad,
            "action_rate": -w["action_rate"] * action_rate,
        }

    # ------------------------------------------------------------------ state access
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
            if self.render_quality == "fast":
                self.model.vis.quality.offsamples = 0  # no antialiasing
            from mp_gym._gl import open_renderer  # one clear error without OpenGL

            self._renderer = open_renderer(self.model, self.height, self.width)
            if self.render_mode == "depth_array":
                self._renderer.enable_depth_rendering()
        renderer = self._renderer
        renderer.update_scene(self.data, camera=self.camera)
        if self.render_quality == "fast":
            renderer.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = False
            renderer.scene.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = False
        return renderer.render().copy()

    def close(self) -> None:
        """Release the renderer."""
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    # ------------------------------------------------------------------ pickling
    def __getstate__(self) -> dict[str, Any]:
        return env_state(self)

    def __setstate__(self, state: dict[str, Any]) -> None:
        restore_env_state(self, state)
