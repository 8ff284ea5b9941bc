"""Why the open-loop PandaBoxPush imitation fails: execution sensitivity vs generalisation.

On held-out contexts (evaluation seeds 10000…, randomised physics) this runs, per context:
the closed-loop demonstrator; the open-loop replay of its own commanded TCP targets (no
primitive) and ``--noise`` replays with 1 µm Gaussian noise on those targets; the oracle
(the CartesianDMP imitating that demonstration); and the contextual imitation (θ = 0).

    python benchmarks/box_push_diagnosis.py --n 20 --noise 3

Prints one line per context and the success rate and median final errors per row
(the table "Why the open-loop imitation fails" in docs/envs.md).
"""

from __future__ import annotations

import argparse

import numpy as np

import mp_gym  # noqa: F401  (registers the ids)
from mp_gym.envs.panda_box_push import BoxPushDemonstrator, PandaBoxPush
from mp_gym.envs.protocol import context_seed
from mp_gym.episodic import make_episodic
from mp_gym.pipeline import held_out_contexts

ID = "mp_gym/PandaBoxPush-v0"


def _outcome(info: dict) -> tuple[bool, float, float]:
    return bool(info["is_success"]), float(info["position_error"]), float(info["angle_error"])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--n", type=int, default=20)
    parser.add_argument("--noise", type=int, default=3, help="noisy replays per context")
    args = parser.parse_args()
    contexts, _ = held_out_contexts(ID, args.n)
    env = PandaBoxPush()
    episodic = {m: make_episodic(ID, mode=m).unwrapped for m in ("oracle", "contextual")}
    rng = np.random.default_rng(0)
    rows: dict[str, list] = {k: [] for k in ("demonstrator", "replay", "replay + 1 µm noise",
                                             "oracle", "contextual")}
    for i, c in enumerate(contexts):
        env.reset(seed=context_seed(c), options={"context": c})
        demo = BoxPushDemonstrator(env)
        demo.reset()
        targets = []
        for _ in range(env.episode_steps):
            _, _, _, _, info = env.step(demo.act())
            targets.append(np.concatenate(env.target_pose(0)))
        rows["demonstrator"].append(_outcome(info))
        targets = np.array(targets)
        for k in range(args.noise + 1):
            poses = targets.copy()
            if k:
                poses[:, :3] += 1e-6 * rng.standard_normal((len(poses), 3))
            env.reset(seed=context_seed(c), options={"context": c})
            outcome = _outcome(env.run_targets(poses.reshape(-1, 1, 7), -1.0).info)
            rows["replay + 1 µm noise" if k else "replay"].append(outcome)
        for mode, e in episodic.items():
            rows[mode].append(_outcome(e.run_episode(np.zeros(e.theta_size), c)[1]))
        print(i, {k: v[-1] for k, v in rows.items()}, flush=True)
    for name, values in rows.items():
        v = np.array(values, dtype=float)
        print(f"{name:22s} success {int(v[:, 0].sum())}/{len(v)}  median position "
              f"{np.median(v[:, 1]):.3f} m  median yaw {np.median(v[:, 2]):.3f} rad")


if __name__ == "__main__":
    main()
