"""Parity of the C quaternion helpers (and their NumPy twins) with pytransform3d."""

import numpy as np
import pytest
import pytransform3d.rotations as pr

from mp_gym.policies import _cartesian_kernels as ck
from mp_gym.policies import _pose

EPS = np.finfo(float).eps


def unit(q):
    q = np.asarray(q, dtype=float)
    return q / np.linalg.norm(q)


def edge_quaternions():
    tiny = 1e-9
    return [
        np.array([1.0, 0.0, 0.0, 0.0]),                 # identity
        np.array([-1.0, 0.0, 0.0, 0.0]),                # minus identity (same rotation)
        unit([-1.0, tiny, 0.0, 0.0]),                   # near minus identity
        unit([1.0, 0.0, -tiny, tiny]),                  # near identity
        np.array([0.0, 1.0, 0.0, 0.0]),                 # half turn about x (w = 0)
        unit([0.0, 1.0, 1.0, 1.0]),                     # half turn, oblique axis
        unit([1e-12, 0.0, 0.0, 1.0]),                   # just below a half turn
        unit([-1e-12, 0.0, 0.0, 1.0]),                  # just beyond a half turn
    ]


def random_quaternions(seed, n=40):
    q = np.random.default_rng(seed).normal(size=(n, 4))
    return list(q / np.linalg.norm(q, axis=1, keepdims=True))


def all_quaternions(seed):
    return edge_quaternions() + random_quaternions(seed)


def same_rotation(a, b, atol):
    # q and -q are the same rotation
    return min(np.abs(a - b).max(), np.abs(a + b).max()) <= atol


@pytest.mark.parametrize("seed", range(4))
def test_product_and_conjugate_match_pytransform3d(seed):
    qs = all_quaternions(seed)
    for p, q in zip(qs, qs[::-1], strict=True):
        expected = pr.concatenate_quaternions(p, q)
        # 4 products and 3 sums per entry: a few ulp
        np.testing.assert_allclose(ck.quaternion_product(p, q), expected, atol=8 * EPS)
        np.testing.assert_allclose(_pose.quaternion_product(p, q), expected, atol=8 * EPS)
        np.testing.assert_array_equal(ck.quaternion_conjugate(q), pr.q_conj(q))


@pytest.mark.parametrize("seed", range(4))
def test_log_is_the_short_way_rotation_vector(seed):
    for q in all_quaternions(seed):
        r = ck.quaternion_log(q)
        # pytransform3d also takes the short way; atan2 vs arccos: ~1e-8 near the identity
        # where pytransform3d's arccos loses precision, 1e-12 elsewhere
        expected = pr.compact_axis_angle_from_quaternion(q)
        angle = np.linalg.norm(r)
        assert angle <= np.pi + 1e-15
        if np.linalg.norm(q[1:]) > 1e-6 and abs(abs(q[0]) - 0.0) > 1e-6:
            np.testing.assert_allclose(r, expected, atol=1e-12)
        elif np.linalg.norm(q[1:]) > 1e-6:
            # half turn: r and -r are both valid; compare the rotations
            assert same_rotation(ck.quaternion_exp(r), q, 1e-12)
        else:
            np.testing.assert_allclose(r, expected, atol=1e-8)
        np.testing.assert_allclose(_pose.quaternion_log(q), r, atol=1e-15)
        # the sign of q never matters
        np.testing.assert_allclose(ck.quaternion_log(-q), r, atol=0 if q[0] != 0 else 2 * np.pi)


@pytest.mark.parametrize("seed", range(4))
def test_exp_inverts_log(seed):
    rng = np.random.default_rng(seed)
    vectors = [*rng.normal(size=(40, 3)), np.zeros(3), np.array([1e-12, 0, 0]),
               np.array([0, 3e-6, -2e-6]), np.array([0, 0, np.pi])]
    for r in vectors:
        q = ck.quaternion_exp(r)
        expected = pr.quaternion_from_compact_axis_angle(r)
        # sin/cos of the half angle: rounding ~1e-16; pytransform3d's series cutoff ~1e-15.
        # For |r| > pi pytransform3d first wraps the angle, giving -q (the same rotation)
        assert same_rotation(q, expected, 1e-14)
        if np.linalg.norm(r) <= np.pi:
            np.testing.assert_allclose(q, expected, atol=1e-14)
        np.testing.assert_allclose(_pose.quaternion_exp(r), q, atol=1e-15)
        assert abs(np.linalg.norm(q) - 1.0) < 4 * EPS
        if np.linalg.norm(r) < np.pi:
            np.testing.assert_allclose(ck.quaternion_log(q), r, atol=1e-14)


@pytest.mark.parametrize("seed", range(3))
def test_error_rotate_and_slerp(seed):
    rng = np.random.default_rng(seed)
    qs = all_quaternions(seed)
    for g, q in zip(qs, qs[::-1], strict=True):
        expected = pr.compact_axis_angle_from_quaternion(
            pr.concatenate_quaternions(g, pr.q_conj(q)))
        r = ck.quaternion_error(g, q)
        if abs(np.linalg.norm(r) - np.pi) > 1e-6:
            np.testing.assert_allclose(r, expected, atol=1e-8)  # arccos in pytransform3d
        v = rng.normal(size=3)
        np.testing.assert_allclose(ck.quaternion_rotate(q, v), pr.q_prod_vector(q, v),
                                   atol=1e-14)
        u = rng.uniform()
        if np.dot(g, q) != 0.0:
            expected_slerp = pr.quaternion_slerp(g, q, u, shortest_path=True)
            assert same_rotation(ck.quaternion_slerp(g, q, u), expected_slerp, 1e-10)


@pytest.mark.parametrize(
    ("q", "status"),
    [
        (np.array([1.0, 0.0, 0.0, 0.0]), 0),
        (np.array([1.0 + 1e-9, 0.0, 0.0, 0.0]), 0),
        (np.array([0.5, 0.5, 0.5, 0.5 + 1e-8]), 0),
        (np.zeros(4), 1),
        (np.array([2.0, 0.0, 0.0, 0.0]), 1),
        (np.array([np.nan, 0.0, 0.0, 0.0]), 1),
    ],
)
def test_normalize_checked_never_normalises_zero_or_far_from_unit(q, status):
    code, out = ck.quaternion_normalize_checked(q, 1e-6)
    assert code == status
    if status == 0:
        assert abs(np.linalg.norm(out) - 1.0) < 2 * EPS
    else:
        np.testing.assert_array_equal(out, q)  # untouched
