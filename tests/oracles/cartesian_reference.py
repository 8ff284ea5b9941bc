"""Plain NumPy reference of the Cartesian and dual Cartesian DMP numerics, for clarity.

Quaternion algebra comes from pytransform3d (an independent implementation); every function
follows one equation of Ude et al. 2014 (quaternion DMP), Pastor et al. 2009 (smooth
scaling) or Gams et al. 2013 (dual coupling). The kernel parity tests compare
``policies/_cartesian_kernels.pyx`` against these.
"""

from __future__ import annotations

import math

import numpy as np
import pytransform3d.rotations as pr

from oracles.dmp_reference import basis, forcing, phase


def orientation_error(g, q):
    """Log(g ⊗ q̄), the rotation vector taking the short way (Ude et al. 2014, eq. 17)."""
    return pr.compact_axis_angle_from_quaternion(pr.concatenate_quaternions(g, pr.q_conj(q)))


def integrate_quaternion(q, omega, h):
    """q ← Exp(h ω) ⊗ q."""
    q = pr.concatenate_quaternions(pr.quaternion_from_compact_axis_angle(h * omega), q)
    return q / np.linalg.norm(q)


class Params:
    """Meta-parameters of a pose DMP with ``n_arms`` arms (velocity layout for gains)."""

    def __init__(self, n_arms, weights, start_y, goal_y, tau, alpha_y, beta_y,
                 smooth_scaling=False, p_gain=0.0):
        self.n_arms = n_arms
        self.weights = weights
        self.start_y = start_y
        self.goal_y = goal_y
        self.tau = tau
        self.alpha_y = alpha_y
        self.beta_y = beta_y
        self.smooth_scaling = smooth_scaling
        self.p_gain = p_gain
        self.alpha_z = -math.log(0.01)
        self.centers, self.widths = basis(weights.shape[1], self.alpha_z)

    def f(self, t):
        return forcing(phase(t, self.alpha_z, self.tau), self.weights, self.centers, self.widths)

    def error(self, arm, y, part, goal=None):
        """Goal error of one arm: g - p for positions, Log(g ⊗ q̄) for orientations."""
        goal = self.goal_y if goal is None else goal
        p = 7 * arm
        if part == "position":
            return goal[p:p + 3] - y[p:p + 3]
        return orientation_error(goal[p + 3:p + 7], y[p + 3:p + 7])

    def acceleration(self, v, error, vel, z, f, cdd, tdd):
        """τ² ÿ = α (β e − τ ẏ − [β (g − y0) z]) + f + C̈ + tracking, for dimensions v."""
        inner = self.beta_y[v] * error - self.tau * vel
        if self.smooth_scaling:
            arm, part = divmod(v.start, 6)
            kind = "position" if part == 0 else "orientation"
            inner = inner - self.beta_y[v] * self.error(arm, self.start_y, kind) * z
        return (self.alpha_y[v] * inner + f[v] + cdd[v] + tdd[v]) / self.tau**2


def tracking_error(params, y_prev, last_y):
    """p-gain times the tracking error: positions y − y_meas, orientations Log(q ⊗ q̄_meas)."""
    e = np.zeros(6 * params.n_arms)
    for arm in range(params.n_arms):
        p, v = 7 * arm, 6 * arm
        e[v:v + 3] = y_prev[p:p + 3] - last_y[p:p + 3]
        e[v + 3:v + 6] = orientation_error(y_prev[p + 3:p + 7], last_y[p + 3:p + 7])
    return params.p_gain * e


def substeps(t0, t1, int_dt):
    """Sub-step lengths: int_dt, the last one shorter so that they end at t1."""
    n = max(1, math.ceil((t1 - t0) / int_dt - 1e-9))
    return [int_dt] * (n - 1) + [(t1 - t0) - (n - 1) * int_dt]


def euler_step(params, t0, t1, int_dt, y, yd, coupling=None, terr=None):
    """Semi-implicit Euler of all arms; coupling(t, y, yd) once per sub-step at its start."""
    y, yd = y.copy(), yd.copy()
    n = 6 * params.n_arms
    terr = np.zeros(n) if terr is None else terr
    t = t0
    for h in substeps(t0, t1, int_dt):
        cd, cdd = coupling(t, y, yd) if coupling is not None else (np.zeros(n), np.zeros(n))
        t_end = t + h
        z = phase(t_end, params.alpha_z, params.tau)
        f = params.f(t_end)
        for arm in range(params.n_arms):
            p, pv, ov = 7 * arm, slice(6 * arm, 6 * arm + 3), slice(6 * arm + 3, 6 * arm + 6)
            yd[pv] += h * params.acceleration(pv, params.error(arm, y, "position"), yd[pv], z, f,
                                              cdd, terr / h) + cd[pv] / params.tau
            y[p:p + 3] += h * yd[pv]
            yd[ov] += h * params.acceleration(ov, params.error(arm, y, "orientation"), yd[ov],
                                              z, f, cdd, terr / h) + cd[ov] / params.tau
            y[p + 3:p + 7] = integrate_quaternion(y[p + 3:p + 7], yd[ov], h)
        t = t_end
    return y, yd


