"""Kinematic feasibility analysis and the check-trajectory command."""

import argparse

import numpy as np
import pytest

from mp_gym.commands import check_trajectory as command
from mp_gym.envs._feasibility import check_trajectory, resample_poses
from mp_gym.envs.panda_reach import PandaReach, demonstrate


@pytest.fixture(scope="module")
def demo():
    env = PandaReach()
    env.reset(seed=0)
    return demonstrate(env)


def test_demonstration_is_feasible(demo) -> None:
    times, poses = demo
    report = check_trajectory(poses, times)
    assert report.feasible
    assert report.position_residual.max() < 1e-4  # measured 0.015 mm
    assert report.velocity_use.max() < 0.8  # measured 0.69 (peak TCP speed 0.8 m/s)
    assert np.all(report.manipulability > 0.01)
    assert "feasible: True" in report.summary()


def test_unreachable_pose_is_reported(demo) -> None:
    times, poses = demo
    far = poses.copy()
    far[len(far) // 2 :, 0] = 1.5  # 1.5 m in front of the base: out of reach
    report = check_trajectory(far, times)
    assert not report.feasible
    assert report.position_residual.max() > 0.3


def test_too_fast_trajectory_saturates_velocity_limits(demo) -> None:
    times, poses = demo
    report = check_trajectory(poses, times * 0.1)  # ten times faster
    assert report.velocity_use.max() == pytest.approx(1.0)
    assert not report.feasible


def test_dual_arm_trajectory(demo) -> None:
    times, poses = demo
    left = poses.copy()
    left[:, 1] += 0.3
    right = poses.copy()
    right[:, 1] -= 0.3
    report = check_trajectory(np.stack([left, right], axis=1), times)
    assert report.position_residual.shape == (len(report.times), 2)
    assert report.feasible


def test_resampling_keeps_endpoints(demo) -> None:
    times, poses = demo
    grid, samples = resample_poses(times, poses[:, None], 0.002)
    np.testing.assert_allclose(samples[0, 0], poses[0], atol=1e-12)
    np.testing.assert_allclose(samples[-1, 0], poses[-1], atol=1e-9)
    assert grid[-1] == pytest.approx(times[-1])


def test_bad_input() -> None:
    with pytest.raises(ValueError, match="shape"):
        check_trajectory(np.zeros((10, 6)))
    with pytest.raises(ValueError, match="zero quaternion"):
        check_trajectory(np.zeros((10, 7)))
    poses = np.tile([0.5, 0, 0.4, 0, 1, 0, 0], (5, 1))
    with pytest.raises(ValueError, match="increasing"):
        check_trajectory(poses, [0, 1, 1, 2, 3])


def _args(*argv: str) -> argparse.Namespace:
    parser = argparse.ArgumentParser()
    command.add_arguments(parser)
    return parser.parse_args(list(argv))


def test_command_on_file_and_demo(tmp_path, demo, capsys) -> None:
    times, poses = demo
    path = tmp_path / "demo.npz"
    np.savez(path, T=times, Y=np.stack([poses, poses]))
    plot = tmp_path / "plot.png"
    assert command.run(_args(str(path), "--index", "1", "--plot", str(plot))) == 0
    assert plot.stat().st_size > 1000
    assert "feasible: True" in capsys.readouterr().out
    assert command.run(_args("--demo", "--no-plot", "--seed", "3")) == 0
    with pytest.raises(ValueError, match="no array"):
        command.run(_args(str(path), "--key", "poses", "--no-plot"))
    with pytest.raises(FileNotFoundError):
        command.run(_args(str(tmp_path / "missing.npz"), "--no-plot"))


def test_registered_in_the_cli(capsys) -> None:
    from mp_gym.cli import main

    assert main(["check-trajectory", "--demo", "--no-plot"]) == 0
    assert "feasible: True" in capsys.readouterr().out
