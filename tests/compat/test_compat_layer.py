"""Differential tests: movement-primitives 0.9.1, mp_gym.policies and the compat layer.

Same inputs to the installed peer library, to ``mp_gym.policies`` and to
``mp_gym.compat.movement_primitives``; results, exception types and message openings are
compared. Written from the behaviours the peer's users rely on (docs/compatibility.md).
"""

from __future__ import annotations

import importlib
import inspect
import re

import numpy as np
import pytest

mp = pytest.importorskip("movement_primitives")

import movement_primitives.dmp as peer_dmp  # noqa: E402
import movement_primitives.promp as peer_promp  # noqa: E402

import mp_gym.compat.movement_primitives.dmp as compat_dmp  # noqa: E402
from mp_gym import policies  # noqa: E402
from mp_gym.compat.movement_primitives import promp as compat_promp  # noqa: E402

pytestmark = pytest.mark.compat

# every public module-level name of the peer that mp_gym provides (docs/compatibility.md
# lists the rest with the reason)
PEER_MODULES = {
    "dmp": None, "promp": None, "io": None, "spring_damper": None, "utils": None,
    "minimum_jerk_trajectory": None, "dmp_potential_field": None, "data": None, "base": None,
}
NOT_PROVIDED = {
    "dmp_potential_field": set(),
    "spring_damper": {"spring_damper_step", "spring_damper_step_quaternion",
                      "spring_damper_open_loop", "spring_damper_open_loop_quaternion"},
}


def _public(module):
    """Functions and classes defined in the module itself (not imported into it)."""
    return {n for n in dir(module) if not n.startswith("_")
            and (inspect.isfunction(getattr(module, n)) or inspect.isclass(getattr(module, n)))
            and getattr(module, n).__module__ == module.__name__}


@pytest.mark.parametrize("name", sorted(PEER_MODULES))
def test_every_public_name_of_the_peer_module_is_served(name):
    peer = importlib.import_module(f"movement_primitives.{name}")
    ours = importlib.import_module(f"mp_gym.compat.movement_primitives.{name}")
    expected = set(getattr(peer, "__all__", _public(peer))) - NOT_PROVIDED.get(name, set())
    missing = sorted(n for n in expected if not hasattr(ours, n))
    assert not missing


def test_compat_names_are_mp_gym_objects_not_copies():
    assert compat_dmp.DMP is policies.DMP
    assert compat_dmp.CartesianDMP is policies.CartesianDMP
    assert compat_promp.ProMP is policies.ProMP
    assert isinstance(policies.StateFollowingDMP(2, 1.0), compat_dmp.DMPBase)


@pytest.mark.parametrize("lib", [peer_dmp, compat_dmp, policies], ids=["peer", "compat", "mp"])
def test_a_new_dmp_is_a_spring_damper_towards_its_goal(lib):
    # zero weights before imitate: every library gives the same transformation system
    dmp = lib.DMP(n_dims=2, execution_time=1.0, dt=0.01)
    dmp.configure(start_y=np.array([0.0, 1.0]), goal_y=np.array([1.0, -1.0]))
    T, Y = dmp.open_loop(step_function="euler")
    ref = peer_dmp.DMP(n_dims=2, execution_time=1.0, dt=0.01)
    ref.configure(start_y=np.array([0.0, 1.0]), goal_y=np.array([1.0, -1.0]))
    _, Y_ref = ref.open_loop(step_function="euler")
    np.testing.assert_allclose(Y, Y_ref, atol=1e-9)  # Euler: the same arithmetic
    np.testing.assert_array_equal(dmp.get_weights(), np.zeros(20))


def test_new_cartesian_dmp_follows_its_goal_like_the_peer():
    start = np.array([0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0])
    goal = np.array([0.5, -0.2, 0.1, np.cos(0.4), np.sin(0.4), 0.0, 0.0])
    out = []
    for lib in (peer_dmp, compat_dmp):
        dmp = lib.CartesianDMP(execution_time=1.0, dt=0.01)
        dmp.configure(start_y=start, goal_y=goal)
        out.append(dmp.open_loop()[1])
    # positions: peer RK4 (stage times one step late) vs mp_gym's classical RK4; measured
    # 2e-4; orientations Euler sub-steps: measured 1e-12
    np.testing.assert_allclose(out[1][-1], out[0][-1], atol=2e-3)


