"""Demo preprocessing: resampling, smoothing, sign continuity, trimming, alignment."""

import numpy as np
import pytest

from mp_gym.policies import minimum_jerk_pose_trajectory, panel_rotation_demo
from mp_gym.policies._demo_preprocessing import (
    align_demonstrations,
    make_quaternions_continuous,
    resample_poses,
    smooth_poses,
    trim_still_segments,
)
from mp_gym.policies._pose import quaternion_conjugate, quaternion_exp, quaternion_log
from mp_gym.policies._pose import quaternion_product as qmul

START = np.array([0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0])
GOAL = np.hstack(([0.3, -0.1, 0.2], quaternion_exp(np.array([0.4, 0.8, -0.5]))))


def angles(Q1, Q2):
    return np.linalg.norm(quaternion_log(qmul(Q1, quaternion_conjugate(Q2))), axis=-1)


def test_resampling_uneven_time_stamps_recovers_the_trajectory():
    rng = np.random.default_rng(0)
    T_fine, P_fine = minimum_jerk_pose_trajectory(START, GOAL, 1.0, 0.001)
    keep = np.sort(rng.choice(np.arange(1, 1000), 150, replace=False))
    idx = np.r_[0, keep, 1000]
    T_new, P_new = resample_poses(T_fine[idx] + 5.0, P_fine[idx], 0.01)
    assert len(T_new) == 101 and T_new[0] == 0.0
    # linear interpolation between samples ≤ 25 ms apart: O(h² max|p''|) ~ 1e-3
    np.testing.assert_allclose(P_new[:, :3], P_fine[::10, :3], atol=2e-3)
    assert angles(P_new[:, 3:], P_fine[::10, 3:]).max() < 1e-2
    np.testing.assert_allclose(np.linalg.norm(P_new[:, 3:], axis=1), 1.0, atol=1e-12)


def test_sign_continuity_and_resampling_through_flips():
    T, P = minimum_jerk_pose_trajectory(START, GOAL, 1.0, 0.01)
    flipped = P.copy()
    flipped[1::2, 3:] *= -1.0
    fixed = make_quaternions_continuous(flipped)
    np.testing.assert_allclose(fixed, P, rtol=0, atol=4e-16)  # renormalised: 1 ulp
    _, P2 = resample_poses(T, flipped, 0.01)
    np.testing.assert_allclose(P2, P, atol=1e-12)  # slerp takes the short way


def test_smoothing_removes_noise_and_keeps_unit_quaternions():
    rng = np.random.default_rng(1)
    _, P = minimum_jerk_pose_trajectory(START, GOAL, 1.0, 0.005)
    noisy = P.copy()
    noisy[:, :3] += rng.normal(scale=2e-3, size=(len(P), 3))
    noisy[:, 3:] = qmul(quaternion_exp(rng.normal(scale=1e-2, size=(len(P), 3))), P[:, 3:])
    smooth = smooth_poses(noisy, sigma=4.0)
    assert np.abs(smooth[:, :3] - P[:, :3]).std() < 0.5 * np.abs(noisy[:, :3] - P[:, :3]).std()
    assert angles(smooth[:, 3:], P[:, 3:]).mean() < 0.5 * angles(noisy[:, 3:], P[:, 3:]).mean()
    np.testing.assert_allclose(np.linalg.norm(smooth[:, 3:], axis=1), 1.0, atol=1e-12)


def test_trimming_still_segments():
    _, P = minimum_jerk_pose_trajectory(START, GOAL, 1.0, 0.01)
    padded = np.vstack((np.repeat(P[:1], 30, axis=0), P, np.repeat(P[-1:], 50, axis=0)))
    T_padded = np.arange(len(padded)) * 0.01
    T_trim, P_trim = trim_still_segments(T_padded, padded)
    assert T_trim[0] == 0.0
    # the min-jerk ends are slow too: a few samples are still; never more than 10 %
    assert len(P) * 0.9 <= len(P_trim) <= len(P) + 2
    np.testing.assert_allclose(P_trim[-1], P[-1], atol=1e-12)
    with pytest.raises(ValueError, match="never moves"):
        trim_still_segments(T_padded[:20], padded[:20])


def test_alignment_of_demonstrations_with_different_durations():
    demos = [panel_rotation_demo(0.4, START, GOAL, tau, dt) for tau, dt in
             ((0.8, 0.01), (1.2, 0.004), (1.0, 0.02))]
    flipped = demos[1][1].copy()
    flipped[:, 3:7] *= -1.0
    T, Ps = align_demonstrations([demos[0], (demos[1][0], flipped), demos[2]], n_steps=51)
    assert Ps.shape == (3, 51, 14)
    assert T[-1] == pytest.approx(1.0)
    # the same movement in normalised time: equal up to interpolation error ~1e-3
    np.testing.assert_allclose(Ps[1], Ps[0], atol=5e-3)
    np.testing.assert_allclose(Ps[2], Ps[0], atol=5e-3)


@pytest.mark.parametrize(
    ("call", "match"),
    [
        (lambda: resample_poses([0, 1, 2], np.zeros((3, 7)), 0.1), r"P\[:, 3:7\]"),
        (lambda: resample_poses([0, 1, 2], np.zeros((3, 6)), 0.1), r"\(n_steps, 7 k\)"),
        (lambda: resample_poses([0, 1, 1], np.tile(START, (3, 1)), 0.1), "increasing"),
        (lambda: smooth_poses(np.tile(START, (5, 1)), 0.0), "sigma"),
        (lambda: align_demonstrations([]), "at least one"),
        (lambda: align_demonstrations([([0, 1, 2], np.tile(START, (3, 1))),
                                       ([0, 1, 2], np.tile(START, (3, 2)))]), "columns"),
    ],
)
def test_bad_input(call, match):
    with pytest.raises(ValueError, match=match):
        call()
