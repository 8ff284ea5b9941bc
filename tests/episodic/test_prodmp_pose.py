"""PoseProDMP (ProDMP on position and rotation vector) and the dual absolute/relative frame:
against finite differences, an ODE integration and the imitated demonstrations."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from mp_gym._episodic._dual_pose import DualPoseProDMP, absolute_relative, hand_poses
from mp_gym._episodic._prodmp_pose import (
    PoseProDMP,
    left_jacobian,
    left_jacobian_inverse,
)
from mp_gym.policies import minimum_jerk_pose_trajectory
from mp_gym.policies._forcing_term import rbf_centers_and_widths
from mp_gym.policies._rotations import (
    quaternion_conjugate,
    quaternion_exp,
    quaternion_log,
    quaternion_product,
)

START = np.array([0.3, 0.0, 0.4, 0.0, 1.0, 0.0, 0.0])
GOAL = np.array([0.5, 0.1, 0.3, 0.0, 0.9238795, 0.3826834, 0.0])


@pytest.fixture(scope="module")
def prodmp() -> PoseProDMP:
    T, Y = minimum_jerk_pose_trajectory(START, GOAL, 1.0, 0.02)
    return PoseProDMP(1.0, 0.02, 10).imitate(T, Y)


@pytest.mark.parametrize("seed", range(5))
def test_left_jacobian_against_finite_differences(seed: int) -> None:
    rng = np.random.default_rng(seed)
    r = rng.normal(size=3) * (0.3 + seed * 0.5)  # up to ~2.3 rad
    rd = rng.normal(size=3)
    q_ref = quaternion_exp(rng.normal(size=3))
    h = 1e-6

    def q(t: float) -> np.ndarray:
        return quaternion_product(quaternion_exp(r + t * rd), q_ref)

    omega = quaternion_log(quaternion_product(q(h), quaternion_conjugate(q(-h)))) / (2 * h)
    # central difference: O(h^2) truncation, ~1e-10 round-off / h
    np.testing.assert_allclose(left_jacobian(r) @ rd, omega, atol=1e-8)
    np.testing.assert_allclose(left_jacobian_inverse(r) @ left_jacobian(r), np.eye(3),
                               atol=1e-12)


def test_small_angle_series_match() -> None:
    r = np.array([1e-7, -2e-7, 3e-7])
    np.testing.assert_allclose(left_jacobian(r), np.eye(3) + 0.5 * np.cross(r, np.eye(3)).T,
                               atol=1e-13)
    np.testing.assert_allclose(left_jacobian_inverse(r) @ left_jacobian(r), np.eye(3),
                               atol=1e-13)


def test_imitation_reproduces_the_demonstration(prodmp: PoseProDMP) -> None:
    _, Y = minimum_jerk_pose_trajectory(START, GOAL, 1.0, 0.02)
    _, Z = prodmp.open_loop(run_t=1.0)
    assert np.abs(Z[:, :3] - Y[:, :3]).max() < 1e-3  # 10 basis functions per dimension
    np.testing.assert_allclose(prodmp.goal_y[:3], GOAL[:3], atol=1e-12)  # goal = last sample
    np.testing.assert_allclose(Z[0], Y[0], atol=1e-12)  # starts at the demonstration


def test_segment_starts_at_the_given_state_and_solves_the_ode(prodmp: PoseProDMP) -> None:
    # the closed form against a numerical integration of the transformation system
    # tau^2 y'' = a (b (g - y) - tau y') + z sum_i w_i psi_i / sum psi (Li et al. 2023, eq. 1)
    rng = np.random.default_rng(3)
    start_t = 0.36
    times = start_t + 0.02 * np.arange(30)
    pose = np.concatenate([rng.normal(0.4, 0.05, 3), quaternion_exp(rng.normal(size=3) * 0.3)])
    twist = rng.normal(size=6) * 0.2
    poses, twists = prodmp.segment(times, pose, twist)
    np.testing.assert_allclose(poses[0, :3], pose[:3], atol=1e-12)
    assert abs(abs(poses[0, 3:] @ pose[3:]) - 1.0) < 1e-12
    np.testing.assert_allclose(twists[0], twist, atol=1e-10)

    tau, alpha = prodmp.execution_time_, 25.0
    m = prodmp.n_weights_per_dim
    alpha_z = -np.log(0.01)
    centers, widths = rbf_centers_and_widths(m, alpha_z, 0.8)
    W = prodmp.weights.reshape(6, m + 1)
    x0 = prodmp.to_chart(pose)
    xd0 = prodmp.chart_velocity(x0, twist)

    def rhs(t: float, s: np.ndarray) -> np.ndarray:
        y, yd = s[:6], s[6:]
        z = np.exp(-alpha_z * t / tau)
        psi = np.exp(-widths * (z - centers) ** 2)
        f = z * (W[:, :m] @ (psi / psi.sum()))
        ydd = (alpha * (alpha / 4 * (W[:, m] - y) - tau * yd) + f) / tau**2
        return np.concatenate([yd, ydd])

    sol = solve_ivp(rhs, (times[0], times[-1]), np.concatenate([x0, xd0]), t_eval=times,
                    rtol=1e-11, atol=1e-12, method="DOP853")
    X = prodmp.to_chart(poses)
    # the basis integrals use a cumulative Simpson rule of 2000 steps per tau on narrow basis
    # functions (measured 4.3e-7)
    np.testing.assert_allclose(X, sol.y[:6].T, atol=1e-6)


def test_goal_and_duration_parts(prodmp: PoseProDMP) -> None:
    space = prodmp.parameter_space()
    assert space.size == 6 * 10 + 6 + 1
    base = space.apply(prodmp, np.zeros(space.size)).open_loop(run_t=3.0)[1]
    theta = np.zeros(space.size)
    theta[space.slices["goal"]] = [0.05, 0.0, 0.0, 0.0, 0.0, 0.1]
    moved = space.apply(prodmp, theta).open_loop(run_t=3.0)[1]
    np.testing.assert_allclose(moved[0], base[0], atol=1e-12)  # the start stays
    np.testing.assert_allclose(moved[-1, :3] - base[-1, :3], [0.05, 0, 0], atol=1e-6)
    turn = quaternion_product(moved[-1, 3:], quaternion_conjugate(base[-1, 3:]))
    np.testing.assert_allclose(quaternion_log(turn), [0, 0, 0.1], atol=1e-6)
    theta[:] = 0.0
    theta[-1] = np.log(2.0)
    slow = space.apply(prodmp, theta).open_loop(run_t=3.0)[1]
    # temporal scaling of the same ODE: the path at half speed (basis integrals ~1e-9)
    np.testing.assert_allclose(slow[::2][:76], base[:76], atol=1e-8)
    again = space.apply(prodmp, np.zeros(space.size)).open_loop(run_t=3.0)[1]
    np.testing.assert_array_equal(again, base)


def test_the_chart_refuses_a_demonstration_that_turns_too_far() -> None:
    T, Y = minimum_jerk_pose_trajectory(START, np.r_[GOAL[:3], 0.0, 0.0, 0.0, 1.0], 1.0, 0.02)
    Y = np.vstack([Y, Y[::-1][1:]])  # out to about 180° and back
    T = 0.02 * np.arange(len(Y))
    with pytest.raises(ValueError, match="rotation-vector chart"):
        PoseProDMP(T[-1], 0.02, 10).imitate(T, Y)


def test_absolute_relative_round_trip_and_rigid_hands() -> None:
    rng = np.random.default_rng(0)
    Y = np.concatenate([rng.normal(size=(5, 3)), quaternion_exp(rng.normal(size=(5, 3))),
                        rng.normal(size=(5, 3)), quaternion_exp(rng.normal(size=(5, 3)))],
                       axis=1)
    absolute, relative = absolute_relative(Y)
    np.testing.assert_allclose(hand_poses(absolute, relative), Y, atol=1e-12)
    # a rigid pair: the relative pose of every row of the primitive is the held one
    T, left = minimum_jerk_pose_trajectory(START, GOAL, 1.0, 0.02)
    pair = hand_poses(left, relative[0])
    primitive = DualPoseProDMP(1.0, 0.02, 10).imitate(T, pair)
    _, out = primitive.open_loop(run_t=1.5)
    np.testing.assert_allclose(absolute_relative(out)[1][:, :3],
                               np.broadcast_to(relative[0, :3], (len(out), 3)), atol=1e-12)
    assert primitive.parameter_space(("goal",)).size == 12
