"""DualCartesianDMP and the dual couplings: behaviour, oracle parity, bad input."""

import numpy as np
import pytest
from oracles import cartesian_reference as ref

from mp_gym.policies import (
    CouplingTermDualCartesianDistance,
    CouplingTermDualCartesianPose,
    CouplingTermDualCartesianTrajectory,
    CouplingTermPos3DToPos3D,
    DualCartesianDMP,
    panel_rotation_demo,
    poses_to_transforms,
    relative_pose,
)
from mp_gym.policies._pose import quaternion_exp

WIDTH = 0.5
PANEL_START = np.array([0.5, 0.0, 0.4, 1.0, 0.0, 0.0, 0.0])
PANEL_GOAL = np.hstack(([0.55, 0.05, 0.6], quaternion_exp(np.array([0.2, -0.3, 0.8]))))


def panel_demo(width=WIDTH, dt=0.01):
    return panel_rotation_demo(width, PANEL_START, PANEL_GOAL, 1.0, dt)


def fitted(**kwargs):
    T, Y = panel_demo()
    return DualCartesianDMP(execution_time=1.0, dt=0.01, **kwargs).imitate(T, Y), T, Y


def relative(Y):
    return relative_pose(Y[:, :7], Y[:, 7:])


def test_reproduces_the_demonstration_with_unit_quaternions():
    dmp, _, Y = fitted(n_weights_per_dim=20)
    _, Y2 = dmp.open_loop()
    # 20 basis functions on a minimum-jerk movement: below a millimetre / milliradian
    assert np.abs(Y2[:, [0, 1, 2, 7, 8, 9]] - Y[:, [0, 1, 2, 7, 8, 9]]).max() < 1e-3
    for sl in (slice(3, 7), slice(10, 14)):
        np.testing.assert_allclose(np.linalg.norm(Y2[:, sl], axis=1), 1.0, atol=1e-12)
    np.testing.assert_allclose(Y2[-1], Y[-1], atol=2e-3)


def test_temporal_scaling_and_goal_reached():
    dmp, _, Y = fitted()
    _, Y1 = dmp.open_loop()
    weights = dmp.get_weights()
    dmp.execution_time_ = 1.5
    _, Y2 = dmp.open_loop(run_t=3.0)
    np.testing.assert_array_equal(dmp.get_weights(), weights)
    # the same path 1.5 times slower: samples 3k (of 10 ms) match samples 2k; Euler ~1e-3
    np.testing.assert_allclose(Y2[:151:3], Y1[::2], atol=3e-3)
    # at 2 tau the phase is z = 1e-4: the forcing term's residue is below a millimetre
    np.testing.assert_allclose(Y2[-1], Y[-1], atol=1e-3)


@pytest.mark.parametrize("step_function", ["cython", "rk4"])
@pytest.mark.parametrize("with_coupling", [False, True])
def test_stepwise_equals_open_loop(step_function, with_coupling):
    dmp, T, Y = fitted(int_dt=0.002)
    coupling = (CouplingTermDualCartesianTrajectory(np.zeros(7), (0.5, 0.5), 0.01,
                                                    verbose=0).imitate(T, Y)
                if with_coupling else None)
    _, Yo = dmp.open_loop(coupling_term=coupling, step_function=step_function)
    dmp.reset()
    y, yd = dmp.start_y, dmp.start_yd
    rows = [y]
    for _ in range(len(Yo) - 1):
        y, yd = dmp.step(y, yd, coupling_term=coupling, step_function=step_function)
        rows.append(y)
    # the trajectory coupling's clock is the primitive's time, not a call counter
    np.testing.assert_array_equal(np.array(rows), Yo)
    if coupling is not None:
        assert coupling.t == pytest.approx(1.0, abs=1e-12)


def test_distance_coupling_holds_the_distance_at_every_step():
    dmp, _, Y = fitted()
    goal = Y[-1].copy()
    goal[7:10] += [0.0, -0.2, 0.0]  # would stretch the grip by 0.2 without coupling
    dmp.configure(goal_y=goal)
    _, free = dmp.open_loop()
    _, coupled = dmp.open_loop(coupling_term=CouplingTermDualCartesianDistance(
        WIDTH, (1.0, 1.0), k=1.0, c1=100.0, c2=300.0))
    d_free = np.linalg.norm(free[:, :3] - free[:, 7:10], axis=1)
    d_coupled = np.linalg.norm(coupled[:, :3] - coupled[:, 7:10], axis=1)
    assert np.abs(d_free - WIDTH).max() > 0.15
    # stiff virtual spring: within 1 cm at every step
    assert np.abs(d_coupled - WIDTH).max() < 0.01


