"""Every env the pipeline builds is closed; refinement builds no more envs than it needs."""

import numpy as np
import pytest

from mp_gym._episodic._env import EpisodicMPEnv
from mp_gym.pipeline import evaluate, held_out_contexts, refine


@pytest.fixture
def census(monkeypatch):
    built, closed = [], []
    init, close = EpisodicMPEnv.__init__, EpisodicMPEnv.close

    def counting_init(self, *args, **kwargs):
        init(self, *args, **kwargs)
        built.append(id(self))

    def counting_close(self):
        closed.append(id(self))
        close(self)

    monkeypatch.setattr(EpisodicMPEnv, "__init__", counting_init)
    monkeypatch.setattr(EpisodicMPEnv, "close", counting_close)
    return built, closed


def test_refine_and_evaluate_close_every_env_they_build(census, tmp_path):
    built, closed = census
    contexts, _ = held_out_contexts("mp_gym/PandaReach-v0", 2)
    refine("mp_gym/PandaReach-v0", learn=("goal",), n_contexts=1, budget=9,
           output_dir=tmp_path, progress=False)
    assert len(built) == 1 + 2  # held_out_contexts; refine: one probe, one serial worker
    assert set(built) <= set(closed)
    evaluate("mp_gym/PandaReach-v0", np.zeros(6), learn=("goal",), contexts=contexts)
    assert set(built) <= set(closed) and len(built) == 3 + 2