def _promp_pair():
    rng = np.random.RandomState(0)
    T = np.linspace(0.0, 1.0, 51)
    Y = np.stack([np.sin(np.pi * T + rng.randn() * 0.1)[:, None] for _ in range(10)])
    pair = []
    for lib in (peer_promp, compat_promp):
        promp = lib.ProMP(n_dims=1, n_weights_per_dim=8)
        promp.imitate([T] * 10, Y)
        pair.append(promp)
    return T, pair


def test_condition_position_accepts_a_variance_vector_like_the_peer():
    T, (peer, ours) = _promp_pair()
    y_cov = np.array([1e-4])  # one dimension: the peer's row broadcast == the diagonal
    a = peer.condition_position(np.array([0.3]), y_cov=y_cov, t=0.0, t_max=1.0)
    b = ours.condition_position(np.array([0.3]), y_cov=y_cov, t=0.0, t_max=1.0)
    np.testing.assert_allclose(b.mean_trajectory(T), a.mean_trajectory(T), atol=1e-6)
    np.testing.assert_allclose(b.var_trajectory(T), a.var_trajectory(T), atol=1e-6)
    zero = ours.condition_position(np.array([0.3]), y_cov=np.zeros(1))
    np.testing.assert_allclose(zero.mean_trajectory(T)[0], [0.3], atol=1e-9)


ERRORS = [
    ("Step function must be",
     lambda lib: lib.DMP(n_dims=1).open_loop(step_function="unknown")),
    ("Expected start_y with 1 element, got 2.",
     lambda lib: lib.DMP(n_dims=1).configure(start_y=np.zeros(2))),
    ("Final phase must be > 0!",
     lambda lib: lib.canonical_system_alpha(-0.01, 1.0, 0.0)),
    ("Goal must be chronologically after start!",
     lambda lib: lib.canonical_system_alpha(0.01, 0.0, 1.0)),
]


@pytest.mark.parametrize("opening,call", ERRORS, ids=[e[0][:20] for e in ERRORS])
def test_errors_have_the_peers_type_and_opening(opening, call):
    for lib in (peer_dmp, compat_dmp, policies):
        with pytest.raises(ValueError, match="^" + re.escape(opening)):
            call(lib)


def test_more_error_openings():
    from movement_primitives.data import generate_minimum_jerk as peer_mj
    from movement_primitives.dmp._forcing_term import ForcingTerm as PeerForcingTerm

    from mp_gym.compat.movement_primitives.data import generate_minimum_jerk
    from mp_gym.compat.movement_primitives.dmp._forcing_term import ForcingTerm

    for fn in (peer_mj, generate_minimum_jerk):
        with pytest.raises(ValueError, match=r"^Shape .* must be equal"):
            fn(np.zeros(2), np.zeros(1))
    for cls in (PeerForcingTerm, ForcingTerm):
        with pytest.raises(ValueError, match="^The number of weights per dimension must be > 1"):
            cls(2, -1, 1.0, 0.0, 0.8, 4.6)
    with pytest.raises(ImportError, match="^cannot import name"):
        from mp_gym.compat.movement_primitives.io import _dict_to_object

        _dict_to_object({"module": "movement_primitives", "class": "DMPNotExisting"})


def test_dmp_quaternion_imitation_matches_the_peer():
    from movement_primitives.dmp._cartesian_dmp import dmp_quaternion_imitation as peer_fn

    T = np.linspace(0.0, 1.0, 101)
    angle = 0.8 * T**2 * (3 - 2 * T)
    Q = np.column_stack([np.cos(angle / 2), np.sin(angle / 2) * 0.6, np.sin(angle / 2) * 0.8,
                         np.zeros_like(T)])
    kw = dict(n_weights_per_dim=10, regularization_coefficient=0.0, alpha_y=np.full(3, 25.0),
              beta_y=np.full(3, 6.25), overlap=0.8, alpha_z=4.605170185988091,
              allow_final_velocity=False)
    w_peer, *meta_peer = peer_fn(T, Q, **kw)
    w, *meta = policies.dmp_quaternion_imitation(T, Q, **kw)
    np.testing.assert_allclose(meta[0], meta_peer[0])  # start and goal quaternions
    np.testing.assert_allclose(meta[3], meta_peer[3])
    # the forces agree (central vs the peer's gradient of the log map: measured 3 %); the
    # weights of a well-conditioned fit follow them
    assert np.abs(w - w_peer).max() < 0.05 * np.abs(w_peer).max()
    with pytest.raises(ValueError, match="^Regularization coefficient"):
        policies.dmp_quaternion_imitation(T, Q, **{**kw, "regularization_coefficient": -1.0})


