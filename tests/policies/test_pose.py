"""Pose toolkit: conversions, relative poses, minimum-jerk SE(3), object-frame grasps."""

import numpy as np
import pytest
import pytransform3d.rotations as pr
import pytransform3d.transformations as pt

from mp_gym.policies._pose import (
    check_poses,
    minimum_jerk_pose_trajectory,
    object_frame_grasp_trajectories,
    panel_grasp_poses,
    panel_rotation_demo,
    poses_to_transforms,
    quaternion_exp,
    quaternion_log,
    relative_pose,
    transforms_to_poses,
)


def random_poses(rng, n):
    q = rng.normal(size=(n, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    return np.hstack((rng.normal(size=(n, 3)), q))


@pytest.mark.parametrize("seed", range(5))
def test_transform_round_trip_matches_pytransform3d(seed):
    rng = np.random.default_rng(seed)
    P = random_poses(rng, 50)
    A = poses_to_transforms(P)
    for pose, A_i in zip(P, A, strict=True):
        # both are closed-form products of the same quaternion entries: rounding only
        np.testing.assert_allclose(A_i, pt.transform_from_pq(pose), atol=1e-14)
    back = transforms_to_poses(A, continuous=False)
    np.testing.assert_allclose(back[:, :3], P[:, :3], atol=1e-14)
    # quaternion from matrix: q or -q; compare up to sign (Shepperd, rounding ~1e-15)
    signs = np.sign(np.sum(back[:, 3:] * P[:, 3:], axis=1))
    np.testing.assert_allclose(back[:, 3:] * signs[:, None], P[:, 3:], atol=1e-13)
    assert np.all(back[:, 3] >= 0.0)


def test_transforms_to_poses_is_sign_continuous_for_sequences():
    _, P = minimum_jerk_pose_trajectory([0, 0, 0, 1, 0, 0, 0], [0, 0, 0, 0, 1, 0, 0], 1.0, 0.01)
    back = transforms_to_poses(poses_to_transforms(P))
    assert np.all(np.sum(back[1:, 3:] * back[:-1, 3:], axis=1) > 0.0)
    # the trajectory passes qw = 0 at the goal (a half turn); continuity keeps P's signs
    np.testing.assert_allclose(back, P, atol=1e-12)


@pytest.mark.parametrize("seed", range(5))
def test_relative_pose_matches_transform_algebra(seed):
    rng = np.random.default_rng(seed)
    a, b = random_poses(rng, 20), random_poses(rng, 20)
    rel = relative_pose(a, b)
    for ai, bi, ri in zip(a, b, rel, strict=True):
        a2base, b2base = pt.transform_from_pq(ai), pt.transform_from_pq(bi)
        expected = pt.concat(b2base, pt.invert_transform(a2base))
        # products of a few unit quaternions: rounding ~1e-15
        np.testing.assert_allclose(pt.transform_from_pq(ri), expected, atol=1e-12)


def test_minimum_jerk_pose_trajectory_endpoints_and_velocity():
    start = np.array([0.1, 0.2, 0.3, 1.0, 0.0, 0.0, 0.0])
    goal = np.hstack(([0.5, -0.2, 0.4], pr.quaternion_from_compact_axis_angle([0.3, -1.0, 2.0])))
    T, P, V = minimum_jerk_pose_trajectory(start, goal, 1.25, 0.01, return_velocities=True)
    # the time grid accumulates t += dt like step(): rounding ~1e-15 per step
    assert T[-1] == pytest.approx(1.25, abs=1e-12) and len(T) == 126
    np.testing.assert_allclose(P[0], start, atol=1e-15)
    np.testing.assert_allclose(P[-1], goal, atol=1e-14)  # Exp(Log(q)) round trip
    np.testing.assert_allclose(np.linalg.norm(P[:, 3:], axis=1), 1.0, atol=1e-14)
    np.testing.assert_allclose(V[[0, -1]], 0.0, atol=1e-15)
    # central differences of a quintic at dt = 10 ms: O(dt^2) error ~1e-3 relative
    np.testing.assert_allclose(np.gradient(P[:, :3], T, axis=0)[1:-1], V[1:-1, :3], atol=2e-3)
    omega = pr.quaternion_gradient(P[:, 3:]) / 0.01
    np.testing.assert_allclose(omega[1:-1], V[1:-1, 3:], atol=5e-3)


def test_minimum_jerk_takes_the_short_way():
    goal = np.array([0, 0, 0, *(-pr.quaternion_from_compact_axis_angle([0.0, 0.0, 0.5]))])
    _, P = minimum_jerk_pose_trajectory([0, 0, 0, 1, 0, 0, 0], goal, 1.0, 0.1)
    angles = np.linalg.norm(quaternion_log(P[:, 3:]), axis=1)
    assert angles.max() <= 0.5 + 1e-12


def test_partial_last_step_ends_at_execution_time():
    T, P = minimum_jerk_pose_trajectory(np.r_[0, 0, 0, 1, 0, 0, 0], np.r_[1, 0, 0, 1, 0, 0, 0],
                                        0.25, 0.1)
    np.testing.assert_allclose(T, [0.0, 0.1, 0.2, 0.25], atol=1e-15)
    assert P[-1, 0] == pytest.approx(1.0, abs=1e-15)


def test_quaternion_exp_log_small_angles():
    r = np.array([[1e-12, 0.0, 0.0], [0.0, 0.0, 0.0], [1e-5, 2e-5, -1e-5]])
    np.testing.assert_allclose(quaternion_log(quaternion_exp(r)), r, rtol=1e-10, atol=1e-20)


def test_panel_grasps_follow_the_panel():
    width = 0.6
    gl, gr = panel_grasp_poses(width)
    np.testing.assert_allclose(np.linalg.norm(gl[:3] - gr[:3]), width)
    # approach axes point at the centre
    np.testing.assert_allclose(pr.matrix_from_quaternion(gl[3:])[:, 2], [0, -1, 0], atol=1e-15)
    np.testing.assert_allclose(pr.matrix_from_quaternion(gr[3:])[:, 2], [0, 1, 0], atol=1e-15)
    start = np.array([0.5, 0.0, 0.4, 1.0, 0.0, 0.0, 0.0])
    goal = np.hstack(([0.5, 0.0, 0.6], pr.quaternion_from_compact_axis_angle([0.0, 0.0, 1.0])))
    T, Y = panel_rotation_demo(width, start, goal, 1.0, 0.02)
    assert Y.shape == (len(T), 14)
    rel = poses_to_transforms(relative_pose(Y[:, :7], Y[:, 7:]))
    # the grippers are rigidly attached: constant relative pose (rounding ~1e-15); compared
    # as transforms because this relative rotation has qw = 0, where q and -q are both valid
    np.testing.assert_allclose(rel, np.broadcast_to(rel[0], rel.shape), atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(Y[:, :3] - Y[:, 7:10], axis=1), width, atol=1e-12)
    left, _ = object_frame_grasp_trajectories(goal, gl, gr)
    np.testing.assert_allclose(left, Y[-1, :7], atol=1e-12)


@pytest.mark.parametrize(
    ("value", "message"),
    [
        (np.zeros(7), "zero quaternion"),
        (np.r_[0, 0, 0, 2.0, 0, 0, 0], "unit quaternions"),
        (np.r_[np.nan, 0, 0, 1.0, 0, 0, 0], "finite"),
        (np.zeros(6), r"shape \(7,\)"),
    ],
)
def test_bad_poses_raise_value_errors_naming_the_argument(value, message):
    with pytest.raises(ValueError, match="start_pose") as info:
        minimum_jerk_pose_trajectory(value, np.r_[0, 0, 0, 1, 0, 0, 0], 1.0, 0.1)
    assert info.match(message)


def test_check_poses_renormalises_tiny_deviations_without_touching_the_input():
    pose = np.array([0.0, 0.0, 0.0, 1.0 + 1e-9, 0.0, 0.0, 0.0])
    checked = check_poses(pose, "pose")
    assert checked[3] == 1.0 and pose[3] == 1.0 + 1e-9


@pytest.mark.parametrize(
    "module", ["_pose", "_cartesian_dmp", "_dual_cartesian_dmp", "_demo_preprocessing"])
def test_docstring_examples_run(module):
    import doctest
    import importlib

    result = doctest.testmod(importlib.import_module(f"mp_gym.policies.{module}"))
    assert result.failed == 0
