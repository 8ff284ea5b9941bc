"""Measurements behind the peer tests that mp_gym does not pass (docs/compatibility.md).

Each block runs movement-primitives 0.9.1 and mp_gym on the same input and prints the
quantity the peer's test checks next to a converged reference, so the claim "the peer's test
encodes a peer bug" can be re-checked. The last block shows the minimum-jerk step-through,
where mp_gym now reproduces the peer's planner (its test passes)::

    python benchmarks/peer_bug_measurements.py
"""

from __future__ import annotations

import numpy as np
from movement_primitives.dmp import DMP as PeerDMP
from movement_primitives.dmp import DMPWithFinalVelocity as PeerDMPFV
from movement_primitives.minimum_jerk_trajectory import MinimumJerkTrajectory as PeerMJT

from mp_gym.policies import (
    DMP,
    DMPWithFinalVelocity,
    MinimumJerkTrajectory,
    generate_minimum_jerk,
)


def new_goal_after_2d_imitation() -> None:
    """Final position error after imitation and a new start/goal (peer threshold 1.5e-3)."""
    dt = 0.001
    T = np.arange(0.0, 1.0 + dt, dt)
    Y = np.column_stack([np.cos(2.5 * np.pi * T), 0.5 + np.cos(1.5 * np.pi * T)])
    w = DMP(2, execution_time=1.0, dt=dt, n_weights_per_dim=100).imitate(T, Y).get_weights()
    start, goal = np.array([1.0, 1.5]), np.array([0.2, 0.3])
    print("2-D imitation, new goal: |y(tau) - g| per dimension")
    for label, cls, step, int_dt in [("peer rk4", PeerDMP, "rk4", 0.001),
                                     ("peer euler", PeerDMP, "euler", 0.001),
                                     ("mp_gym rk4", DMP, "rk4", 0.001),
                                     ("reference euler int_dt=1e-6", DMP, "euler", 1e-6)]:
        dmp = cls(n_dims=2, execution_time=1.0, dt=dt, n_weights_per_dim=100, int_dt=int_dt)
        dmp.set_weights(w)
        dmp.configure(start_y=start, goal_y=goal)
        _, Yr = dmp.open_loop(run_t=1.0, step_function=step)
        print(f"  {label:30s} {np.abs(Yr[-1] - goal)}")


def fast_forward() -> None:
    """y after configure(t=0.5) and 13 steps of 0.05 s (peer threshold |1 - y| < 1e-2)."""
    print("configure(t=0.5), 13 steps: y (goal 1.0)")
    for label, cls, step, int_dt in [("peer rk4", PeerDMP, "rk4", 0.001),
                                     ("peer euler", PeerDMP, "euler", 0.001),
                                     ("mp_gym rk4", DMP, "rk4", 0.001),
                                     ("reference euler int_dt=1e-6", DMP, "euler", 1e-6)]:
        dmp = cls(n_dims=1, execution_time=1.0, dt=0.05, n_weights_per_dim=6, int_dt=int_dt)
        dmp.configure(start_y=np.array([0.0]), goal_y=np.array([1.0]))
        dmp.forcing_term.weights_ = 200 * np.random.RandomState(0).randn(1, 6)
        dmp.configure(t=0.5)
        y, yd = np.zeros(1), np.zeros(1)
        for _ in range(13):
            y, yd = dmp.step(y, yd, step_function=step)
        print(f"  {label:30s} {y[0]:.5f}")


def final_velocity() -> None:
    """Velocity at tau vs the backward difference the peer's test uses (dt = 0.01)."""
    dt = 0.01
    T = np.arange(0, 1.0 + dt, dt)
    Y = np.column_stack((np.cos(np.pi * T), -np.cos(np.pi * T)))
    print("DMPWithFinalVelocity: demanded goal_yd, velocity state at tau, backward difference")
    for label, cls in (("peer", PeerDMPFV), ("mp_gym", DMPWithFinalVelocity)):
        dmp = cls(n_dims=2, execution_time=1.0)
        dmp.imitate(T, Y)
        for goal_yd in (0.0, 1.0, 2.0):
            dmp.configure(goal_yd=np.array([goal_yd, goal_yd]))
            _, Yo = dmp.open_loop(run_t=1.0)
            dmp.t, dmp.initialized = 0.0, False
            y, yd = dmp.start_y.copy(), dmp.start_yd.copy()
            for _ in range(100):
                y, yd = dmp.step(y, yd)
            print(f"  {label:7s} {goal_yd}: state {np.round(yd, 4)}  backward difference "
                  f"{np.round((Yo[-1] - Yo[-2]) / dt, 4)}")
    print(f"  final demo acceleration pi^2 = {np.pi**2:.3f}: a dt / 2 = {np.pi**2 * dt / 2:.4f}")


def minimum_jerk_midpoint() -> None:
    """Velocity after 50 steps of a 1 s minimum-jerk movement from 0 to 1 (peer wants 1.9)."""
    print("minimum jerk from 0 to 1 in 1 s, dt = 0.01: velocity at the 50th sample (t = 0.49)")
    for name, cls in (("peer", PeerMJT), ("mp_gym", MinimumJerkTrajectory)):
        mjt = cls(3, 1.0, 0.01)
        mjt.configure(start_y=np.zeros(3), goal_y=np.ones(3))
        _, yd = mjt.n_steps_open_loop(np.zeros(3), np.zeros(3), 50)
        print(f"  {name:7s} MinimumJerkTrajectory (receding horizon) {yd[0]:.4f}")
    _, Xd, _ = generate_minimum_jerk([0.0], [1.0], 1.0, 0.01)
    print(f"  exact quintic (generate_minimum_jerk) {Xd[49, 0]:.4f}, maximum 15/8 = {15 / 8:.4f}"
          " (peer's test: 1.9 +- 0.015)")


if __name__ == "__main__":
    new_goal_after_2d_imitation()
    fast_forward()
    final_velocity()
    minimum_jerk_midpoint()
