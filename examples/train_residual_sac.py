"""Refine PandaReach's imitated primitive with residual SAC (a step-based correction).

Residual RL: the imitated primitive runs as the base policy, giving one Cartesian set-point
per control step (50 Hz, 150 steps per episode), and the SAC agent adds a bounded residual to
it at every step (``--residual-position`` metres per axis, 0.05 rad in rotation). The policy's
mean layer starts at zero, so the initial deterministic policy reproduces the imitation
exactly. ``mp_gym.rl.train_rl`` trains it with held-out evaluation on the contexts of seeds
10000.. (those CMA-ES is evaluated on). The script prints the held-out success rate before
and after training, writes ``results.json``, ``learning_curve.png`` and ``model.zip``
(+ ``model.json``) into ``--output-dir``, then loads the saved model with
``mp_gym.rl.load_rl_model`` and runs it closed loop on a new context.

``--deadline`` shortens the episode to 2 s (100 steps), a deadline the demonstrated speed
misses (the imitation succeeds 0 %); a residual on the set-points can only pull the arm ahead
of the primitive, so a larger ``--residual-position`` (e.g. 0.03) may be needed there
(benchmarks/bench_rl.py: within 256 episodes neither bound fixed the deadline, which CMA-ES
and episodic PPO do by shortening the duration; see benchmarks/results/rl_comparison.md).

With the default hyper-parameters (``mp_gym.rl.DEFAULT_HYPERPARAMETERS``) SAC updates its
critic from the first step and its actor after a burn-in of 3000 steps (20 episodes), about
7-10 ms per step on one core: 300 episodes take 5-8 minutes. Its exploration noise moves the
set-points every step, so noisy training episodes end with the hand still moving (PandaReach's
success needs < 5 cm/s) and rarely succeed even where the deterministic policy does.

Needs the ``rl`` extra (stable-baselines3 and the CPU build of torch)::

    pip install torch==2.13.0 && pip install -e ".[rl]"

    python examples/train_residual_sac.py --output-dir /tmp/sac             # 300 episodes
    python examples/train_residual_sac.py --deadline --residual-position 0.03 --output-dir /tmp/sac
    python examples/train_residual_sac.py --quick --output-dir /tmp/sac     # 4 episodes

``train_rl`` sets ``torch.set_num_threads(1)`` (small networks run far slower with more).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from mp_gym.pipeline import held_out_contexts
from mp_gym.rl import load_rl_model, make_env, train_rl

ENV_ID = "mp_gym/PandaReach-v0"
CONTROL_HZ = 50


def run(quick: bool = False, output_dir: Path = Path("."), deadline: bool = False,
        residual_position: float = 0.01, seed: int = 0) -> dict:
    """Train, save and reload the residual policy; return the success rates and model path."""
    duration = 2.0 if deadline else 3.0
    env_kwargs = {"episode_duration": duration} if deadline else {}
    steps = round(duration * CONTROL_HZ)
    episodes, n_eval, every = (4, 3, 2) if quick else (300, 20, 30)
    output_dir.mkdir(parents=True, exist_ok=True)
    result = train_rl(ENV_ID, algo="sac", mode="residual", budget=episodes * steps, seed=seed,
                      residual_position=residual_position, eval_every=every * steps,
                      n_eval_contexts=n_eval, env_kwargs=env_kwargs, output_dir=output_dir,
                      overwrite=True)  # the example owns its output folder
    print(f"residual SAC, {n_eval} held-out contexts: {result.summary(rows=True)}")
    print("wrote " + ", ".join(str(path) for path in result.files))

    # Reload the saved model and run it closed loop on a context it has never seen.
    model, config = load_rl_model(result.model_path)
    env = make_env(config)  # the ResidualMPEnv: primitive + residual per control step
    contexts, _ = held_out_contexts(ENV_ID, 1, first_seed=20_000, env_kwargs=env_kwargs)
    obs, _ = env.reset(options={"context": contexts[0]})
    done, info, largest = False, {}, 0.0
    while not done:
        action, _ = model.predict(obs, deterministic=True)
        largest = max(largest, float(np.abs(action).max()))
        obs, _, terminated, truncated, info = env.step(action)
        done = terminated or truncated
    env.close()
    print(f"new context {np.round(contexts[0], 3)}: success {bool(info.get('is_success'))}, "
          f"largest residual action {largest:.3f} of the bound 1")
    return {"imitation_success": result.history[0]["success_rate"],
            "success": result.success_rate,
            "episodes": result.episodes, "model": result.model_path}


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="tiny budget (CI smoke run)")
    parser.add_argument("--deadline", action="store_true",
                        help="2 s episodes: the imitation misses the deadline")
    parser.add_argument("--residual-position", type=float, default=0.01,
                        help="residual bound per control step and axis (m)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--output-dir", type=Path, default=Path("."))
    args = parser.parse_args()
    run(quick=args.quick, output_dir=args.output_dir, deadline=args.deadline,
        residual_position=args.residual_position, seed=args.seed)
