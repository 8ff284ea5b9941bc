"""stable-baselines3 algorithms as mp_gym trains them (importable without the ``rl`` extra)."""

from __future__ import annotations

from typing import Any

__all__ = ["algorithm_class"]

_CLASSES: dict[str, Any] = {}


def algorithm_class(algo: str) -> Any:
    """The class of ``algo``: stable-baselines3's PPO, or SAC with a critic burn-in.

    SAC here freezes the actor for ``actor_burn_in`` environment steps after
    ``learning_starts`` (its learning rate is 0, the critic and the entropy coefficient
    learn): when the initial policy is already good, as a residual on an imitated primitive
    is, an untrained critic would otherwise pull the actor away from it (the critic burn-in
    of Silver et al., "Residual Policy Learning", 2018). With ``actor_burn_in = 0`` it is
    plain SAC.
    """
    from mp_gym._rl._setup import require_sb3

    sb3 = require_sb3()
    if algo == "ppo":
        return sb3.PPO
    if "sac" not in _CLASSES:

        class BurnInSAC(sb3.SAC):
            """SAC whose actor waits ``actor_burn_in`` steps after ``learning_starts``."""

            actor_burn_in: int = 0

            def _update_learning_rate(self, optimizers: Any) -> None:
                super()._update_learning_rate(optimizers)
                if self.num_timesteps < self.learning_starts + self.actor_burn_in:
                    for group in self.actor.optimizer.param_groups:
                        group["lr"] = 0.0  # Adam then leaves the actor's weights as they are

        BurnInSAC.__module__ = __name__
        BurnInSAC.__qualname__ = "BurnInSAC"
        _CLASSES["sac"] = BurnInSAC
    return _CLASSES["sac"]
