"""The demonstration-set generator and the demonstrator success-rate script."""

import io

import numpy as np

from mp_gym.assets import asset_path
from mp_gym.envs import demonstrator_success, make_demos


def test_regenerating_the_reach_demo_set_gives_the_shipped_file() -> None:
    first = make_demos.generate("panda_reach")
    assert make_demos.generate("panda_reach") == first  # deterministic bytes
    shipped = asset_path("demos", "panda_reach.npz")
    if first != shipped.read_bytes():
        # Same arrays up to floating-point differences of another CPU's MuJoCo code paths.
        with np.load(io.BytesIO(first)) as new, np.load(shipped) as old:
            assert sorted(new) == sorted(old)
            for key in old:
                np.testing.assert_allclose(new[key], old[key], rtol=0, atol=1e-9)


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
