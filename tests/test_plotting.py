"""Plotting helpers render headless (Agg) into Figures without pyplot state."""

import numpy as np
import pytest
from matplotlib.figure import Figure

from mp_gym.plotting import plot_distribution, plot_pose_trajectories_3d, plot_trajectories


def test_trajectories_rows_per_dimension(tmp_path):
    T = np.linspace(0.0, 1.0, 20)
    Ys = np.random.default_rng(0).normal(size=(3, 20, 2))
    fig = plot_trajectories(T, Ys, labels=["a", "b", "c"])
    assert isinstance(fig, Figure) and len(fig.axes) == 2
    fig = plot_trajectories(T, Ys[0], fig=fig, color="k")  # draws into the same rows
    assert len(fig.axes[0].lines) == 4
    fig.savefig(tmp_path / "traj.png")
    assert (tmp_path / "traj.png").stat().st_size > 0
    with pytest.raises(ValueError, match="Ys"):
        plot_trajectories(T, np.zeros((5, 2)))


def test_distribution_bands(tmp_path):
    T = np.linspace(0.0, 1.0, 20)
    mean = np.c_[np.sin(T), np.cos(T), T]
    fig = plot_distribution(T, mean, 0.1 * np.ones_like(mean), label="ProMP")
    assert len(fig.axes) == 3 and len(fig.axes[0].collections) == 2  # 1 and 2 std bands
    fig.savefig(tmp_path / "dist.png")
    with pytest.raises(ValueError, match="std"):
        plot_distribution(T, mean, -np.ones_like(mean))


def test_pose_trajectories_3d(tmp_path):
    t = np.linspace(0.0, np.pi / 2, 15)
    P = np.c_[np.cos(t), np.sin(t), 0.1 * t, np.cos(t / 2), 0 * t, 0 * t, np.sin(t / 2)]
    fig = plot_pose_trajectories_3d(np.stack([P, P + np.array([0, 0, 0.2, 0, 0, 0, 0])]),
                                    labels=["left", "right"])
    fig.savefig(tmp_path / "poses.png")
    assert (tmp_path / "poses.png").stat().st_size > 0
    with pytest.raises(ValueError, match="qw"):
        plot_pose_trajectories_3d(P[:, :6])


def test_no_pyplot_state():
    import mp_gym.plotting as plotting

    source = open(plotting.__file__).read()
    assert "import matplotlib.pyplot" not in source
    assert "from matplotlib import pyplot" not in source
