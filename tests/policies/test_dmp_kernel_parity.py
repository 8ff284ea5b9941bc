"""The compiled DMP kernel against the plain NumPy reference, over many random inputs."""

import numpy as np
import pytest
from oracles import dmp_reference as ref

from mp_gym.policies import (
    DMP,
    CouplingTermObstacleAvoidance2D,
    CouplingTermObstacleAvoidance3D,
    CouplingTermPos1DToPos1D,
    CouplingTermPos3DToPos3D,
    DMPWithFinalVelocity,
    quintic_goal_coefficients,
)

# Both sides evaluate the same floating-point expressions in a different order;
# over ~100 steps the round-off stays far below 1e-9 (relative to O(1) states).
PARITY_TOL = 1e-9


def _random_dmp(rng, cls=DMP, n_dims=None, **kwargs):
    n_dims = n_dims or int(rng.integers(1, 6))
    dmp = cls(
        n_dims,
        execution_time=float(rng.uniform(0.3, 2.0)),
        dt=float(rng.choice([0.01, 0.02, 0.005])),
        n_weights_per_dim=int(rng.integers(2, 25)),
        int_dt=float(rng.choice([0.001, 0.0025, 0.003])),
        alpha_y=rng.uniform(10.0, 40.0, n_dims),
        beta_y=rng.uniform(2.0, 10.0, n_dims),
        **kwargs,
    )
    dmp.set_weights(rng.normal(scale=50.0, size=dmp.n_weights))
    dmp.configure(start_y=rng.normal(size=n_dims), goal_y=rng.normal(size=n_dims),
                  start_yd=rng.normal(scale=0.1, size=n_dims))
    return dmp


def _params(dmp):
    p = {
        "tau": dmp.execution_time_, "alpha_z": dmp.forcing_term.alpha_z,
        "weights": dmp.forcing_term.weights_, "centers": dmp.forcing_term.centers,
        "widths": dmp.forcing_term.widths, "goal_y": dmp.goal_y, "start_y": dmp.start_y,
        "start_yd": dmp.start_yd, "alpha_y": dmp.alpha_y, "beta_y": dmp.beta_y,
        "smooth_scaling": dmp.smooth_scaling, "int_dt": dmp.int_dt, "p_gain": dmp.p_gain,
    }
    if isinstance(dmp, DMPWithFinalVelocity):
        p["goal_poly"] = quintic_goal_coefficients(
            dmp.execution_time_, (dmp.start_y, dmp.start_yd, dmp.start_ydd),
            (dmp.goal_y, dmp.goal_yd, dmp.goal_ydd))
    return p


@pytest.mark.parametrize("seed", range(12))
@pytest.mark.parametrize("integrator", ["rk4", "euler"])
@pytest.mark.parametrize("smooth_scaling", [False, True])
def test_open_loop_matches_reference(seed, integrator, smooth_scaling):
    rng = np.random.default_rng(seed)
    dmp = _random_dmp(rng, smooth_scaling=smooth_scaling)
    run_t = dmp.execution_time_ * float(rng.uniform(0.5, 1.3))
    T, Y = dmp.open_loop(run_t=run_t, step_function=integrator)
    np.testing.assert_allclose(Y, ref.open_loop(_params(dmp), T, integrator), atol=PARITY_TOL)


@pytest.mark.parametrize("seed", range(8))
@pytest.mark.parametrize("integrator", ["rk4", "euler"])
def test_final_velocity_matches_reference(seed, integrator):
    rng = np.random.default_rng(100 + seed)
    dmp = _random_dmp(rng, cls=DMPWithFinalVelocity)
    n = dmp.n_dims
    dmp.configure(goal_yd=rng.normal(size=n), goal_ydd=rng.normal(size=n),
                  start_ydd=rng.normal(size=n))
    T, Y = dmp.open_loop(run_t=1.2 * dmp.execution_time_, step_function=integrator)
    np.testing.assert_allclose(Y, ref.open_loop(_params(dmp), T, integrator), atol=PARITY_TOL)


def _coupling_cases(rng):
    return [
        (2, CouplingTermObstacleAvoidance2D(rng.normal(size=2),
                                            gamma=float(rng.uniform(10, 1000)))),
        (3, CouplingTermObstacleAvoidance3D(rng.normal(size=3), beta=float(rng.uniform(1, 8)))),
        (2, CouplingTermPos1DToPos1D(float(rng.normal()), rng.uniform(0, 1, 2), k=2.0, c1=3.0,
                                     c2=5.0)),
        (6, CouplingTermPos3DToPos3D(rng.normal(size=3), rng.uniform(0, 1, 2), c1=2.0, c2=4.0)),
    ]


