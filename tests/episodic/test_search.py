"""The success-aligned objective and the task search scales of the episodic envs."""

from __future__ import annotations

import numpy as np
import pytest

from mp_gym import make_episodic
from mp_gym._episodic._search import (
    DEFAULT_SEARCH_SCALES,
    SUCCESS_BONUS,
    search_stdevs,
    success_objective,
)
from mp_gym.specs import TASKS

TOL = {"position_error": 0.01, "angle_error": 0.1}


@pytest.mark.parametrize(("info", "expected"), [
    ({"is_success": True, "position_error": 0.005, "angle_error": 0.05}, SUCCESS_BONUS - 1.0),
    ({"is_success": False, "position_error": 0.02, "angle_error": 0.0}, -2.0),
    ({"is_success": False, "position_error": 5.0, "angle_error": 0.0}, -10.0),  # capped
    ({"is_success": False, "error": "diverged"}, -20.0),  # missing metrics count as the cap
    ({"is_success": False, "position_error": float("nan"), "angle_error": 0.0}, -10.0),
])
def test_success_objective_values(info: dict, expected: float) -> None:
    assert success_objective(info, TOL) == pytest.approx(expected, abs=1e-12)


def test_any_success_scores_above_any_failure() -> None:
    rng = np.random.default_rng(0)
    for _ in range(200):
        e = rng.uniform(0, 1, size=2) * np.array([0.01, 0.1])  # within tolerance: success
        good = success_objective({"is_success": True, "position_error": e[0],
                                  "angle_error": e[1]}, TOL)
        bad = success_objective({"is_success": False, "position_error": e[0],
                                 "angle_error": e[1]}, TOL)
        assert good > 0.0 >= bad


@pytest.mark.parametrize("task", sorted(TASKS))
def test_every_task_states_tolerances_of_reported_metrics(task: str) -> None:
    env = make_episodic(task)
    tolerances = env.success_tolerances
    assert tolerances and all(v > 0 for v in tolerances.values())
    _, info = env.run_episode(np.zeros(env.theta_size), env.context)
    assert set(tolerances) <= set(info)  # the tolerated metrics are reported
    assert set(TASKS[task].search_scales) <= set(DEFAULT_SEARCH_SCALES)
    env.close()


def test_search_stdevs_follow_the_layout_and_stay_inside_the_bounds() -> None:
    env = make_episodic("mp_gym/PandaReach-v0", mode="oracle", goal_bound=0.001)
    stdevs = env.search_stdevs
    names = env.theta_names
    scales = {**DEFAULT_SEARCH_SCALES, **env.task_spec.search_scales}
    assert stdevs.shape == (env.theta_size,)
    weights = [i for i, n in enumerate(names) if n.startswith("weights")]
    _, space, _ = env.imitations.entry(env.adapter.reference_context(env.env))
    cap = env._weight_stdev_cap(space, env.adapter.reference_context(env.env))
    assert 0 < cap < scales["weights"]  # the trajectory-effect cap binds (measured 0.009)
    np.testing.assert_array_equal(stdevs[weights], cap)
    goal = [i for i, n in enumerate(names) if n.startswith("goal")]
    np.testing.assert_array_equal(stdevs[goal[:3]], 0.001)  # capped at the 1 mm half-width
    np.testing.assert_array_equal(stdevs[goal[3:]], 0.001)
    assert stdevs[-1] == scales["duration"]
    wide = search_stdevs(make_episodic("mp_gym/PandaReach-v0", mode="oracle", learn=("goal",))
                         .imitated_primitive(env.context).parameter_space(("goal",)), scales)
    np.testing.assert_array_equal(wide, [scales["goal_position"]] * 3
                                  + [scales["goal_rotation"]] * 3)
    env.close()


def test_success_objective_of_the_episodic_env() -> None:
    plain = make_episodic("mp_gym/PandaReach-v0", mode="oracle", learn=("goal",))
    aligned = make_episodic("mp_gym/PandaReach-v0", mode="oracle", learn=("goal",),
                            objective="success")
    context, _ = plain.reset(seed=3)
    for theta in (np.zeros(6), np.array([0.03, 0, 0, 0, 0, 0])):
        ret, info = plain.run_episode(theta, context)
        objective, aligned_info = aligned.run_episode(theta, context)
        assert aligned_info["episode_return"] == ret  # same episode, the task return kept
        assert objective == success_objective(aligned_info,
                                              aligned.success_tolerances)
        assert (objective > 0) == bool(info["is_success"])
    with pytest.raises(ValueError, match="objective"):
        make_episodic("mp_gym/PandaReach-v0", objective="fast")
    plain.close()
    aligned.close()


def test_weight_cap_keeps_a_random_draw_within_the_goal_scale() -> None:
    # one seeded draw of all weights at the capped std moves the TCP by about the goal's
    # search scale (the response is linear in the weights for the position; 10 % margin for
    # the orientation part and the draw)
    env = make_episodic("mp_gym/PandaReach-v0", mode="oracle", learn=("weights",))
    scales = {**DEFAULT_SEARCH_SCALES, **env.task_spec.search_scales}
    context = env.adapter.reference_context(env.env)
    stdevs = env.search_stdevs
    base = env.pose_trajectory(np.zeros(env.theta_size), context)
    draw = stdevs * np.random.default_rng(0).standard_normal(env.theta_size)
    moved = env.pose_trajectory(draw, context)
    shift = np.linalg.norm(moved[..., :3] - base[..., :3], axis=-1).max()
    assert shift <= 1.1 * scales["goal_position"]
    env.close()
