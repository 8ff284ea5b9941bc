"""The ``mp-gym`` command line."""

import json
import subprocess
import sys

import pytest

from mp_gym.cli import build_parser, main


def test_help_lists_every_command(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["--help"])
    assert exc.value.code == 0
    out = capsys.readouterr().out
    for action in build_parser()._subparsers._group_actions[0].choices:
        assert action in out


def test_demo_runs_the_pipeline_end_to_end(tmp_path, monkeypatch, capsys):
    import imageio.v2 as imageio

    monkeypatch.setenv("MUJOCO_GL", "egl")
    assert main(["demo", "--quick", "--output", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    for stage in ("[1/5] fit", "[2/5] evaluate", "[3/5] refine", "[4/5] evaluate", "[5/5]"):
        assert stage in out
    results = json.loads((tmp_path / "demo_results.json").read_text())
    assert results["env_id"] == "mp_gym/PandaReach-v0"
    assert results["fit"]["n_demos"] == 30
    assert results["fit"]["max_position_error_m"] < 5e-3  # 10 RBFs per dim on smooth reaches
    assert results["imitation"]["success_rate"] == 1.0  # θ = 0 reaches every held-out goal
    assert len(results["held_out_seeds"]) == 4
    assert 0 < results["refinement"]["n_episodes"] <= 32
    assert 0.0 <= results["refined"]["success_rate"] <= 1.0
    for name in ("learning_curve.png", "trajectory.png", "episode_frame.png",
                 "refine/results.json", "refine/checkpoint.npz", "fitted_cartesian_dmp.json"):
        assert (tmp_path / name).stat().st_size > 1000, name
        assert name in results["files"]
    frames = list(imageio.get_reader(tmp_path / "episode.gif"))
    assert len(frames) >= 10  # 150 control steps, every 10th kept
    assert frames[0].shape[:2] == (120, 160)
    assert max(float(f.std()) for f in frames) > 10.0  # not a blank image
    assert not list(tmp_path.rglob("*.tmp"))  # atomic writes leave no temporary file


def test_demo_primitives_only_writes_plot_and_results(tmp_path):
    assert main(["demo", "--primitives-only", "--output", str(tmp_path)]) == 0
    results = json.loads((tmp_path / "demo_dmp.json").read_text())
    assert (tmp_path / "demo_dmp.png").stat().st_size > 10_000
    assert results["imitation_max_error_m"] < 2e-3  # 20 RBFs on a smooth 1 s reach
    assert max(results["goal_errors_m"]) < 2e-3
    distances = results["min_obstacle_distance_m"]
    assert distances["with_coupling"] > distances["without_coupling"]
    assert not list(tmp_path.glob("*.tmp"))  # atomic write leaves no temporary file


def test_bad_option_is_a_clear_error(tmp_path, capsys):
    assert main(["demo", "--primitives-only", "--output", str(tmp_path), "--n-weights", "1"]) == 2
    assert "--n-weights" in capsys.readouterr().err
    assert main(["demo", "--output", str(tmp_path), "--budget", "0"]) == 2
    assert "--budget" in capsys.readouterr().err


def test_console_script_is_installed():
    out = subprocess.run([sys.executable, "-m", "mp_gym.cli", "--version"], capture_output=True,
                         text=True, check=True).stdout
    assert out.startswith("mp_gym ")


def test_list_shows_every_registered_id(capsys):
    from mp_gym.commands.list_envs import registered_ids

    assert main(["list"]) == 0
    out = capsys.readouterr().out
    ids = registered_ids()
    assert "mp_gym/PandaReach-v0" in ids
    for env_id in ids:
        assert env_id in out
    assert "CartesianDMP" in out


@pytest.mark.parametrize("suffix", [".gif", ".mp4"])
def test_render_writes_a_video_of_the_demonstrator(tmp_path, suffix, monkeypatch):
    import imageio.v2 as imageio

    monkeypatch.setenv("MUJOCO_GL", "egl")
    out = tmp_path / f"reach{suffix}"
    assert main(["render", "mp_gym/PandaReach-v0", "--output", str(out), "--size", "160", "120",
                 "--every", "10"]) == 0
    frames = [frame for frame in imageio.get_reader(out)]  # MP4 readers report length inf
    assert len(frames) >= 5
    assert frames[0].shape[:2] == ((120, 160) if suffix == ".gif" else (128, 160))  # padded
    assert max(float(f.std()) for f in frames) > 10.0  # not a blank image


def test_render_rejects_unknown_ids_and_suffixes(tmp_path, capsys):
    assert main(["render", "mp_gym/Nope-v0", "--output", str(tmp_path / "x.gif")]) == 2
    assert "no scripted demonstrator" in capsys.readouterr().err
    assert main(["render", "mp_gym/PandaReach-v0", "--output", str(tmp_path / "x.avi"),
                 "--every", "50"]) == 2
    assert ".gif or .mp4" in capsys.readouterr().err


def test_render_the_best_theta_of_an_optimize_run(tmp_path, capsys):
    import imageio.v2 as imageio

    reach = "mp_gym/PandaReach-v0"
    out = tmp_path / "optimize"
    assert main(["optimize", reach, "--context-seed", "3", "--learn", "goal", "--budget", "9",
                 "--episode-duration", "2.5", "--output", str(out), "--no-progress"]) == 0
    video = tmp_path / "best.gif"
    assert main(["render", reach, "--results", str(out / "results.json"), "--seed", "3",
                 "--output", str(video), "--size", "64", "48", "--every", "10"]) == 0
    assert "best θ of" in capsys.readouterr().out
    # 2.5 s at 50 Hz = 125 control steps, every 10th kept: the env options came back
    assert len(list(imageio.get_reader(video))) == 13
    assert main(["render", "mp_gym/PandaBoxPush-v0", "--results", str(out / "results.json"),
                 "--output", str(video)]) == 2
    assert f"belongs to task {reach!r}" in capsys.readouterr().err