@pytest.mark.parametrize("lf", [(1.0, 1.0), (0.0, 1.0)])
def test_pose_coupling_holds_the_relative_pose(lf):
    dmp, _, Y = fitted()
    desired = poses_to_transforms(relative(Y[:1])[0])
    goal = Y[-1].copy()
    goal[7:10] += [0.05, -0.1, 0.05]
    goal[10:] = ref.pr.concatenate_quaternions(quaternion_exp(np.array([0.0, 0.3, 0.0])),
                                               goal[10:])
    dmp.configure(goal_y=goal)
    coupling = CouplingTermDualCartesianPose(desired, lf, k=1.0, c1=50.0, c2=200.0)
    _, Yc = dmp.open_loop(coupling_term=coupling)
    rel = relative(Yc)
    target = relative(Y[:1])[0]
    # position error within 1.5 cm and orientation within 0.05 rad at every step
    assert np.abs(rel[:, :3] - target[:3]).max() < 0.015
    errors = [np.linalg.norm(ref.orientation_error(target[3:], r[3:])) for r in rel]
    assert max(errors) < 0.05
    if lf == (0.0, 1.0):  # the left arm leads and is not disturbed
        _, free = dmp.open_loop()
        np.testing.assert_allclose(Yc[:, :7], free[:, :7], atol=1e-12)


def _random_dual(seed, smooth_scaling=False, p_gain=0.0):
    rng = np.random.default_rng(seed)
    dmp = DualCartesianDMP(execution_time=0.6, dt=0.01, int_dt=0.004, n_weights_per_dim=5,
                           smooth_scaling=smooth_scaling, p_gain=p_gain,
                           alpha_y=rng.uniform(10, 30, 12), beta_y=rng.uniform(3, 8, 12))
    dmp.set_weights(rng.normal(size=60) * 30)
    pose = lambda: np.hstack((rng.normal(size=3) * 0.3, quaternion_exp(rng.normal(size=3))))  # noqa: E731
    dmp.configure(start_y=np.hstack((pose(), pose())), goal_y=np.hstack((pose(), pose())))
    params = ref.Params(2, dmp.forcing_term.weights_, dmp.start_y, dmp.goal_y, 0.6,
                        dmp.alpha_y, dmp.beta_y, smooth_scaling, p_gain)
    return dmp, params, rng


def _couplings(rng, Y_demo, T_demo):
    desired = np.hstack((rng.normal(size=3) * 0.2, quaternion_exp(rng.normal(size=3))))
    lf = rng.uniform(0, 1, 2)
    traj = CouplingTermDualCartesianTrajectory(np.zeros(3), lf, 0.01, k=2.0, c1=3.0, c2=20.0,
                                               verbose=0).imitate(T_demo, Y_demo)
    T_rel, P_rel = T_demo, relative(Y_demo)
    for i in range(1, len(P_rel)):
        if P_rel[i, 3:] @ P_rel[i - 1, 3:] < 0:
            P_rel[i, 3:] *= -1
    return [
        (None, None),
        (CouplingTermDualCartesianDistance(0.3, lf, k=2.0, c1=3.0, c2=20.0),
         lambda t, y, yd: ref.distance_coupling(y, 0.3, lf, 2.0, 3.0, 20.0)),
        (CouplingTermDualCartesianPose(poses_to_transforms(desired), lf, k=2.0, c1=3.0, c2=20.0),
         lambda t, y, yd: ref.pose_coupling(y, yd, desired, lf, 2.0, 3.0, 20.0)),
        (traj, lambda t, y, yd: ref.pose_coupling(
            y, yd, ref.interpolate_pose(T_rel, P_rel, t), lf, 2.0, 3.0, 20.0)),
    ]


@pytest.mark.parametrize("seed", range(3))
@pytest.mark.parametrize("coupling_index", range(4))
@pytest.mark.parametrize("step_function", ["euler", "rk4"])
def test_kernel_matches_the_numpy_reference(seed, coupling_index, step_function):
    dmp, params, rng = _random_dual(seed, smooth_scaling=seed == 1)
    T_demo, Y_demo = panel_demo(dt=0.05)
    coupling, reference = _couplings(rng, Y_demo, T_demo)[coupling_index]
    T, Y, Yd = dmp.open_loop(run_t=0.3, coupling_term=coupling, step_function=step_function,
                             return_velocities=True)
    step = ref.euler_step if step_function == "euler" else ref.rk4_positions_step
    y, yd = dmp.start_y, np.zeros(12)
    for i in range(1, len(T)):
        y, yd = step(params, T[i - 1], T[i], 0.004, y, yd, reference)
        # 30 steps; pytransform3d's arccos-based log costs ~1e-10 per evaluation
        np.testing.assert_allclose(Y[i], y, atol=1e-7)
        np.testing.assert_allclose(Yd[i], yd, atol=1e-6)


