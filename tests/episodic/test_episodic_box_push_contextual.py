"""Contextual PandaBoxPush: the nearest reference demonstration in the target's frame."""

from __future__ import annotations

import numpy as np

from mp_gym import make_episodic


def test_reference_is_the_nearest_on_the_target_side() -> None:
    env = make_episodic("mp_gym/PandaBoxPush-v0", mode="contextual", learn=("goal",))
    reference = env.adapter.contextual_reference(env.env, np.array([0.58, -0.40, 6.1, 0.02, 0.0, 0.3]))
    np.testing.assert_allclose(reference, [0.53, -0.36, 0.0, 0.0, 0.0, 0.0], atol=1e-12)  # 6.1 rad wraps to 0
    env.close()


def test_shifted_reference_pushes_the_box_to_new_targets() -> None:
    # θ = 0 at targets 3–8 cm and up to 0.25 rad from their reference: the shifted path drags
    # the box there (measured: 30/30 held-out contexts; a DMP goal shift of 3 cm misses the box)
    env = make_episodic("mp_gym/PandaBoxPush-v0", mode="contextual", learn=("goal",))
    zero = np.zeros(env.theta_size)
    # with box start offsets of up to 4 cm and 25° (the reference's path is moved rigidly
    # with the box start until the box moves)
    for context in ([0.32, 0.42, 0.75, 0.03, -0.02, 0.4], [0.58, -0.30, 3.3, -0.02, 0.03, -0.3]):
        context = np.array(context)
        reference = env.adapter.contextual_reference(env.env, context)
        assert 0.03 < np.linalg.norm(context[:2] - reference[:2]) < 0.09
        _, info = env.run_episode(zero, context)
        assert info["is_success"], info
    env.close()
