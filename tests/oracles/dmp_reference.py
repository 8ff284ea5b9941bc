"""Plain NumPy reference of the DMP numerics, written for clarity, not speed.

Each function follows one equation of the papers cited in ``policies/_dmp.py``; the parity
tests compare the compiled kernel against these over many random inputs.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
from scipy.spatial.transform import Rotation


def phase(t, alpha_z, tau):
    """z(t) = exp(-alpha_z t / tau)."""
    return math.exp(-alpha_z * t / tau)


def basis(n_weights, alpha_z, overlap=0.8):
    """Centres at the phases of equally spaced times; width so that psi_i(c_{i+1}) = overlap."""
    centers = np.array([math.exp(-alpha_z * i / (n_weights - 1)) for i in range(n_weights)])
    widths = np.empty(n_weights)
    for i in range(n_weights - 1):
        widths[i] = -math.log(overlap) / (centers[i + 1] - centers[i]) ** 2
    widths[-1] = widths[-2]
    return centers, widths


def forcing(z, weights, centers, widths):
    """f(z) = z * sum_i w_i psi_i(z) / sum_i psi_i(z)."""
    psi = np.array([math.exp(-h * (z - c) ** 2) for c, h in zip(centers, widths, strict=True)])
    return z * (weights @ psi) / psi.sum()


def quintic(coefficients, t, tau):
    """Moving goal and its derivatives; the final goal at rest after tau."""
    if t > tau * (1.0 + 1e-9):  # the margin absorbs round-off of accumulated step times
        g = sum(coefficients[k] * tau**k for k in range(6))
        return g, np.zeros_like(g), np.zeros_like(g)
    g = sum(coefficients[k] * t**k for k in range(6))
    gd = sum(k * coefficients[k] * t ** (k - 1) for k in range(1, 6))
    gdd = sum(k * (k - 1) * coefficients[k] * t ** (k - 2) for k in range(2, 6))
    return g, gd, gdd


def acceleration(p, t, y, yd, cdd, tdd):
    """tau^2 ydd = alpha (beta (g - y) + tau (gd - yd) - [beta (g - y0) z]) + f + C + T
    [+ tau^2 gdd] (moving goal)."""
    tau = p["tau"]
    z = phase(t, p["alpha_z"], tau)
    f = forcing(z, p["weights"], p["centers"], p["widths"])
    if p.get("goal_poly") is not None:
        g, gd, gdd = quintic(p["goal_poly"], t, tau)
    else:
        g, gd, gdd = p["goal_y"], 0.0, 0.0
    inner = p["beta_y"] * (g - y) + tau * (gd - yd)
    if p.get("smooth_scaling"):
        inner = inner - p["beta_y"] * (p["goal_y"] - p["start_y"]) * z
    return (p["alpha_y"] * inner + f + cdd + tdd) / tau**2 + gdd


def euler_step(p, t0, t1, y, yd, coupling=None, tracking_error=None):
    """Semi-implicit Euler sub-steps of int_dt; phase at the end of each sub-step."""
    y, yd = y.copy(), yd.copy()
    n_sub = max(1, math.ceil((t1 - t0) / p["int_dt"] - 1e-9))
    for s in range(n_sub):
        h = p["int_dt"] if s < n_sub - 1 else (t1 - t0) - (n_sub - 1) * p["int_dt"]
        t = t0 + s * p["int_dt"] + h
        cdd = coupling(y, yd)[1] if coupling else np.zeros_like(y)
        tdd = p["p_gain"] * tracking_error / h if tracking_error is not None else 0.0
        yd = yd + h * acceleration(p, t, y, yd, cdd, tdd)
        y = y + h * yd
        if coupling:
            yd = yd + coupling(y, yd)[0] / p["tau"]
    return y, yd


def rk4_step(p, t0, t1, y, yd, coupling=None, tracking_error=None):
    """Classical RK4 on (y, yd) with stage times t0, t0 + h/2, t0 + h/2, t1."""
    h = t1 - t0
    tdd = p["p_gain"] * tracking_error / h if tracking_error is not None else 0.0

    def f(t, yy, vv):
        cdd = coupling(yy, vv)[1] if coupling else np.zeros_like(yy)
        return vv, acceleration(p, t, yy, vv, cdd, tdd)

    k1y, k1v = f(t0, y, yd)
    k2y, k2v = f(t0 + h / 2, y + h / 2 * k1y, yd + h / 2 * k1v)
    k3y, k3v = f(t0 + h / 2, y + h / 2 * k2y, yd + h / 2 * k2v)
    k4y, k4v = f(t1, y + h * k3y, yd + h * k3v)
    y = y + h / 6 * (k1y + 2 * k2y + 2 * k3y + k4y)
    yd = yd + h / 6 * (k1v + 2 * k2v + 2 * k3v + k4v)
    if coupling:
        yd = yd + coupling(y, yd)[0] / p["tau"]
    return y, yd


def open_loop(p, T, integrator, coupling=None):
    """Positions at the times T starting from start_y, start_yd."""
    step = rk4_step if integrator == "rk4" else euler_step
    y, yd = p["start_y"].copy(), p["start_yd"].copy()
    Y = [y]
    for t0, t1 in itertools.pairwise(T):
        y, yd = step(p, t0, t1, y, yd, coupling)
        Y.append(y)
    return np.array(Y)


def obstacle_acceleration(y, yd, obstacle, gamma, beta):
    """C = gamma R yd theta exp(-beta theta), R: 90 degrees about (o - y) x yd (2-D or 3-D)."""
    n = y.shape[0]
    diff = obstacle - y
    theta = math.acos(np.clip(diff @ yd / (np.linalg.norm(diff) * np.linalg.norm(yd) + 1e-10),
                              -1.0, 1.0))
    d3 = np.append(diff, 0.0) if n == 2 else diff
    v3 = np.append(yd, 0.0) if n == 2 else yd
    axis = np.cross(d3, v3)
    norm = np.linalg.norm(axis)
    R = np.eye(3) if norm == 0.0 else Rotation.from_rotvec(0.5 * math.pi * axis / norm).as_matrix()
    return gamma * (R @ v3)[:n] * theta * math.exp(-beta * theta)
