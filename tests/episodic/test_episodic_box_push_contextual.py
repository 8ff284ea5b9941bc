"""Contextual PandaBoxPush: the nearest reference demonstration in the target's frame."""

from __future__ import annotations

import numpy as np

from mp_gym import make_episodic


def test_reference_is_the_nearest_on_the_target_side() -> None:
    env = make_episodic("mp_gym/PandaBoxPush-v0", mode="contextual", learn=("goal",))
    context = np.array([0.58, -0.40, 6.1, 0.02, 0.0, 0.3])
    reference = env.adapter.contextual_reference(env.env, context)
    # 6.1 rad wraps to 0; the reference's box start has no offset
    np.testing.assert_allclose(reference, [0.53, -0.36, 0.0, 0.0, 0.0, 0.0], atol=1e-12)
    env.close()


def test_reference_is_moved_rigidly_with_the_box_start_and_shifted_to_the_target() -> None:
    # θ = 0 of the contextual push: the reference demonstration, rotated and shifted with the
    # box start until the box moves, then shifted by the target offset (the open-loop push
    # is sensitive: measured held-out success in benchmarks/results/bench_success.json)
    env = make_episodic("mp_gym/PandaBoxPush-v0", mode="contextual", learn=("goal",))
    from mp_gym.envs.panda_box_push import BOX_START

    context = np.array([0.32, 0.42, 0.75, 0.03, -0.02, 0.4])
    reference = env.adapter.contextual_reference(env.env, context)
    T_ref, Y_ref = env.adapter.contextual_demonstration(env.env, reference)
    T, Y = env.adapter.contextual_demonstration(env.env, context)
    np.testing.assert_array_equal(T, T_ref)
    c, s = np.cos(0.4), np.sin(0.4)
    rotated = BOX_START + context[3:5] + np.array([[c, -s], [s, c]]) @ (Y_ref[0, :2] - BOX_START)
    np.testing.assert_allclose(Y[0, :2], rotated, atol=1e-12)  # before the box moves
    np.testing.assert_allclose(Y[-1, :2] - Y_ref[-1, :2], context[:2] - reference[:2],
                               atol=1e-9)  # after the box arrived (progress 1)
    np.testing.assert_array_equal(Y[:, 2:], Y_ref[:, 2:])
    _, info = env.run_episode(np.zeros(env.theta_size), context)
    assert np.isfinite(info["position_error"]) and np.isfinite(info["angle_error"])
    env.close()
