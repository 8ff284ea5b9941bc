"""Minari datasets: record -> load -> fit round trip, export of a shipped set, CLI errors."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("minari")

import minari

from mp_gym._minari import (
    dataset_id_for,
    load_demonstrations,
    record_demonstrations,
)
from mp_gym._minari_shipped import export_demo_set
from mp_gym.assets import asset_path
from mp_gym.cli import main
from mp_gym.errors import PersistenceError
from mp_gym.pipeline import fit

REACH = "mp_gym/PandaReach-v0"


@pytest.fixture(scope="module")
def reach_root(tmp_path_factory):
    root = tmp_path_factory.mktemp("minari")
    assert main(["record-demos", REACH, "--n", "2", "--output", str(root)]) == 0
    return root


def test_dataset_layout_and_recovered_env(reach_root, monkeypatch):
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(reach_root))
    dataset = minari.load_dataset(dataset_id_for(REACH))  # by id, from the local root
    assert dataset.total_episodes == 2
    env = dataset.recover_environment()
    assert env.spec.id == REACH
    episodes = list(dataset.iterate_episodes())
    for seed, episode in zip((1000, 1001), episodes, strict=True):
        n = len(episode.actions)
        assert episode.observations.shape == (n + 1, *env.observation_space.shape)
        assert episode.actions.shape == (n, *env.action_space.shape)
        assert episode.rewards.shape == episode.truncations.shape == (n,)
        assert episode.truncations[-1] and not episode.terminations.any()
        for key in ("time", "context", "target_pose", "is_success", "reward_reach"):
            assert len(episode.infos[key]) == n + 1, key
        assert episode.infos["is_success"][-1]
        # the episode restarts from its seed and options: same first observation and context
        meta = next(iter(dataset.storage.get_episode_metadata([episode.id])))
        assert meta["seed"] == seed
        obs, _ = env.reset(seed=seed, options={"context": episode.infos["context"][0]})
        np.testing.assert_array_equal(obs, episode.observations[0])
        # replaying the recorded actions reproduces the rewards exactly (deterministic physics)
        rewards = [env.step(a)[1] for a in episode.actions]
        np.testing.assert_array_equal(rewards, episode.rewards)
    env.close()


def test_record_load_fit_equals_fit_of_shipped_npz(tmp_path):
    """The shipped set exported to Minari (each demonstration replayed under its own seed and
    context), loaded and fitted, gives the primitive of fitting the .npz."""
    export_demo_set(REACH, tmp_path)
    path = tmp_path / dataset_id_for(REACH, "shipped")
    demos = load_demonstrations(path, REACH)
    with np.load(asset_path("demos", "panda_reach.npz")) as data:
        T, Y = data["T"], data["Y"][0]
    np.testing.assert_array_equal(demos[0].T, T)
    # commanded targets = previous target + delta action: round-off only (2^-50 m ≈ 1e-15)
    np.testing.assert_allclose(demos[0].Y, Y, rtol=0, atol=1e-14)
    from_dataset = fit(REACH, dataset=path).primitive
    from_npz = fit(REACH).primitive
    # weights come from second differences / dt² (dt = 0.02): 1e-15 m → about 1e-11
    np.testing.assert_allclose(from_dataset.weights_, from_npz.weights_, rtol=0, atol=1e-9)
    np.testing.assert_allclose(from_dataset.open_loop()[1], from_npz.open_loop()[1],
                               rtol=0, atol=1e-12)


def test_export_shipped_set_reproduces_its_poses(tmp_path):
    dataset = export_demo_set("mp_gym/DualPandaPanelRotate-v0", tmp_path)
    with np.load(asset_path("demos", "dual_panda_panel_rotate.npz")) as data:
        Y, success = data["Y"], data["success"]
    assert dataset.total_episodes == Y.shape[0]
    demos = load_demonstrations(tmp_path / dataset_id_for("mp_gym/DualPandaPanelRotate-v0",
                                                          "shipped"))
    for demo, y, ok in zip(demos, Y, success, strict=True):
        # row 0 is the reset pose; the shipped set starts after the first step
        np.testing.assert_allclose(demo.Y[1:], y.reshape(len(y), -1), rtol=0, atol=1e-13)
        assert demo.success == ok


def test_errors_name_the_problem(reach_root, tmp_path, capsys):
    path = str(reach_root / dataset_id_for(REACH))
    with pytest.raises(PersistenceError, match="PandaReach-v0, not of mp_gym/PandaBoxPush"):
        load_demonstrations(path, "mp_gym/PandaBoxPush-v0")
    with pytest.raises(ValueError, match="below the held-out seeds"):
        record_demonstrations(REACH, 2, tmp_path, first_seed=9999)
    assert main(["record-demos", REACH, "--n", "1", "--output", str(reach_root)]) == 2
    assert "already holds a dataset" in capsys.readouterr().err
    assert main(["fit", REACH, "--dataset", str(tmp_path / "none-v0"),
                 "--output", str(tmp_path / "fit.json")]) == 2
    assert "no Minari dataset" in capsys.readouterr().err