def test_potential_field_matches_the_peer():
    from movement_primitives.dmp_potential_field import potential_field_2d as peer_field

    from mp_gym.compat.movement_primitives.dmp_potential_field import potential_field_2d

    rs = np.random.RandomState(1)
    w = rs.randn(20) * 500.0
    fields = []
    for lib, fn in ((peer_dmp, peer_field), (compat_dmp, potential_field_2d)):
        dmp = lib.DMP(n_dims=2, n_weights_per_dim=10, dt=0.01, execution_time=1.0)
        dmp.set_weights(w)
        dmp.configure(start_y=np.zeros(2), goal_y=np.ones(2))
        fields.append(fn(dmp, (-0.2, 1.2), (-0.2, 1.2), 5, np.array([0.85, 0.5])))
    for a, b in zip(fields[0], fields[1], strict=True):
        np.testing.assert_allclose(b, a, rtol=1e-10, atol=1e-10)


def test_state_following_forcing_term_activations_match_the_peer():
    from movement_primitives.dmp._state_following_dmp import StateFollowingForcingTerm as Peer

    t = np.linspace(0.0, 2.0, 17)
    a = Peer(2, 6, 2.0, 0.0, 0.1, 4.6)(t)
    b = policies.StateFollowingForcingTerm(2, 6, 2.0, 0.0, 0.1, 4.6)(t)
    np.testing.assert_allclose(b, a, rtol=1e-12)


def test_forcing_term_activations_match_the_peer_private_name():
    from movement_primitives.dmp._forcing_term import ForcingTerm as Peer

    z = np.linspace(1.0, 0.01, 13)
    a = Peer(1, 6, 1.0, 0.0, 0.8, 4.6)._activations(z)
    b = policies.ForcingTerm(1, 6, 1.0, 0.0, 0.8, 4.6)._activations(z)
    np.testing.assert_allclose(b, a, rtol=1e-12)


@pytest.mark.parametrize("cls_name", ["DMP", "CartesianDMP"])
def test_switching_smooth_scaling_after_imitation_acts_like_the_peer(cls_name):
    T = np.linspace(0.0, 1.0, 101)
    x, y = np.cos(np.pi * T), np.sin(np.pi * T)
    if cls_name == "DMP":
        Y = np.column_stack([x, y])
        start, goal = np.array([5.0, 0.5]), np.array([-5.0, 0.5])
    else:
        Y = np.column_stack([x, y, 0 * T, 1 + 0 * T, 0 * T, 0 * T, 0 * T])
        start = np.array([5.0, 0.5, 0, 1, 0, 0, 0])
        goal = np.array([-5.0, 0.5, 0, 1, 0, 0, 0])
    peaks = []
    for lib in (peer_dmp, compat_dmp):
        dmp = getattr(lib, cls_name)(execution_time=1.0, dt=0.01, n_weights_per_dim=20,
                                     **({"n_dims": 2} if cls_name == "DMP" else {}))
        dmp.imitate(T, Y)
        dmp.configure(start_y=start, goal_y=goal)
        row = []
        for smooth in (False, True):
            dmp.smooth_scaling = smooth
            Yo = dmp.open_loop()[1][:, :2]
            row.append(np.abs(np.gradient(np.gradient(Yo, axis=0), axis=0)).max())
        peaks.append(row)
    for plain, smooth in peaks:
        assert smooth < 0.5 * plain  # measured 0.22 for both libraries
    # mp_gym's peak accelerations agree with the peer's (RK4 stage times differ): measured 2 %
    np.testing.assert_allclose(peaks[1], peaks[0], rtol=0.1)


def test_minimum_jerk_n_steps_open_loop_ends_at_the_goal_like_the_peer():
    from movement_primitives.minimum_jerk_trajectory import MinimumJerkTrajectory as Peer

    from mp_gym.compat.movement_primitives.minimum_jerk_trajectory import MinimumJerkTrajectory

    for cls in (Peer, MinimumJerkTrajectory):
        mjt = cls(3, 1.0, 0.01)
        mjt.configure(start_y=np.zeros(3), goal_y=np.ones(3))
        y, yd = mjt.n_steps_open_loop(np.zeros(3), np.zeros(3), 101)
        np.testing.assert_allclose(y, np.ones(3), atol=1e-12)
        np.testing.assert_allclose(yd, np.zeros(3), atol=1e-12)
