"""The held-out protocol: demonstrations on training seeds, evaluation seeds disjoint."""

import numpy as np
import pytest

from mp_gym.assets import asset_path
from mp_gym.envs.protocol import (
    CONTEXT_SEED_START,
    EVAL_SEED_START,
    TRAIN_SEEDS,
    context_seed,
    error_margin,
    eval_seeds,
    train_seeds,
)

SETS = ("panda_reach", "panda_box_push", "dual_panda_panel_rotate")


@pytest.mark.parametrize("name", SETS)
def test_demonstrations_use_training_seeds_only(name):
    with np.load(asset_path("demos", f"{name}.npz")) as demos:
        seeds = demos["seeds"]
        contexts = demos["contexts"]
    assert seeds.size == contexts.shape[0] and np.unique(seeds).size == seeds.size
    assert np.all((seeds >= TRAIN_SEEDS.start) & (seeds < TRAIN_SEEDS.stop))
    assert not set(seeds.tolist()) & set(eval_seeds(100_000))


def test_evaluation_seeds_never_overlap_training_seeds_and_match_the_pipeline():
    from mp_gym.pipeline import HELD_OUT_SEED

    assert EVAL_SEED_START == HELD_OUT_SEED  # the tables' held-out contexts use these seeds
    assert not set(eval_seeds(1000)) & set(TRAIN_SEEDS)
    assert eval_seeds(3) == [EVAL_SEED_START, EVAL_SEED_START + 1, EVAL_SEED_START + 2]
    with pytest.raises(ValueError, match="training seeds"):
        train_seeds(5, start=TRAIN_SEEDS.stop - 2)


def test_held_out_contexts_differ_from_every_demonstrated_context():
    from mp_gym.pipeline import held_out_contexts

    for name, env_id, kwargs in (
        ("panda_reach", "mp_gym/PandaReach-v0", {}),
        ("dual_panda_panel_rotate", "mp_gym/DualPandaPanelRotate-v0", {"widths": "test"}),
    ):
        contexts, seeds = held_out_contexts(env_id, 20, env_kwargs=kwargs)
        assert seeds.min() >= EVAL_SEED_START
        with np.load(asset_path("demos", f"{name}.npz")) as demos:
            shown = demos["contexts"]
        gaps = np.abs(contexts[:, None, :] - shown[None, :, :]).max(axis=-1)
        assert gaps.min() > 1e-3


def test_context_seeds_are_stable_and_outside_both_ranges():
    a = context_seed(np.array([0.4, 1.2, 1.0]))
    assert a == context_seed([0.4, 1.2, 1.0]) != context_seed([0.4, 1.2, -1.0])
    assert CONTEXT_SEED_START <= a < CONTEXT_SEED_START + 2**30
    assert a >= EVAL_SEED_START + 10**6


def test_error_margin_is_the_median_error_over_the_tolerance():
    infos = [{"position_error": 0.001}, {"position_error": 0.004}, {"position_error": 0.002}]
    assert error_margin(infos, {"position_error": 0.01}) == {"position_error": pytest.approx(0.2)}
    assert error_margin([{}], {"angle_error": 0.1})["angle_error"] == np.inf
