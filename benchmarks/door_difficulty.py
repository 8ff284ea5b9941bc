"""Can PandaDoorOpen be made hard for an open-loop policy? The demonstrator under stress.

Runs the scripted (open-loop) door demonstrator on held-out contexts (evaluation seeds
10000…) in two stressed settings that the env's options do not offer, by changing the
module's constants in this process only:

- ``physics``: the randomised ranges widened to hinge damping [0.05, 8] N·m·s/rad and dry
  friction [0, 1.5] N·m (16× and 5× the task's upper bounds);
- ``fast``: every phase of the demonstration at twice the speed (episode 2.2 s).

Reports the success rate and the final hinge angles (``docs/envs.md``, "Is the difficulty
right?"). ``python benchmarks/door_difficulty.py [--n 16]``; results in
``benchmarks/results/door_difficulty.json``.
"""

from __future__ import annotations

import argparse
import os

os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np
from _timing import write_results

import mp_gym.envs.panda_door_open as door
from mp_gym.envs._randomise import PhysicsRanges
from mp_gym.envs.protocol import EVAL_SEED_START


def _run(env: door.PandaDoorOpen, n: int) -> dict:
    infos = [door.run_demonstrator(env, EVAL_SEED_START + i) for i in range(n)]
    angles = [float(i["hinge_angle"]) for i in infos]
    return {"success": float(np.mean([bool(i["is_success"]) for i in infos])),
            "hinge_angle_min": min(angles), "hinge_angle_max": max(angles),
            "slip_position_max": max(float(i["slip_position"]) for i in infos)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--n", type=int, default=16, help="held-out contexts per setting")
    args = parser.parse_args()
    results = {}
    nominal = door.PandaDoorOpen.physics_ranges
    ranges = dict(nominal.ranges)
    ranges.update(hinge_damping=(0.05, 8.0, 0.2), hinge_friction=(0.0, 1.5, 0.1))
    door.PandaDoorOpen.physics_ranges = PhysicsRanges(ranges)
    results["physics"] = _run(door.PandaDoorOpen(), args.n)
    door.PandaDoorOpen.physics_ranges = nominal
    print("physics", results["physics"], flush=True)
    for key in door.PHASES:
        door.PHASES[key] *= 0.5
    door.CLOSE_TIME *= 0.5
    results["fast"] = _run(door.PandaDoorOpen(episode_duration=0.5 * door.MOVE_TIME + 0.5),
                           args.n)
    print("fast", results["fast"], flush=True)
    write_results("door_difficulty", {"n_contexts": args.n, "results": results})


if __name__ == "__main__":
    main()
