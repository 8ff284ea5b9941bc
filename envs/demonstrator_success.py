"""Success rate of each task's scripted demonstrator over seeded contexts.

``python -m mp_gym.envs.demonstrator_success`` runs every entry of :data:`DEMONSTRATORS` on
``reset(seed=s)`` for s = 0 … n−1 (``--n``, default 100) and prints the rate; each task's
docstring states the measured figure. ``--only ID`` limits the run.

Adding a task is one entry: ``"env id": "module:function"`` where ``function(env, seed)``
resets the env with ``seed``, runs the demonstration and returns the last step's ``info``.
"""

from __future__ import annotations

import argparse
import importlib
import os
import time

os.environ.setdefault("MUJOCO_GL", "egl")

__all__ = ["DEMONSTRATORS", "main", "success_rate"]

DEMONSTRATORS: dict[str, str] = {
    "mp_gym/PandaReach-v0": "mp_gym.envs.panda_reach:run_demonstrator",
    "mp_gym/PandaBoxPush-v0": "mp_gym.envs.panda_box_push:run_demonstrator",
    "mp_gym/DualPandaPanelRotate-v0": "mp_gym.envs.dual_panda_panel_rotate:run_demonstrator",
    "mp_gym/PandaPickPlace-v0": "mp_gym.envs.panda_pick_place:run_demonstrator",
    "mp_gym/PandaDoorOpen-v0": "mp_gym.envs.panda_door_open:run_demonstrator",
}
"""Env id -> ``"module:function(env, seed) -> info"``."""


def success_rate(env_id: str, n: int = 100) -> float:
    """Fraction of the seeds 0 … n−1 on which the demonstrator of ``env_id`` succeeds."""
    import gymnasium as gym

    import mp_gym  # noqa: F401  (registers the ids)

    module, name = DEMONSTRATORS[env_id].split(":")
    run = getattr(importlib.import_module(module), name)
    env = gym.make(env_id).unwrapped
    wins = sum(bool(run(env, seed)["is_success"]) for seed in range(n))
    env.close()
    return wins / n


def main(argv: list[str] | None = None) -> int:
    """Command-line entry point; returns the exit code."""
    parser = argparse.ArgumentParser(
        prog="python -m mp_gym.envs.demonstrator_success", description=__doc__
    )
    parser.add_argument("--n", type=int, default=100, help="number of seeded contexts")
    parser.add_argument("--only", nargs="*", default=None, help="env ids (default all)")
    args = parser.parse_args(argv)
    if args.n < 1:
        parser.error("--n must be >= 1")
    for env_id in args.only or list(DEMONSTRATORS):
        if env_id not in DEMONSTRATORS:
            parser.error(f"no demonstrator for {env_id!r}; known: {list(DEMONSTRATORS)}")
        start = time.perf_counter()
        rate = success_rate(env_id, args.n)
        print(
            f"{env_id}: {round(rate * args.n)}/{args.n} successful ({100 * rate:.0f} %), "
            f"{time.perf_counter() - start:.1f} s"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