@pytest.mark.parametrize("seed", range(6))
@pytest.mark.parametrize("case", range(4))
@pytest.mark.parametrize("integrator", ["rk4", "euler"])
def test_builtin_couplings_match_reference(seed, case, integrator):
    rng = np.random.default_rng(200 + seed)
    n_dims, term = _coupling_cases(rng)[case]
    dmp = _random_dmp(rng, n_dims=n_dims)
    T, Y = dmp.open_loop(coupling_term=term, step_function=integrator)
    if case < 2:
        def oracle(y, yd):
            return np.zeros_like(y), ref.obstacle_acceleration(
                y, yd, term.obstacle_position, term.gamma, term.beta)
    else:
        oracle = term.coupling  # the virtual springs are linear: checked on their own below
    expected = ref.open_loop(_params(dmp), T, integrator, coupling=oracle)
    # the obstacle term's acos near +-1 amplifies round-off, hence 1e-8 rather than 1e-9
    np.testing.assert_allclose(Y, expected, atol=1e-8)


@pytest.mark.parametrize("seed", range(20))
def test_obstacle_acceleration_matches_reference(seed):
    rng = np.random.default_rng(300 + seed)
    for n, cls in ((2, CouplingTermObstacleAvoidance2D), (3, CouplingTermObstacleAvoidance3D)):
        o, y, yd = rng.normal(size=(3, n))
        term = cls(o, gamma=float(rng.uniform(1, 1000)), beta=float(rng.uniform(0.5, 8)))
        cd, cdd = term.coupling(y, yd)
        np.testing.assert_array_equal(cd, np.zeros(n))
        np.testing.assert_allclose(cdd, ref.obstacle_acceleration(y, yd, o, term.gamma, term.beta),
                                   rtol=1e-12, atol=1e-12)


def test_virtual_springs_follow_gams_equations():
    term = CouplingTermPos1DToPos1D(0.5, [1.0, 0.5], k=2.0, c1=3.0, c2=5.0)
    cd, cdd = term.coupling(np.array([1.0, 2.0]), np.zeros(2))
    f12 = 2.0 * (-0.5 - (1.0 - 2.0))
    np.testing.assert_allclose(cd, [3.0 * f12, -3.0 * f12 * 0.5])
    np.testing.assert_allclose(cdd, [5.0 * 3.0 * f12, -5.0 * 3.0 * f12 * 0.5])
    term = CouplingTermPos3DToPos3D([0.1, 0.2, 0.3], [0.0, 1.0], k=1.5, c1=2.0, c2=4.0)
    y = np.arange(6.0)
    cd, cdd = term.coupling(y, np.zeros(6))
    f12 = 1.5 * (-np.array([0.1, 0.2, 0.3]) - (y[:3] - y[3:]))
    np.testing.assert_allclose(cd, np.hstack([0 * f12, -2.0 * f12]))
    np.testing.assert_allclose(cdd, np.hstack([0 * f12, -4.0 * f12]))


def test_python_coupling_equals_builtin_path():
    # the same coupling through the Python callback path and inside the kernel
    rng = np.random.default_rng(7)
    term = CouplingTermObstacleAvoidance2D(rng.normal(size=2))

    class Wrapped:
        def coupling(self, y, yd):
            return term.coupling(y, yd)

    dmp = _random_dmp(rng, n_dims=2)
    for integrator in ("rk4", "euler"):
        _, fast = dmp.open_loop(coupling_term=term, step_function=integrator)
        _, slow = dmp.open_loop(coupling_term=Wrapped(), step_function=integrator)
        np.testing.assert_array_equal(fast, slow)  # identical arithmetic, only the caller differs


@pytest.mark.parametrize("seed", range(5))
def test_batch_equals_individual_rollouts(seed):
    rng = np.random.default_rng(400 + seed)
    dmp = _random_dmp(rng)
    n_members = 7
    W = rng.normal(scale=30.0, size=(n_members, dmp.n_weights))
    G = rng.normal(size=(n_members, dmp.n_dims))
    taus = rng.uniform(0.5, 1.5, n_members)
    for integrator in ("rk4", "euler"):
        T, Y = dmp.open_loop_batch(W, G, taus, step_function=integrator, n_threads=2)
        for i in range(n_members):
            dmp.set_weights(W[i]).configure(goal_y=G[i])
            dmp.execution_time_ = taus[i]
            Ti, Yi = dmp.open_loop(run_t=T[-1], step_function=integrator)
            np.testing.assert_array_equal(Ti, T)
            np.testing.assert_array_equal(Y[i], Yi)  # same kernel arithmetic per member
