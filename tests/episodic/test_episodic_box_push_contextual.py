"""Contextual PandaBoxPush: the nearest of 30 training references in the box start's frame,
up to the square box's symmetries, moved rigidly onto the context's box start."""

from __future__ import annotations

import numpy as np
import pytest

from mp_gym import make_episodic
from mp_gym._specs._box_push_references import (
    box_frame_target,
    move_path,
    nearest_image,
    select_references,
)
from mp_gym._specs.panda_box_push import REFERENCE_SEEDS, select_reference_seeds
from mp_gym.envs.panda_box_push import BOX_START
from mp_gym.envs.protocol import EVAL_SEED_START

SCALES = (0.05, 0.1)


def _mirror(context: np.ndarray) -> np.ndarray:
    """The context mirrored about the x axis through the nominal box start."""
    x, y, yaw, dx, dy, dyaw = context
    return np.array([x, -y, (-yaw) % (2 * np.pi), dx, -dy, -dyaw])


def test_box_frame_target_is_invariant_under_rigid_motions_and_quarter_turns() -> None:
    rng = np.random.default_rng(0)
    context = np.array([0.35, 0.4, 0.7, 0.02, -0.01, 0.2])
    local = box_frame_target(context, BOX_START)[0]
    # NumPy oracle: the target in the frame of the box start (rotated by its yaw)
    start = BOX_START + context[3:5]
    c, s = np.cos(0.2), np.sin(0.2)
    np.testing.assert_allclose(local[:2], np.array([[c, s], [-s, c]]) @ (context[:2] - start),
                               atol=1e-12)
    np.testing.assert_allclose(local[2], 0.5, atol=1e-12)  # 0.7 - 0.2, within ±45°
    for _ in range(5):  # move box and target together: same box-frame target
        a, shift = rng.uniform(-np.pi, np.pi), rng.uniform(-0.03, 0.03, 2)
        R = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
        moved = context.copy()
        moved[3:5] = context[3:5] + shift
        moved[:2] = BOX_START + moved[3:5] + R @ (context[:2] - start)
        moved[2], moved[5] = context[2] + a, context[5] + a
        np.testing.assert_allclose(box_frame_target(moved, BOX_START)[0], local, atol=1e-12)
    turned = context.copy()
    turned[5] += np.pi / 2  # the square box turned by a quarter turn: the frame turns
    uv = box_frame_target(turned, BOX_START)[0]
    np.testing.assert_allclose(uv[:2], [local[1], -local[0]], atol=1e-12)
    np.testing.assert_allclose(uv[2], local[2], atol=1e-12)  # modulo a quarter turn


def test_nearest_image_finds_a_mirrored_reference_and_moves_its_path_exactly() -> None:
    references = np.array([[0.40, 0.38, 0.5, 0.01, 0.02, 0.1],
                           [0.55, -0.40, 2.0, -0.02, 0.0, -0.3]])
    context = _mirror(references[0])
    match = nearest_image(context, references, BOX_START, SCALES)
    assert (match.index, match.quarter_turns, match.mirror) == (0, 0, True)
    assert match.distance < 1e-9
    path = np.array([[0.45, 0.1], [0.5, 0.2], references[0, :2]])
    moved = move_path(path, references[0], context, match, BOX_START)
    np.testing.assert_allclose(moved, path * [1.0, -1.0], atol=1e-12)  # the mirror image


def test_select_references_spreads_out_and_honours_accept() -> None:
    rng = np.random.default_rng(1)
    candidates = np.column_stack([rng.uniform(0.3, 0.6, 200), rng.uniform(0.3, 0.45, 200),
                                  rng.uniform(0, 2 * np.pi, 200), np.zeros((200, 3))])
    rows = select_references(candidates, 5, BOX_START, SCALES)
    assert rows[0] == 0 and len(set(rows.tolist())) == 5
    refused = {int(rows[1])}
    again = select_references(candidates, 5, BOX_START, SCALES,
                              accept=lambda r: r not in refused)
    assert rows[1] not in again
    with pytest.raises(ValueError, match="accepted"):
        select_references(candidates[:3], 2, BOX_START, SCALES, accept=lambda r: r == 0)


def test_references_are_training_contexts() -> None:
    assert len(REFERENCE_SEEDS) == 30
    assert all(0 <= s < EVAL_SEED_START for s in REFERENCE_SEEDS)


@pytest.mark.slow
def test_reference_seeds_are_the_selection() -> None:
    # the greedy selection is prefix-consistent: its first 5 choices (about 8 demonstrator
    # runs; all 30 take about 50) are the first 5 seeds of the constant
    assert select_reference_seeds(n=5) == REFERENCE_SEEDS[:5]


def test_contextual_push_is_the_reference_moved_onto_the_box_start() -> None:
    env = make_episodic("mp_gym/PandaBoxPush-v0", mode="contextual", learn=("goal",))
    adapter, task = env.unwrapped.adapter, env.unwrapped.env
    reference = adapter.reference_contexts(task)[3]
    context = _mirror(reference)
    assert np.array_equal(adapter.contextual_reference(task, context), reference)
    T_ref, Y_ref = adapter.contextual_demonstration(task, reference)
    T, Y = adapter.contextual_demonstration(task, context)
    np.testing.assert_array_equal(T, T_ref)
    np.testing.assert_allclose(Y[0], Y_ref[0], atol=1e-12)  # from the start pose
    after = T >= 0.45  # after the approach blend (BoxPushDemonstrator.APPROACH)
    np.testing.assert_allclose(Y[after, :2], Y_ref[after, :2] * [1.0, -1.0], atol=1e-9)
    np.testing.assert_array_equal(Y[:, 2], Y_ref[:, 2])
    _, info = env.unwrapped.run_episode(np.zeros(env.unwrapped.theta_size), context)
    assert np.isfinite(info["position_error"]) and np.isfinite(info["angle_error"])
    env.close()
