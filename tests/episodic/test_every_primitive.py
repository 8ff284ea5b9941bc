"""ProMP and ProDMP (and their dual variants) on every task: θ = 0 succeeds on training
contexts where the task's natural primitive does, from the same demonstrations."""

from __future__ import annotations

import numpy as np
import pytest

from mp_gym.episodic import make_episodic
from mp_gym.specs import TASKS

# (task, primitive, training seeds): measured at θ = 0 in contextual mode, seeds 0..9 (6/6 on
# seeds 0..5 for pick-and-place and the door, docs/episodic.md). The panel under its per-physics-
# step wrench limits (40 N, 2.5 N·m): DualCartesianDMP 5/10, DualProDMP 5/10 (1, 5, 6, 8, 9),
# DualProDMP-Replan 3/10 (6, 8, 9), DualProMP 0/10 (its hands, held at the context's relative
# grasp without the coupling's spring correction, twist the panel past 2.5 N·m); PandaReach under its 1 m/s speed limit:
# CartesianDMP, ProDMP and ProDMP-Replan 6/10 (the same seeds: 2, 4, 5, 6, 7, 9; the far goals
# overspeed), ProMP 10/10
CASES = [
    ("PandaReach", "ProMP", (0, 1)),
    ("PandaReach", "ProDMP", (2, 4)),
    ("PandaReach", "ProDMP-Replan", (2,)),
    pytest.param("DualPandaPanelRotate", "DualProMP", (0,), marks=pytest.mark.xfail(
        strict=True, reason="measured 0/10: the uncoupled dual ProMP exceeds the torque limit")),
    ("DualPandaPanelRotate", "DualProDMP", (1,)),
    pytest.param("DualPandaPanelRotate", "DualProDMP-Replan", (6,), marks=pytest.mark.slow),
    pytest.param("PandaPickPlace", "ProMP", (0,), marks=pytest.mark.slow),
    ("PandaPickPlace", "ProDMP", (1,)),
    pytest.param("PandaDoorOpen", "ProMP", (0,), marks=pytest.mark.slow),
    ("PandaDoorOpen", "ProDMP", (1,)),
]


def test_every_task_has_a_promp_and_a_prodmp() -> None:
    for spec in TASKS.values():
        dual = spec.name.startswith("Dual")
        assert {"DualProMP", "DualProDMP"} <= set(spec.primitives) if dual else \
            {"ProMP", "ProDMP"} <= set(spec.primitives)


@pytest.mark.parametrize(("task", "primitive", "seeds"), CASES)
def test_theta_zero_succeeds_on_training_contexts(task: str, primitive: str,
                                                  seeds: tuple[int, ...]) -> None:
    env = make_episodic(task, primitive)
    for seed in seeds:
        context = env.reset(seed=seed)[0]
        _, info = env.run_episode(np.zeros(env.theta_size), context)
        assert info["is_success"], (seed, {k: info[k] for k in env.success_tolerances})
    env.close()


@pytest.mark.slow
def test_box_push_imitations_match_the_cartesian_dmp() -> None:
    # the open-loop imitation of the feedback push is fragile for every primitive (measured
    # in oracle mode on training seeds 0..5: 3/6 for CartesianDMP, ProMP and ProDMP, the same
    # contexts; the demonstrator 28/30): the new primitives fit the same demonstrations
    # (PoseProDMP within 9.4 mm, PoseProMP 10.3 mm of the reference push)
    results = {}
    for primitive in ("CartesianDMP", "ProMP", "ProDMP"):
        env = make_episodic("PandaBoxPush", primitive, mode="oracle")
        results[primitive] = []
        for seed in range(6):
            context = env.reset(seed=seed)[0]
            results[primitive].append(env.run_episode(np.zeros(env.theta_size),
                                                      context)[1]["is_success"])
        env.close()
    assert results["ProMP"] == results["CartesianDMP"] == results["ProDMP"]
    assert 0 < sum(results["ProDMP"]) < 6
