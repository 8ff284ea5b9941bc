"""Refine PandaReach's imitated primitive with episodic PPO (one contextual policy context -> θ).

Episodic RL: one PPO step is one whole episode. The policy maps the context (scaled to
[-1, 1]) to the primitive's parameters θ (weights, goal offset, duration scale) in units of
the task's CMA-ES search scales; its last layer starts at zero, so the initial deterministic
policy is θ = 0, the imitation. ``mp_gym.rl.train_rl`` trains it with held-out evaluation on
the contexts of seeds 10000.. (those CMA-ES is evaluated on). The script prints the held-out
success rate before and after training, writes ``results.json``, ``learning_curve.png`` and
``model.zip`` (+ ``model.json``) into ``--output-dir``, then loads the saved model with
``mp_gym.rl.load_rl_model`` and queries θ for a new context, and runs that θ.

``--deadline`` shortens the episode to 2 s, a deadline the demonstrated speed misses (the
imitation succeeds 0 %): there the policy has to learn a faster duration scale.

Needs the ``rl`` extra (stable-baselines3 and the CPU build of torch)::

    pip install torch==2.13.0 && pip install -e ".[rl]"

    python examples/train_episodic_ppo.py --output-dir /tmp/ppo             # 2000 episodes
    python examples/train_episodic_ppo.py --deadline --output-dir /tmp/ppo  # the 2 s deadline
    python examples/train_episodic_ppo.py --quick --output-dir /tmp/ppo     # 64 episodes

``train_rl`` sets ``torch.set_num_threads(1)`` (small networks run far slower with more).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from mp_gym.pipeline import evaluate, held_out_contexts
from mp_gym.rl import load_rl_model, make_env, train_rl

ENV_ID = "mp_gym/PandaReach-v0"


def run(quick: bool = False, output_dir: Path = Path("."), deadline: bool = False,
        seed: int = 0) -> dict:
    """Train, save and reload the policy; return the success rates and the model path."""
    budget, n_eval = (64, 5) if quick else (2000, 50)
    env_kwargs = {"episode_duration": 2.0} if deadline else {}
    algo_kwargs = {"n_steps": 32, "batch_size": 16} if quick else {}
    output_dir.mkdir(parents=True, exist_ok=True)
    result = train_rl(ENV_ID, algo="ppo", mode="episodic", budget=budget, seed=seed,
                      eval_every=32 if quick else 200, n_eval_contexts=n_eval,
                      env_kwargs=env_kwargs, algo_kwargs=algo_kwargs, output_dir=output_dir,
                      overwrite=True)  # the example owns its output folder
    print(f"episodic PPO, {n_eval} held-out contexts: {result.summary(rows=True)}")
    print("wrote " + ", ".join(str(path) for path in result.files))

    # Reload the saved model and query θ for a context it was neither trained nor evaluated on.
    model, config = load_rl_model(result.model_path)
    env = make_env(config)  # the EpisodicRLEnv: context -> observation, action -> θ
    contexts, _ = held_out_contexts(ENV_ID, 1, first_seed=20_000, env_kwargs=env_kwargs)
    action, _ = model.predict(env.observe(contexts[0]), deterministic=True)
    theta = env.theta(action)
    names = env.unwrapped.theta_names
    env.close()
    scale = np.exp(theta[names.index("log_duration_scale")])
    goal = theta[[i for i, name in enumerate(names) if name.startswith("goal")]]
    print(f"new context {np.round(contexts[0], 3)}: θ of {len(theta)} entries, "
          f"|θ| = {np.linalg.norm(theta):.4f}, goal offset {np.round(goal, 4)}, "
          f"duration scale {scale:.3f}")
    report = evaluate(ENV_ID, theta, mode="contextual", contexts=contexts,
                      env_kwargs=env_kwargs)
    print(f"that θ at that context: success {bool(report.successes[0])}")
    return {"imitation_success": result.history[0]["success_rate"],
            "success": result.success_rate,
            "episodes": result.episodes, "model": result.model_path, "theta": theta}


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="tiny budget (CI smoke run)")
    parser.add_argument("--deadline", action="store_true",
                        help="2 s episodes: the imitation misses the deadline")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--output-dir", type=Path, default=Path("."))
    args = parser.parse_args()
    run(quick=args.quick, output_dir=args.output_dir, deadline=args.deadline, seed=args.seed)
