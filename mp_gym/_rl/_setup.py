"""Run configuration, environment and model construction of the RL refinement."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from mp_gym._checks import check_choice, check_int, check_positive

__all__ = ["ALGOS", "DEFAULT_HYPERPARAMETERS", "MODES", "RLConfig", "build_model", "make_env",
           "require_sb3", "zero_mean_action"]

ALGOS = ("ppo", "sac")
MODES = ("episodic", "residual")

#: Hyper-parameters per (mode, algo); ``algo_kwargs`` of :class:`RLConfig` override entries.
#: Episodic PPO: one-step episodes, so the discount is irrelevant and the advantage is the
#: return minus the value of the context; unit policy noise (``log_std_init = 0``) is the first
#: CMA-ES generation's search distribution (:class:`~mp_gym._rl._episodic_rl.EpisodicRLEnv`).
#: Residual: 150 (PandaReach) to 225 (panel) control steps per episode, γ = 0.98 (a horizon of
#: about 50 steps = 1 s); small initial noise, since the residual's scale is already a bound.
DEFAULT_HYPERPARAMETERS: dict[tuple[str, str], dict[str, Any]] = {
    # measured on PandaReach with a 2 s deadline (imitation 0 %): 64 episodes per rollout at
    # lr 3e-4 reached 100 % held-out success only at 2048 episodes, 32 at lr 1e-3 at 512
    # (and kept 100 % on the default task over 1024)
    ("episodic", "ppo"): {"n_steps": 32, "batch_size": 16, "n_epochs": 10,
                          "learning_rate": 1e-3, "gamma": 0.99, "gae_lambda": 1.0,
                          "clip_range": 0.2, "ent_coef": 0.0,
                          "policy_kwargs": {"net_arch": [64, 64], "log_std_init": 0.0}},
    # SAC squashes its Gaussian into the Box (θ bounds / search scale: up to ±60 units), so the
    # initial noise must be small there; supported, but not tuned like episodic PPO
    ("episodic", "sac"): {"learning_starts": 64, "batch_size": 64, "gamma": 0.0,
                          "buffer_size": 100_000,
                          "policy_kwargs": {"net_arch": [64, 64], "log_std_init": -3.0}},
    ("residual", "ppo"): {"n_steps": 1024, "batch_size": 64, "n_epochs": 10,
                          "learning_rate": 3e-4, "gamma": 0.98, "gae_lambda": 0.95,
                          "policy_kwargs": {"net_arch": [64, 64], "log_std_init": -1.0}},
    # buffer: 100k transitions (~70 MB for PandaReach; a checkpoint pickles all of it).
    # The actor waits 3000 steps (20 PandaReach episodes) while the critic learns the value
    # of the primitive, then learns slowly, with noise e^-4 (1.8 % of the bound: random
    # residuals of 2 % kept 10/10 PandaReach episodes successful, 5 % none, the hand still
    # moving at the end). Measured on PandaReach (imitation 100 %), held-out success after
    # 64/128/192/256 episodes: plain SAC (300 uniform random steps, lr 3e-4, e^-1.5)
    # 42/0/0/0 %; burn-in, lr 1e-4, e^-2, residual cost: 100/100/76/4 %; lr 1e-4, e^-4:
    # 100/100/100/10 % (10 contexts); lr 3e-5, e^-4: 100/100/100/100 %.
    ("residual", "sac"): {"learning_starts": 0, "actor_burn_in": 3000, "batch_size": 256,
                          "gamma": 0.98, "learning_rate": 3e-5, "tau": 0.01,
                          "buffer_size": 100_000,
                          "policy_kwargs": {"net_arch": [128, 128], "log_std_init": -4.0}},
}


def require_sb3() -> Any:
    """Import stable-baselines3 (and torch) or fail with the install command."""
    try:
        import stable_baselines3
        import torch  # noqa: F401
    except ImportError as exc:  # pragma: no cover - exercised without the extra only
        raise ImportError(
            "RL refinement needs the 'rl' extra: pip install torch==2.13.0 (the CPU build) "
            "then pip install 'mp_gym[rl]'") from exc
    return stable_baselines3


@dataclass(frozen=True)
class RLConfig:
    """What a training run is: task, algorithm, mode and their options (saved with the model).

    Parameters
    ----------
    env_id : str
        Task id, e.g. ``"mp_gym/PandaReach-v0"``.
    algo : {"ppo", "sac"}
    mode : {"episodic", "residual"}
        ``episodic``: one action = θ of a whole episode, from the context; ``residual``: a
        bounded residual on the primitive's Cartesian set-points at every control step.
    primitive : str, optional
        Primitive of the episodic env (default: the task's own).
    context_mode : {"contextual", "oracle"}
        How θ = 0 is built (see :class:`~mp_gym.episodic.EpisodicMPEnv`): one shared
        imitation whose goal follows the context, or the oracle's imitation of each context's
        own demonstration.
    objective : {"success", "return"}
        Episodic: the reward of an episode (as for CMA-ES); residual: ``"success"`` adds the
        success-aligned terminal objective to the dense reward of the last step.
    residual_position, residual_rotation : float
        Residual bounds (m, rad) per control step and axis (residual mode).
    residual_cost : float
        Per-step penalty weight of the residual, ``-residual_cost · mean(r²)`` (residual
        mode, see :class:`~mp_gym._rl._residual.ResidualMPEnv`; 0.5: a full residual costs
        about a third of PandaReach's best per-step reward of 1.5).
    seed : int
        Seeds the algorithm (torch, action noise) and the training contexts.
    algo_kwargs : dict
        Overrides of :data:`DEFAULT_HYPERPARAMETERS`.
    env_kwargs : dict
        Options of the step-based task (JSON values), e.g. ``{"episode_duration": 2.0}``.
    """

    env_id: str
    algo: str = "ppo"
    mode: str = "episodic"
    primitive: str | None = None
    context_mode: str = "contextual"
    objective: str = "success"
    residual_position: float = 0.01
    residual_rotation: float = 0.05
    residual_cost: float = 0.5
    seed: int = 0
    algo_kwargs: dict[str, Any] = field(default_factory=dict)
    env_kwargs: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        from mp_gym._specs._run import check_mode
        from mp_gym.specs import task_spec

        task_spec(self.env_id)
        check_choice(self.algo, "algo", ALGOS)
        check_choice(self.mode, "mode", MODES)
        check_mode(self.context_mode, "context_mode")
        check_choice(self.objective, "objective", ("success", "return"))
        for name in ("residual_position", "residual_rotation"):
            value = check_positive(getattr(self, name), name)
            if not math.isfinite(value):
                raise ValueError(f"`{name}` must be finite; got {value}")
        cost = check_positive(self.residual_cost, "residual_cost", allow_zero=True)
        if not math.isfinite(cost):
            raise ValueError(f"`residual_cost` must be finite; got {cost}")
        check_int(self.seed, "seed", minimum=0)
        for name in ("algo_kwargs", "env_kwargs"):
            if not isinstance(getattr(self, name), dict):
                raise ValueError(f"`{name}` must be a dict; got {type(getattr(self, name))}")

    def run_spec(self, budget: int) -> Any:
        """The :class:`~mp_gym.specs.RunSpec` of a run of this config with ``budget`` steps."""
        from mp_gym.specs import RunSpec

        return RunSpec(self.env_id, method="rl", primitive=self.primitive,
                       mode=self.context_mode, objective=self.objective,
                       env_kwargs=self.env_kwargs, seed=self.seed, budget=budget,
                       algo=self.algo, rl_mode=self.mode,
                       residual_position=self.residual_position,
                       residual_rotation=self.residual_rotation,
                       residual_cost=self.residual_cost, algo_kwargs=self.algo_kwargs)

    @classmethod
    def from_run_spec(cls, spec: Any) -> RLConfig:
        """The config of an RL :class:`~mp_gym.specs.RunSpec` (``method="rl"``)."""
        if spec.method != "rl":
            raise ValueError(f"an RL run needs a run spec of method 'rl'; got {spec.method!r}")
        return cls(spec.env_id, algo=spec.algo, mode=spec.rl_mode, primitive=spec.primitive,
                   context_mode=spec.mode, objective=spec.objective,
                   residual_position=spec.residual_position,
                   residual_rotation=spec.residual_rotation,
                   residual_cost=spec.residual_cost, seed=spec.seed,
                   algo_kwargs=dict(spec.algo_kwargs), env_kwargs=dict(spec.env_kwargs))

    @property
    def run_id(self) -> str:
        """What a checkpoint must match to be resumed: the :attr:`RunSpec.run_id
        <mp_gym.specs.RunSpec.run_id>` of this config (canonical JSON; the budget may grow)."""
        return self.run_spec(budget=1).run_id

    def hyperparameters(self) -> dict[str, Any]:
        """Defaults of (mode, algo) with ``algo_kwargs`` applied (``policy_kwargs`` merged)."""
        params = {k: (dict(v) if isinstance(v, dict) else v)
                  for k, v in DEFAULT_HYPERPARAMETERS[(self.mode, self.algo)].items()}
        for key, value in self.algo_kwargs.items():
            if key == "policy_kwargs" and isinstance(value, dict):
                params["policy_kwargs"] = {**params.get("policy_kwargs", {}), **value}
            else:
                params[key] = value
        return params

    def to_json(self) -> dict[str, Any]:
        """A JSON-able dict (round trips through :meth:`from_json`)."""
        return dataclasses.asdict(self)

    @classmethod
    def from_json(cls, document: dict[str, Any]) -> RLConfig:
        """Inverse of :meth:`to_json`; ``ValueError``/``TypeError`` for a bad document."""
        names = {f.name for f in dataclasses.fields(cls)}
        unknown = set(document) - names
        if unknown:
            raise ValueError(f"unknown RL config keys {sorted(unknown)}")
        return cls(**document)


def make_env(config: RLConfig, *, render_mode: str | None = None,
             env_kwargs: dict[str, Any] | None = None) -> Any:
    """The Gymnasium env the agent of ``config`` acts in.

    Episodic: :class:`~mp_gym._rl._episodic_rl.EpisodicRLEnv` around the episodic MP env
    (``render_mode`` is not supported there: render the θ with the step-based env).
    Residual: :class:`~mp_gym._rl._residual.ResidualMPEnv`.
    """
    from mp_gym._episodic._factory import make_episodic

    env_kwargs = {**config.env_kwargs, **(env_kwargs or {})}
    if config.mode == "episodic":
        from mp_gym._rl._episodic_rl import EpisodicRLEnv

        episodic = make_episodic(config.env_id, config.primitive, mode=config.context_mode,
                                 objective=config.objective, env_kwargs=env_kwargs)
        return EpisodicRLEnv(episodic)
    from mp_gym._rl._residual import ResidualMPEnv
    from mp_gym.specs import task_spec

    return ResidualMPEnv(task_spec(config.env_id).name, config.primitive, mode=config.context_mode,
                         residual_position=config.residual_position,
                         residual_rotation=config.residual_rotation,
                         residual_cost=config.residual_cost,
                         objective=config.objective, env_kwargs=env_kwargs,
                         render_mode=render_mode)


def zero_mean_action(model: Any) -> None:
    """Zero the last layer of the policy mean: the initial deterministic action is exactly 0
    (θ = 0, the imitation; or no residual), whatever the network's random initialisation.

    The state-dependent log-std layer of SAC gets zero weights too, so the initial noise is
    ``exp(log_std_init)`` everywhere.
    """
    import torch

    policy = model.policy
    with torch.no_grad():
        if hasattr(policy, "action_net"):  # PPO (ActorCriticPolicy)
            policy.action_net.weight.zero_()
            policy.action_net.bias.zero_()
        else:  # SAC: Actor with mu (gSDE: Linear + Hardtanh) and log_std layers
            actor = policy.actor
            mu = actor.mu[0] if isinstance(actor.mu, torch.nn.Sequential) else actor.mu
            mu.weight.zero_()
            mu.bias.zero_()
            if isinstance(actor.log_std, torch.nn.Linear):
                actor.log_std.weight.zero_()
                actor.log_std.bias.fill_(float(getattr(actor, "log_std_init", 0.0)))


def build_model(config: RLConfig, vec_env: Any, *, verbose: int = 0) -> Any:
    """A new stable-baselines3 model of ``config`` on ``vec_env`` (mean action zeroed)."""
    sb3 = require_sb3()
    params = config.hyperparameters()
    if isinstance(params.get("train_freq"), list):  # (n, "episode") after a JSON round trip
        params["train_freq"] = tuple(params["train_freq"])
    if config.algo == "sac":
        from mp_gym._rl._algorithms import algorithm_class

        policy_kwargs = params.setdefault("policy_kwargs", {})
        if not params.get("use_sde", False):  # gSDE takes log_std_init itself
            log_std_init = policy_kwargs.pop("log_std_init", None)
        burn_in = check_int(params.pop("actor_burn_in", 0), "actor_burn_in", minimum=0)
        model = algorithm_class("sac")("MlpPolicy", vec_env, seed=config.seed,
                                       verbose=verbose, device="cpu", **params)
        model.actor_burn_in = burn_in
        if not params.get("use_sde", False) and log_std_init is not None:
            model.policy.actor.log_std_init = float(log_std_init)
    else:
        model = sb3.PPO("MlpPolicy", vec_env, seed=config.seed, verbose=verbose, device="cpu",
                        **params)
    zero_mean_action(model)
    if config.algo == "sac":  # the target networks start as copies of the critics
        model.critic_target.load_state_dict(model.critic.state_dict())
    return model


def policy_thetas(model: Any, env: Any, contexts: np.ndarray) -> np.ndarray:
    """Deterministic θ (n, theta_size) of an episodic model at ``contexts`` (n, context_size)."""
    obs = np.array([env.observe(c) for c in contexts])
    actions, _ = model.predict(obs, deterministic=True)
    return np.array([env.theta(a) for a in np.asarray(actions, dtype=float)])