@pytest.mark.parametrize("seed", range(3))
def test_p_gain_tracking_matches_the_reference(seed):
    dmp, params, rng = _random_dual(seed, p_gain=0.3)
    dmp.reset()
    y_prev, yd = dmp.start_y, np.zeros(12)
    y_ref, yd_ref = y_prev.copy(), yd.copy()
    t = 0.0
    for _ in range(10):
        measured = y_ref.copy()
        measured[[0, 8]] += rng.normal(size=2) * 0.01
        measured[3:7] = ref.pr.concatenate_quaternions(
            quaternion_exp(rng.normal(size=3) * 0.01), measured[3:7])
        terr = ref.tracking_error(params, y_ref, measured)
        y, yd = dmp.step(measured, yd_ref)
        y_ref, yd_ref = ref.euler_step(params, t, t + 0.01, 0.004, measured, yd_ref, None, terr)
        t += 0.01
        np.testing.assert_allclose(y, y_ref, atol=1e-9)  # one step from identical state
        np.testing.assert_allclose(yd, yd_ref, atol=1e-8)


def test_smooth_scaling_uses_the_gain_of_each_velocity_dimension():
    dmp, params, _ = _random_dual(5, smooth_scaling=True)
    T, Y = dmp.open_loop(run_t=0.2)
    y, yd = dmp.start_y, np.zeros(12)
    for i in range(1, len(T)):
        y, yd = ref.euler_step(params, T[i - 1], T[i], 0.004, y, yd)
    np.testing.assert_allclose(Y[-1], y, atol=1e-8)  # 20 steps, see the parity test


def test_batch_with_builtin_coupling_equals_open_loop():
    dmp, _, _ = fitted()
    coupling = CouplingTermDualCartesianDistance(WIDTH, (1.0, 1.0), c1=10.0)
    rng = np.random.default_rng(3)
    W = dmp.get_weights() + rng.normal(size=(3, dmp.n_weights)) * 5
    _, Yb = dmp.open_loop_batch(W, coupling_term=coupling, n_threads=2)
    for i in range(3):
        dmp.set_weights(W[i])
        _, Yi = dmp.open_loop(coupling_term=coupling)
        np.testing.assert_array_equal(Yb[i], Yi)


def test_python_coupling_callback_path():
    dmp, _, _ = fitted()
    builtin = CouplingTermDualCartesianDistance(0.4, (1.0, 0.5))

    class Wrapped:  # same term, called back from the kernel
        def coupling(self, y, yd):
            return builtin.coupling(y, yd)

    _, Ya = dmp.open_loop(coupling_term=builtin)
    _, Yb = dmp.open_loop(coupling_term=Wrapped())
    np.testing.assert_array_equal(Ya, Yb)


@pytest.mark.parametrize(
    ("call", "match"),
    [
        (lambda d: d.step(np.zeros(7), np.zeros(6)), r"last_y.*\(14,\)"),
        (lambda d: d.configure(goal_y=np.r_[PANEL_START, np.zeros(7)]), r"goal_y\[10:14\]"),
        (lambda d: d.open_loop(coupling_term=CouplingTermPos3DToPos3D(np.zeros(3), (1, 1))),
         "14-D dual state"),
        (lambda d: CouplingTermDualCartesianDistance(0.1, (1, 1, 1)), r"lf.*\(2,\)"),
        (lambda d: CouplingTermDualCartesianPose(np.eye(3), (1, 1)), "desired_distance"),
        (lambda d: CouplingTermDualCartesianPose(2 * np.eye(4), (1, 1)), "desired_distance"),
        (lambda d: CouplingTermDualCartesianTrajectory(np.zeros(4), (1, 1), 0.01), "offset"),
        (lambda d: CouplingTermDualCartesianTrajectory(np.r_[0, 0, 0, 2.0, 0, 0, 0], (1, 1),
                                                       0.01), r"offset\[3:\]"),
        (lambda d: CouplingTermDualCartesianTrajectory(np.zeros(7), (1, 1), 0.01).coupling(
            np.r_[PANEL_START, PANEL_START], np.zeros(12)), "imitate"),
        (lambda d: d.step(np.zeros(14), np.zeros(12), step_function="rk45"), "'cython'"),
    ],
)
def test_bad_input_raises_value_errors(call, match):
    dmp, _, _ = fitted()
    with pytest.raises(ValueError, match=match):
        call(dmp)


def test_panel_rotation_example_runs(tmp_path):
    import subprocess
    import sys
    from pathlib import Path

    script = Path(__file__).resolve().parents[2] / "examples" / "imitate_dual_panel_rotation.py"
    done = subprocess.run([sys.executable, str(script), "--quick", "--output-dir", str(tmp_path)],
                          capture_output=True, text=True, timeout=120, check=False)
    assert done.returncode == 0, done.stderr
    assert (tmp_path / "dual_panel_rotation.png").stat().st_size > 0
    errors = dict(line.split(": ") for line in done.stdout.splitlines() if "_error_" in line)
    # the pose coupling keeps the wider grasp within a millimetre; uncoupled it sags
    assert float(errors["coupled_position_error_m"]) < 1e-3
    assert float(errors["free_position_error_m"]) > 0.05
