"""The demonstration-set generator and the demonstrator success-rate script."""

import numpy as np
from mp_gym.assets import asset_path
from mp_gym.envs import demonstrator_success, make_demos


def test_regenerating_the_reach_demo_set_gives_the_shipped_file() -> None:
    shipped = asset_path("demos", "panda_reach.npz").read_bytes()
    assert make_demos.generate("panda_reach") == shipped


def test_shipped_reach_demos_are_successful_and_shaped() -> None:
    with np.load(asset_path("demos", "panda_reach.npz")) as demos:
        n_demos, n_steps, width = demos["Y"].shape
        assert width == 7 and demos["T"].shape == (n_steps,)
        assert demos["Y_measured"].shape == demos["Y"].shape
        assert demos["contexts"].shape == (n_demos, 4)
        assert demos["success"].all()
        # several distinct demonstrations per context
        first = demos["context_index"] == 0
        assert first.sum() >= 2 and np.ptp(demos["Y"][first], axis=0).max() > 1e-3


def test_archive_bytes_are_deterministic() -> None:
    arrays = {"T": np.arange(3.0), "Y": np.ones((3, 7))}
    assert make_demos.demo_bytes(arrays) == make_demos.demo_bytes(dict(reversed(arrays.items())))


def test_success_rate_script(capsys) -> None:
    assert demonstrator_success.main(["--n", "3", "--only", "mp_gym/PandaReach-v0"]) == 0
    assert "3/3 successful" in capsys.readouterr().out