def rk4_positions_step(params, t0, t1, int_dt, y, yd, coupling=None, terr=None):
    """Dual "rk4": positions one RK4 step, orientations Euler; coupling held from t0."""
    y, yd = y.copy(), yd.copy()
    n = 6 * params.n_arms
    terr = np.zeros(n) if terr is None else terr
    cd, cdd = coupling(t0, y, yd) if coupling is not None else (np.zeros(n), np.zeros(n))
    h = t1 - t0
    pos = [slice(6 * a, 6 * a + 3) for a in range(params.n_arms)]

    def accel(t, P, V):
        z = phase(t, params.alpha_z, params.tau)
        f = params.f(t)
        out = np.zeros(n)
        for arm, pv in enumerate(pos):
            out[pv] = params.acceleration(pv, params.goal_y[7 * arm:7 * arm + 3] - P[pv], V[pv],
                                          z, f, cdd, terr / h)
        return out

    P = np.zeros(n)
    V = yd.copy()
    for arm, pv in enumerate(pos):
        P[pv] = y[7 * arm:7 * arm + 3]
    k1 = accel(t0, P, V)
    k2 = accel(t0 + h / 2, P + h / 2 * V, V + h / 2 * k1)
    k3 = accel(t0 + h / 2, P + h / 2 * V + h**2 / 4 * k1, V + h / 2 * k2)
    k4 = accel(t1, P + h * V + h**2 / 2 * k2, V + h * k3)
    P_new = P + h * V + h**2 / 6 * (k1 + k2 + k3)
    V_new = V + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4) + cd / params.tau
    for arm, pv in enumerate(pos):
        y[7 * arm:7 * arm + 3] = P_new[pv]
        yd[pv] = V_new[pv]
    t = t0
    for hs in substeps(t0, t1, int_dt):
        t_end = t + hs
        z = phase(t_end, params.alpha_z, params.tau)
        f = params.f(t_end)
        for arm in range(params.n_arms):
            p, ov = 7 * arm, slice(6 * arm + 3, 6 * arm + 6)
            yd[ov] += hs * params.acceleration(ov, params.error(arm, y, "orientation"), yd[ov],
                                               z, f, cdd, terr / hs) + cd[ov] / params.tau
            y[p + 3:p + 7] = integrate_quaternion(y[p + 3:p + 7], yd[ov], hs)
        t = t_end
    return y, yd


# --- dual couplings (Gams et al. 2013) ------------------------------------------------------


def transform(pose):
    A = np.eye(4)
    A[:3, :3] = pr.matrix_from_quaternion(pose[3:])
    A[:3, 3] = pose[:3]
    return A


def distance_coupling(y, desired, lf, k, c1, c2):
    d = y[:3] - y[7:10]
    F = k * (abs(desired) * d / np.linalg.norm(d) - d)
    cd, cdd = np.zeros(12), np.zeros(12)
    cd[:3], cd[6:9] = c1 * lf[0] * F, -c1 * lf[1] * F
    cdd[:3], cdd[6:9] = c2 * lf[0] * F, -c2 * lf[1] * F
    return cd, cdd


def pose_coupling(y, yd, desired_pose, lf, k, c1, c2, couple_position=True,
                  couple_orientation=True):
    """Spring-damper on the right-in-left pose; errors rotated into the base frame."""
    left, right = transform(y[:7]), transform(y[7:])
    rel = np.linalg.inv(left) @ right
    R_left = left[:3, :3]
    damping = 2.0 * math.sqrt(k * c2)
    e_p = desired_pose[:3] - rel[:3, 3]
    e_o = orientation_error(desired_pose[3:], pr.quaternion_from_matrix(rel[:3, :3]))
    cd, cdd = np.zeros(12), np.zeros(12)
    for on, e, sl in ((couple_position, e_p, 0), (couple_orientation, e_o, 3)):
        if not on:
            continue
        F = R_left @ (-k * e)
        cd[sl:sl + 3] = lf[0] * c1 * F
        cd[6 + sl:9 + sl] = -lf[1] * c1 * F
        cdd[sl:sl + 3] = lf[0] * (c2 * F - damping * yd[sl:sl + 3])
        cdd[6 + sl:9 + sl] = lf[1] * (-c2 * F - damping * yd[6 + sl:9 + sl])
    return cd, cdd


def interpolate_pose(T, P, t):
    """Relative pose at t: positions linear, orientation slerp, held outside [T0, Tn]."""
    if t <= T[0]:
        return P[0].copy()
    if t >= T[-1]:
        return P[-1].copy()
    i = np.searchsorted(T, t, side="right") - 1
    u = (t - T[i]) / (T[i + 1] - T[i])
    q = pr.quaternion_slerp(P[i, 3:], P[i + 1, 3:], u, shortest_path=True)
    return np.hstack(((1 - u) * P[i, :3] + u * P[i + 1, :3], q))
