"""Residual step-based RL: a movement primitive is the base policy, the agent corrects it.

The primitive's pose trajectory (θ = 0 of :class:`~mp_gym._episodic._env.EpisodicMPEnv` at the
episode's context) gives one absolute Cartesian set-point per control step; the agent adds a
bounded residual to each set-point before the step-based env's controller tracks it.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
import numpy.typing as npt
from gymnasium import spaces

from mp_gym._checks import check_array, check_choice, check_positive
from mp_gym._episodic._env import EpisodicMPEnv
from mp_gym._episodic._search import OBJECTIVES, success_objective
from mp_gym.envs._actions import poses_to_actions
from mp_gym.policies._rotations import quaternion_exp, quaternion_log, quaternion_product

__all__ = ["ResidualMPEnv"]


class ResidualMPEnv(gym.Env[np.ndarray, np.ndarray]):
    """Step-based task whose action is a bounded residual on a movement primitive's set-points.

    At ``reset`` the context is drawn exactly as :meth:`EpisodicMPEnv.reset` draws it (same
    seed, same context; ``options["context"]`` fixes it) and the primitive imitated for it
    (θ = 0) is rolled out open loop into the base absolute actions ``base_actions``
    (episode_steps, n_act) of the step-based env (``action_mode="absolute"``). At control step
    :math:`k` the agent's residual :math:`r \\in [-1, 1]^{6 n_\\text{arms}}` moves the base
    set-point :math:`(p_k, q_k)` of each arm to

    .. math::

        p = p_k + \\Delta_p \\, r_{0:3}, \\qquad
        q = \\exp(\\Delta_r \\, r_{3:6}) \\otimes q_k

    (world-frame rotation residual; :math:`\\Delta_p` = ``residual_position`` in m,
    :math:`\\Delta_r` = ``residual_rotation`` in rad), clipped to the env's action Box; the
    gripper entries stay the task's constant. This is residual policy learning
    (Silver et al., 2018, "Residual Policy Learning"; Johannink et al., 2019, "Residual
    Reinforcement Learning for Robot Control") with the primitive as the base controller.

    **Zero residual = the primitive, exactly**: where an arm's rotation residual is exactly
    zero its base rotation vector is used untouched (no quaternion round trip), and adding a
    zero position residual leaves the position unchanged, so the all-zero action sends the
    very actions :meth:`EpisodicMPEnv.run_episode` sends with ``execution="closed_loop"``:
    same return, success and metrics, bit for bit.

    Observation (Box(-inf, inf), float64), in this order (``observation_layout`` maps the
    names to slices):

    - the step-based env's observation (its own ``observation_layout``: per arm ``q``, ``qd``,
      ``tcp_pos``, ``tcp_quat``, ``gripper`` with the arm prefix, then ``task``, ``context``);
    - ``phase`` (1): k / episode_steps, 0 at reset, 1 after the last step;
    - per arm ``<prefix>base_pos`` (3, m) and ``<prefix>base_rotvec`` (3, rad): the base
      set-point of the next step, ``base_actions[k]`` (after the last step: the last one).

    Action: Box [-1, 1]^(6 × n_arms), float64, per arm the position residual (3) then the
    rotation residual (3) in units of ``residual_position`` / ``residual_rotation``. Out of
    the Box it is **clipped** (``info["residual_clipped"]`` is then True); NaN, inf or a wrong
    shape raise ``ValueError``.

    Reward: the step-based env's per-step reward of ``reward_variant``. With
    ``objective="success"`` the step that ends the episode also gets the success-aligned
    :func:`~mp_gym._episodic._search.success_objective` of its info (bonus for success minus
    the terminal errors in units of the task's success tolerances), so the episode return is
    the task return plus the objective the episodic refinement optimises. With
    ``residual_cost`` > 0 every step also pays ``-residual_cost · mean(r²)``
    (``info["reward_residual"]``): the residual then stays at zero unless moving away from the
    primitive earns more (residual RL: Silver et al. 2018, "Residual Policy Learning";
    Johannink et al., ICRA 2019). ``info`` is the
    inner env's (``is_success``, ``success_any``, the metrics, ``reward_<term>``,
    ``action_clipped``) plus ``residual_clipped`` (and ``success_objective`` on the last step
    with ``objective="success"``). Episodes end with ``truncated=True`` after
    ``episode_steps`` steps; ``step`` after that raises ``gymnasium.error.ResetNeeded``.

    Parameters
    ----------
    task : str
        Task name: ``"PandaReach"``, ``"DualPandaPanelRotate"`` or ``"PandaBoxPush"``.
    primitive : str, optional
        The base primitive (default: the task's natural one); see :class:`EpisodicMPEnv`.
    mode : {"contextual", "oracle"}
        How the base primitive follows the context (see :class:`EpisodicMPEnv`).
    residual_position : float
        Position residual (m) of an action entry of 1; > 0.
    residual_rotation : float
        Rotation residual (rad) of an action entry of 1; > 0.
    objective : {"return", "success"}
        ``"success"`` adds the success-aligned objective on the last step (see above).
    reward_variant : {"dense", "temporal_sparse", "sparse"}
    env_kwargs : dict, optional
        More options of the step-based task (e.g. ``episode_duration``, ``width``, ``height``,
        ``camera``, ``render_quality``).
    render_mode : {"rgb_array", "depth_array"}, optional
        Passed to the step-based env; :meth:`render` returns its image.
    residual_cost : float
        Weight of the per-step residual penalty (≥ 0; default 0: none).
    """

    metadata = {"render_modes": ["rgb_array", "depth_array"], "render_fps": 50}  # noqa: RUF012

    def __init__(self, task: str = "PandaReach", primitive: str | None = None, *,
                 mode: str = "contextual", residual_position: float = 0.01,
                 residual_rotation: float = 0.05, objective: str = "return",
                 reward_variant: str = "dense", env_kwargs: dict[str, Any] | None = None,
                 render_mode: str | None = None, residual_cost: float = 0.0) -> None:
        self.residual_cost = check_positive(residual_cost, "residual_cost", allow_zero=True)
        if not np.isfinite(self.residual_cost):
            raise ValueError(f"`residual_cost` must be finite; got {residual_cost}")
        self.residual_position = check_positive(residual_position, "residual_position")
        self.residual_rotation = check_positive(residual_rotation, "residual_rotation")
        self.objective = check_choice(objective, "objective", OBJECTIVES)
        inner_kwargs = {**(env_kwargs or {}),
                        **({"render_mode": render_mode} if render_mode else {})}
        self.episodic = EpisodicMPEnv(task, primitive, mode=mode, execution="closed_loop",
                                      reward_variant=reward_variant, env_kwargs=inner_kwargs)
        self.env = self.episodic.env
        self.task = task
        self.render_mode = self.env.render_mode
        self.metadata = {**type(self).metadata, "render_fps": self.env.metadata["render_fps"]}
        self._pose_index = list(self.env._pose_index)
        self._act_low, self._act_high = self.env._act_low, self.env._act_high
        n_arms = self.env.n_arms
        self.action_space = spaces.Box(-1.0, 1.0, shape=(6 * n_arms,), dtype=np.float64)
        layout = dict(self.env.observation_layout)
        start = self.env.observation_space.shape[0]
        layout["phase"] = slice(start, start + 1)
        start += 1
        for name in self.env._arm_names():
            layout[f"{name}base_pos"] = slice(start, start + 3)
            layout[f"{name}base_rotvec"] = slice(start + 3, start + 6)
            start += 6
        self.observation_layout = layout
        self._n_inner_obs = self.env.observation_space.shape[0]
        self.observation_space = spaces.Box(-np.inf, np.inf, shape=(start,), dtype=np.float64)
        self._base_actions: np.ndarray | None = None
        self._context: np.ndarray | None = None
        self._k = 0
        self._done = True

    # ------------------------------------------------------------------ properties
    @property
    def context(self) -> np.ndarray | None:
        """Context (context_size,) of the current episode (None before the first reset)."""
        return None if self._context is None else self._context.copy()

    @property
    def base_actions(self) -> np.ndarray | None:
        """The primitive's absolute actions (episode_steps, n_act) of the current episode, a
        copy (None before the first reset)."""
        return None if self._base_actions is None else self._base_actions.copy()

    @property
    def episode_steps(self) -> int:
        """Control steps per episode."""
        return int(self.env.episode_steps)

    @property
    def n_arms(self) -> int:
        """Number of arms (the action has 6 entries per arm)."""
        return int(self.env.n_arms)

    # ------------------------------------------------------------------ Gymnasium API
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None
              ) -> tuple[np.ndarray, dict[str, Any]]:
        """Draw a context (or take ``options["context"]``) and start the episode at it.

        Returns the observation (see the class docstring) and ``info`` with ``context``.
        """
        super().reset(seed=seed)
        context, _ = self.episodic.reset(seed=seed, options=options)
        episodic = self.episodic
        poses = episodic._poses(np.zeros(episodic.theta_size), context)
        self._base_actions = np.clip(poses_to_actions(self.env, poses, episodic.task_spec.gripper),
                                     self.env._act_low, self.env._act_high)  # within the Box
        self._context = context
        from mp_gym.envs.protocol import context_seed  # the episodic env's physics (#11)

        inner_obs, info = self.env.reset(seed=context_seed(context),
                                         options={"context": context})
        self._k = 0
        self._done = False
        return self._observation(inner_obs), info

    def step(self, action: npt.ArrayLike) -> tuple[np.ndarray, float, bool, bool, dict]:
        """Apply the residual ``action`` (6 × n_arms,) to the base set-point of this step."""
        if self._done:
            raise gym.error.ResetNeeded(
                "ResidualMPEnv: call reset() before step() (and after an episode ends, i.e. "
                f"after {self.episode_steps} steps or a diverged simulation)")
        residual = check_array(action, "action", self.action_space.shape,
                               hint="(per arm: position residual (3), rotation residual (3), "
                                    "each in [-1, 1])")
        clipped = np.clip(residual, -1.0, 1.0)
        absolute = self._apply_residual(self._base_actions[self._k], clipped)
        inner_obs, reward, terminated, truncated, info = self.env.step(absolute)
        self._k += 1
        info["residual_clipped"] = bool(np.any(clipped != residual))
        reward = float(reward)
        if self.residual_cost:
            info["reward_residual"] = -self.residual_cost * float(np.mean(clipped * clipped))
            reward += info["reward_residual"]
        if terminated or truncated:
            self._done = True
            if self.objective == "success":
                info["success_objective"] = success_objective(
                    info, self.episodic.success_tolerances)
                reward += info["success_objective"]
        return self._observation(inner_obs), reward, terminated, truncated, info

    def render(self) -> np.ndarray | None:
        """Image of the step-based env (needs ``render_mode``; see its ``render``)."""
        return self.env.render()

    def close(self) -> None:
        """Close the episodic env and with it the step-based env."""
        self.episodic.close()

    # ------------------------------------------------------------------ internals
    def _apply_residual(self, base: np.ndarray, residual: np.ndarray) -> np.ndarray:
        """Absolute action (n_act,) of ``base`` (n_act,) moved by ``residual`` in [-1, 1]."""
        if not residual.any():
            return base  # bit-identical to the primitive (the env copies it into its buffer)
        action = base.copy()
        for a, index in enumerate(self._pose_index):
            r = residual[6 * a:6 * a + 6]
            p = slice(index.start, index.start + 3)
            action[p] = base[p] + self.residual_position * r[:3]
            if r[3:].any():
                rotvec = slice(index.start + 3, index.stop)
                q = quaternion_product(quaternion_exp(self.residual_rotation * r[3:]),
                                       quaternion_exp(base[rotvec]))
                action[rotvec] = quaternion_log(q)
        return np.clip(action, self._act_low, self._act_high)

    def _observation(self, inner_obs: np.ndarray) -> np.ndarray:
        obs = np.empty(self.observation_space.shape[0])
        obs[:self._n_inner_obs] = inner_obs
        obs[self._n_inner_obs] = self._k / self.episode_steps
        base = self._base_actions[min(self._k, self._base_actions.shape[0] - 1)]
        start = self._n_inner_obs + 1
        for index in self._pose_index:
            obs[start:start + 6] = base[index]
            start += 6
        return obs
