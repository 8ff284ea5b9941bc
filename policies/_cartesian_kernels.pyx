# Compiled kernels of the Cartesian DMP (one arm) and the dual-arm Cartesian DMP.
#
# State layout per arm: y = (x, y, z, qw, qx, qy, qz), yd = (vx, vy, vz, wx, wy, wz); the dual
# DMP stacks [left, right]. The Python classes (policies/_cartesian_dmp.py,
# policies/_dual_cartesian_dmp.py) validate everything and own the arrays; the kernel keeps
# pointers and only computes. Equations and papers are documented there: Ude et al. 2014
# (quaternion DMP), Pastor et al. 2009 (smooth scaling), Gams et al. 2013 (dual coupling).
import numpy as np
cimport numpy as cnp
from libc.math cimport ceil, fabs, sqrt, isfinite, NAN
from libc.stdlib cimport malloc, free
from libc.string cimport memcpy, memset

from _dmp_core cimport (
    DMPParams, Workspace, coupling_fn, forcing_term, integrate, phase_of, workspace_bind,
    workspace_size,
)
from _quaternion cimport (
    q_conj, q_error, q_exp, q_integrate, q_log, q_mul, q_mul_conj, q_norm, q_normalize_checked,
    q_rotate, q_rotate_inverse, q_slerp,
)

cnp.import_array()

EULER = 0
RK4 = 1
# built-in dual couplings (kind codes of ``_kernel_spec``; 1 = Python callback)
COUPLING_NONE = 0
COUPLING_PYTHON = 1
COUPLING_DUAL_DISTANCE = 10
COUPLING_DUAL_POSE = 11
COUPLING_DUAL_TRAJECTORY = 12
# status codes of step (0 ok, 1 callback error, 2 non-finite state as in the DMP core)
STATUS_BAD_QUATERNION = 3
STATUS_BAD_INPUT = 4
cdef double UNIT_TOLERANCE = 1e-6

ctypedef int (*pose_coupling_fn)(void* ctx, double t, const double* y, const double* yd,
                                 double* cd, double* cdd) noexcept nogil


# --- quaternion helpers exposed for the parity tests -------------------------------------------

def quaternion_product(const double[::1] p, const double[::1] q):
    out = np.empty(4)
    cdef double[::1] o = out
    q_mul(&p[0], &q[0], &o[0])
    return out


def quaternion_conjugate(const double[::1] q):
    out = np.empty(4)
    cdef double[::1] o = out
    q_conj(&q[0], &o[0])
    return out


def quaternion_log(const double[::1] q):
    out = np.empty(3)
    cdef double[::1] o = out
    q_log(&q[0], &o[0])
    return out


def quaternion_exp(const double[::1] r):
    out = np.empty(4)
    cdef double[::1] o = out
    q_exp(&r[0], &o[0])
    return out


def quaternion_error(const double[::1] g, const double[::1] q):
    out = np.empty(3)
    cdef double[::1] o = out
    q_error(&g[0], &q[0], &o[0])
    return out


def quaternion_rotate(const double[::1] q, const double[::1] v):
    out = np.empty(3)
    cdef double[::1] o = out
    q_rotate(&q[0], &v[0], &o[0])
    return out


def quaternion_slerp(const double[::1] q0, const double[::1] q1, double u):
    out = np.empty(4)
    cdef double[::1] o = out
    q_slerp(&q0[0], &q1[0], u, &o[0])
    return out


def quaternion_normalize_checked(const double[::1] q, double tolerance):
    """Returns (status, normalised copy); status 1 means rejected (copy untouched)."""
    out = np.array(q)
    cdef double[::1] o = out
    return q_normalize_checked(&o[0], tolerance), out


# --- built-in dual couplings (Gams et al. 2013) ------------------------------------------------

cdef int coupling_dual_distance(void* ctx, double t, const double* y, const double* yd,
                                double* cd, double* cdd) noexcept nogil:
    # params: desired distance, lf0, lf1, k, c1, c2. Spring on the distance of the positions
    cdef const double* q = <const double*>ctx
    cdef double actual[3]
    cdef double norm, f12
    cdef Py_ssize_t i
    for i in range(3):
        actual[i] = y[i] - y[7 + i]
    norm = sqrt(actual[0] * actual[0] + actual[1] * actual[1] + actual[2] * actual[2])
    if norm == 0.0:
        return 0  # coincident positions: no direction to push along
    for i in range(3):
        f12 = q[3] * (q[0] * actual[i] / norm - actual[i])
        cd[i] = q[4] * f12 * q[1]
        cd[6 + i] = -q[4] * f12 * q[2]
        cdd[i] = q[5] * f12 * q[1]
        cdd[6 + i] = -q[5] * f12 * q[2]
    return 0


cdef inline void _relative_quaternion(const double* q_left, const double* q_right,
                                      double* out) noexcept nogil:
    # conj(q_left) (x) q_right: orientation of the right frame in the left frame
    cdef double c[4]
    q_conj(q_left, c)
    q_mul(c, q_right, out)


cdef inline void pose_spring(const double* q, const double* desired, const double* y,
                             const double* yd, double* cd, double* cdd) noexcept nogil:
    # q: lf0, lf1, couple_position, couple_orientation, k, c1, c2; desired: right-in-left
    # pose (7). Errors are expressed in the left frame and rotated into the base frame.
    cdef double rel_p[3]
    cdef double diff[3]
    cdef double rel_q[4]
    cdef double e[3]
    cdef double f[3]
    cdef double k = q[4], c1 = q[5], c2 = q[6]
    cdef double damping = 2.0 * sqrt(k * c2)
    cdef Py_ssize_t i
    for i in range(3):
        diff[i] = y[7 + i] - y[i]
    q_rotate_inverse(y + 3, diff, rel_p)
    if q[2] != 0.0:
        for i in range(3):
            e[i] = -k * (desired[i] - rel_p[i])  # F12 in the left frame; F21 = -F12
        q_rotate(y + 3, e, f)
        for i in range(3):
            cd[i] = q[0] * c1 * f[i]
            cd[6 + i] = -q[1] * c1 * f[i]
            cdd[i] = q[0] * (c2 * f[i] - damping * yd[i])
            cdd[6 + i] = q[1] * (-c2 * f[i] - damping * yd[6 + i])
    if q[3] != 0.0:
        _relative_quaternion(y + 3, y + 10, rel_q)
        q_error(desired + 3, rel_q, e)
        for i in range(3):
            e[i] = -k * e[i]
        q_rotate(y + 3, e, f)
        for i in range(3):
            cd[3 + i] = q[0] * c1 * f[i]
            cd[9 + i] = -q[1] * c1 * f[i]
            cdd[3 + i] = q[0] * (c2 * f[i] - damping * yd[3 + i])
            cdd[9 + i] = q[1] * (-c2 * f[i] - damping * yd[9 + i])


cdef int coupling_dual_pose(void* ctx, double t, const double* y, const double* yd,
                            double* cd, double* cdd) noexcept nogil:
    # params: gains (7, see pose_spring), desired right-in-left pose (7)
    cdef const double* q = <const double*>ctx
    pose_spring(q, q + 7, y, yd, cd, cdd)
    return 0


cdef int coupling_dual_trajectory(void* ctx, double t, const double* y, const double* yd,
                                  double* cd, double* cdd) noexcept nogil:
    # params: gains (7), offset position (3), offset quaternion (4), n, T (n), poses (n, 7).
    # The desired relative pose is interpolated at the primitive's time t (position linear,
    # orientation slerp), held constant outside [T0, T_{n-1}].
    cdef const double* q = <const double*>ctx
    cdef Py_ssize_t n = <Py_ssize_t>q[14]
    cdef const double* T = q + 15
    cdef const double* P = T + n
    cdef double desired[7]
    cdef double rotated[4]
    cdef Py_ssize_t lo = 0, hi = n - 1, mid, i
    cdef double u
    if t <= T[0]:
        memcpy(desired, P, 7 * sizeof(double))
    elif t >= T[n - 1]:
        memcpy(desired, P + 7 * (n - 1), 7 * sizeof(double))
    else:
        while hi - lo > 1:
            mid = (lo + hi) // 2
            if T[mid] <= t:
                lo = mid
            else:
                hi = mid
        u = (t - T[lo]) / (T[hi] - T[lo])
        for i in range(3):
            desired[i] = (1.0 - u) * P[7 * lo + i] + u * P[7 * hi + i]
        q_slerp(P + 7 * lo + 3, P + 7 * hi + 3, u, desired + 3)
    for i in range(3):
        desired[i] += q[7 + i]
    q_mul(desired + 3, q + 10, rotated)
    memcpy(desired + 3, rotated, 4 * sizeof(double))
    pose_spring(q, desired, y, yd, cd, cdd)
    return 0


cdef pose_coupling_fn builtin_pose_coupling(int kind) noexcept nogil:
    if kind == 10:
        return coupling_dual_distance
    if kind == 11:
        return coupling_dual_pose
    if kind == 12:
        return coupling_dual_trajectory
    return NULL


def evaluate_dual_coupling(int kind, const double[::1] params, const double[::1] y,
                           const double[::1] yd, double t=0.0):
    """Evaluate a built-in dual coupling once (used by the classes' ``coupling``)."""
    cdef pose_coupling_fn fn = builtin_pose_coupling(kind)
    if fn == NULL:
        raise ValueError(f"unknown built-in dual coupling kind {kind}")
    cd = np.zeros(12)
    cdd = np.zeros(12)
    cdef double[::1] a = cd
    cdef double[::1] b = cdd
    fn(<void*>&params[0], t, &y[0], &yd[0], &a[0], &b[0])
    return cd, cdd


# --- Python coupling callbacks (the slow path) ---------------------------------------------

cdef class _PythonCoupling:
    """Adapter calling ``coupling(y, yd)`` of a user object from inside the integrator."""
    cdef object coupling
    cdef object y
    cdef object yd
    cdef double[::1] y_view
    cdef double[::1] yd_view
    cdef Py_ssize_t n_out
    cdef object error

    def __cinit__(self, object coupling, Py_ssize_t n_y, Py_ssize_t n_yd, Py_ssize_t n_out):
        self.coupling = coupling
        self.y = np.empty(n_y)
        self.yd = np.empty(n_yd)
        self.y_view = self.y
        self.yd_view = self.yd
        self.n_out = n_out
        self.error = None


cdef int _call_python(_PythonCoupling adapter, const double* y, const double* yd,
                      double* cd, double* cdd) noexcept:
    cdef Py_ssize_t i, n = adapter.n_out
    cdef const double[::1] a
    cdef const double[::1] b
    try:
        memcpy(&adapter.y_view[0], y, adapter.y_view.shape[0] * sizeof(double))
        memcpy(&adapter.yd_view[0], yd, adapter.yd_view.shape[0] * sizeof(double))
        result = adapter.coupling.coupling(adapter.y.copy(), adapter.yd.copy())
        a = np.ascontiguousarray(np.broadcast_to(np.asarray(result[0], dtype=np.float64), (n,)))
        b = np.ascontiguousarray(np.broadcast_to(np.asarray(result[1], dtype=np.float64), (n,)))
        for i in range(n):
            cd[i] = a[i]
            cdd[i] = b[i]
        return 0
    except BaseException as exc:
        adapter.error = exc
        return 1


cdef int python_position_coupling(void* ctx, Py_ssize_t n, const double* y, const double* yd,
                                  double* cd, double* cdd) noexcept nogil:
    with gil:
        return _call_python(<_PythonCoupling>ctx, y, yd, cd, cdd)


cdef int python_pose_coupling(void* ctx, double t, const double* y, const double* yd,
                              double* cd, double* cdd) noexcept nogil:
    with gil:
        return _call_python(<_PythonCoupling>ctx, y, yd, cd, cdd)


# --- integrators ----------------------------------------------------------------------------

cdef struct PoseParams:
    Py_ssize_t n_arms
    Py_ssize_t n_weights
    double tau
    double alpha_z
    double p_gain
    bint smooth_scaling
    const double* alpha_y      # (6 n_arms,) velocity layout
    const double* beta_y
    const double* centers
    const double* widths
    const double* weights      # (6 n_arms, n_weights) row-major
    const double* start_y      # (7 n_arms,)
    const double* goal_y


cdef struct PoseWork:
    double* activations        # (n_weights,)
    double* f                  # (3, 6 n_arms) forcing term at up to three stage times
    double* cd                 # (6 n_arms,)
    double* cdd                # (6 n_arms,)
    double* tdd                # (6 n_arms,) p-gain tracking term of the current sub-step
    double* terr               # (6 n_arms,) p-gain times the tracking error of the step
    double* smoothing          # (6 n_arms,) beta (g - y0) per velocity dimension
    double* k                  # (4, 6 n_arms) RK4 accelerations
    double* ys                 # (6 n_arms,) stage positions
    double* yds                # (6 n_arms,) stage velocities


cdef inline Py_ssize_t pose_work_size(Py_ssize_t n_arms, Py_ssize_t m) noexcept nogil:
    return m + 3 * 6 * n_arms + 5 * 6 * n_arms + 4 * 6 * n_arms + 2 * 6 * n_arms


cdef inline void pose_work_bind(PoseWork* w, double* mem, Py_ssize_t n_arms,
                                Py_ssize_t m) noexcept nogil:
    cdef Py_ssize_t n = 6 * n_arms
    w.activations = mem
    mem += m
    w.f = mem
    mem += 3 * n
    w.cd = mem
    mem += n
    w.cdd = mem
    mem += n
    w.tdd = mem
    mem += n
    w.terr = mem
    mem += n
    w.smoothing = mem
    mem += n
    w.k = mem
    mem += 4 * n
    w.ys = mem
    mem += n
    w.yds = mem


cdef inline void prepare_step(const PoseParams* p, const double* y, const double* last_y,
                              PoseWork* w) noexcept nogil:
    # smooth-scaling offsets (Pastor 2009) and p-gain tracking accelerations of one step
    cdef Py_ssize_t a, i, pv, po, vv
    cdef double e[3]
    cdef double d[4]
    for a in range(p.n_arms):
        pv = 7 * a
        vv = 6 * a
        for i in range(3):
            w.smoothing[vv + i] = p.beta_y[vv + i] * (p.goal_y[pv + i] - p.start_y[pv + i])
        q_error(p.goal_y + pv + 3, p.start_y + pv + 3, e)
        for i in range(3):
            w.smoothing[vv + 3 + i] = p.beta_y[vv + 3 + i] * e[i]
        if last_y != NULL and p.p_gain != 0.0:
            for i in range(3):
                w.terr[vv + i] = p.p_gain * (y[pv + i] - last_y[pv + i])
            q_mul_conj(y + pv + 3, last_y + pv + 3, d)
            q_log(d, e)
            for i in range(3):
                w.terr[vv + 3 + i] = p.p_gain * e[i]
        else:
            for i in range(6):
                w.terr[vv + i] = 0.0


cdef inline void tracking(const PoseParams* p, double h, PoseWork* w) noexcept nogil:
    # p-gain term as an acceleration over the current (sub-)step h
    cdef Py_ssize_t v
    for v in range(6 * p.n_arms):
        w.tdd[v] = w.terr[v] / h


cdef inline void eval_forcing(const PoseParams* p, double t, Py_ssize_t slot,
                              PoseWork* w) noexcept nogil:
    forcing_term(phase_of(t, p.alpha_z, p.tau), 6 * p.n_arms, p.n_weights, p.weights,
                 p.centers, p.widths, w.activations, w.f + slot * 6 * p.n_arms)


cdef inline double transformation(const PoseParams* p, Py_ssize_t v, double error, double vel,
                                  double z, const double* f, const PoseWork* w) noexcept nogil:
    # acceleration of velocity dimension v: (alpha (beta e - tau v - [s z]) + f + C + T) / tau^2
    cdef double inner = p.beta_y[v] * error - p.tau * vel
    if p.smooth_scaling:
        inner = inner - w.smoothing[v] * z
    return (p.alpha_y[v] * inner + f[v] + w.cdd[v] + w.tdd[v]) / (p.tau * p.tau)


cdef inline void orientation_substep(const PoseParams* p, Py_ssize_t arm, double z,
                                     const double* f, double h, double* y, double* yd,
                                     const PoseWork* w) noexcept nogil:
    # semi-implicit Euler on the sphere: omega += h omega_dot + cd / tau; q <- Exp(h omega) q
    cdef Py_ssize_t i, v = 6 * arm + 3
    cdef double e[3]
    q_error(p.goal_y + 7 * arm + 3, y + 7 * arm + 3, e)
    for i in range(3):
        yd[v + i] += h * transformation(p, v + i, e[i], yd[v + i], z, f, w) + w.cd[v + i] / p.tau
    q_integrate(y + 7 * arm + 3, yd + v, h)


cdef inline int substeps(double span, double int_dt) noexcept nogil:
    cdef int n = <int>ceil(span / int_dt - 1e-9)
    return n if n >= 1 else 1


cdef inline int pose_euler_step(const PoseParams* p, double t0, double t1, double int_dt,
                                double* y, double* yd, pose_coupling_fn fn, void* ctx,
                                PoseWork* w) noexcept nogil:
    # all arms, positions and orientations, in sub-steps of int_dt; the coupling is evaluated
    # once per sub-step on the full state at its start, the phase at its end
    cdef Py_ssize_t a, i, v
    cdef int s, n_sub = substeps(t1 - t0, int_dt)
    cdef Py_ssize_t n = 6 * p.n_arms
    cdef double h, t, z
    for s in range(n_sub):
        h = int_dt if s < n_sub - 1 else (t1 - t0) - (n_sub - 1) * int_dt
        t = t0 + s * int_dt
        memset(w.cd, 0, n * sizeof(double))
        memset(w.cdd, 0, n * sizeof(double))
        if fn != NULL and fn(ctx, t, y, yd, w.cd, w.cdd):
            return 1
        tracking(p, h, w)
        z = phase_of(t + h, p.alpha_z, p.tau)
        eval_forcing(p, t + h, 0, w)
        for a in range(p.n_arms):
            for i in range(3):
                v = 6 * a + i
                yd[v] += (h * transformation(p, v, p.goal_y[7 * a + i] - y[7 * a + i], yd[v],
                                             z, w.f, w) + w.cd[v] / p.tau)
                y[7 * a + i] += h * yd[v]
            orientation_substep(p, a, z, w.f, h, y, yd, w)
    return 0


cdef inline void position_accelerations(const PoseParams* p, Py_ssize_t slot, double z,
                                        const double* ys, const double* yds, double* k,
                                        const PoseWork* w) noexcept nogil:
    # ys, yds, k in velocity layout (position entries only)
    cdef Py_ssize_t a, i, v
    for a in range(p.n_arms):
        for i in range(3):
            v = 6 * a + i
            k[v] = transformation(p, v, p.goal_y[7 * a + i] - ys[v], yds[v], z,
                                  w.f + slot * 6 * p.n_arms, w)


cdef inline int pose_rk4_step(const PoseParams* p, double t0, double t1, double int_dt,
                              double* y, double* yd, pose_coupling_fn fn, void* ctx,
                              PoseWork* w) noexcept nogil:
    # positions: one classical RK4 step over [t0, t1]; orientations: Euler sub-steps of
    # int_dt; the coupling is evaluated once at t0 and held over the step
    cdef Py_ssize_t a, i, v, n = 6 * p.n_arms
    cdef double h = t1 - t0, h2 = 0.5 * (t1 - t0), hs, t, z
    cdef double z0 = phase_of(t0, p.alpha_z, p.tau)
    cdef double zm = phase_of(t0 + h2, p.alpha_z, p.tau)
    cdef double z1 = phase_of(t1, p.alpha_z, p.tau)
    cdef double* k0 = w.k
    cdef double* k1 = w.k + n
    cdef double* k2 = w.k + 2 * n
    cdef double* k3 = w.k + 3 * n
    cdef int s, n_sub
    memset(w.cd, 0, n * sizeof(double))
    memset(w.cdd, 0, n * sizeof(double))
    if fn != NULL and fn(ctx, t0, y, yd, w.cd, w.cdd):
        return 1
    tracking(p, h, w)
    eval_forcing(p, t0, 0, w)
    eval_forcing(p, t0 + h2, 1, w)
    eval_forcing(p, t1, 2, w)
    for a in range(p.n_arms):
        for i in range(3):
            w.ys[6 * a + i] = y[7 * a + i]
            w.yds[6 * a + i] = yd[6 * a + i]
    position_accelerations(p, 0, z0, w.ys, w.yds, k0, w)
    for a in range(p.n_arms):
        for i in range(3):
            v = 6 * a + i
            w.ys[v] = y[7 * a + i] + h2 * yd[v]
            w.yds[v] = yd[v] + h2 * k0[v]
    position_accelerations(p, 1, zm, w.ys, w.yds, k1, w)
    for a in range(p.n_arms):
        for i in range(3):
            v = 6 * a + i
            w.ys[v] = y[7 * a + i] + h2 * (yd[v] + h2 * k0[v])
            w.yds[v] = yd[v] + h2 * k1[v]
    position_accelerations(p, 1, zm, w.ys, w.yds, k2, w)
    for a in range(p.n_arms):
        for i in range(3):
            v = 6 * a + i
            w.ys[v] = y[7 * a + i] + h * (yd[v] + h2 * k1[v])
            w.yds[v] = yd[v] + h * k2[v]
    position_accelerations(p, 2, z1, w.ys, w.yds, k3, w)
    for a in range(p.n_arms):
        for i in range(3):
            v = 6 * a + i
            y[7 * a + i] += h * (yd[v] + h / 6.0 * (k0[v] + k1[v] + k2[v]))
            yd[v] += h / 6.0 * (k0[v] + 2.0 * k1[v] + 2.0 * k2[v] + k3[v]) + w.cd[v] / p.tau
    n_sub = substeps(h, int_dt)
    for s in range(n_sub):
        hs = int_dt if s < n_sub - 1 else h - (n_sub - 1) * int_dt
        t = t0 + s * int_dt + hs
        tracking(p, hs, w)
        z = phase_of(t, p.alpha_z, p.tau)
        eval_forcing(p, t, 0, w)
        for a in range(p.n_arms):
            orientation_substep(p, a, z, w.f, hs, y, yd, w)
    return 0


cdef inline int orientation_euler(const PoseParams* p, double t0, double t1, double int_dt,
                                  double* y, double* yd, PoseWork* w) noexcept nogil:
    # orientation of a single-arm Cartesian DMP (no coupling: terms act on the position)
    cdef int s, n_sub = substeps(t1 - t0, int_dt)
    cdef double h, t, z
    memset(w.cd, 0, 6 * sizeof(double))
    memset(w.cdd, 0, 6 * sizeof(double))
    memset(w.tdd, 0, 6 * sizeof(double))
    for s in range(n_sub):
        h = int_dt if s < n_sub - 1 else (t1 - t0) - (n_sub - 1) * int_dt
        t = t0 + s * int_dt + h
        z = phase_of(t, p.alpha_z, p.tau)
        # forcing term of the three orientation rows only (the position core has its own)
        forcing_term(z, 3, p.n_weights, p.weights + 3 * p.n_weights, p.centers, p.widths,
                     w.activations, w.f + 3)
        orientation_substep(p, 0, z, w.f, h, y, yd, w)
    return 0


cdef inline int finite_state(const PoseParams* p, const double* y,
                             const double* yd) noexcept nogil:
    cdef Py_ssize_t i
    for i in range(7 * p.n_arms):
        if not isfinite(y[i]):
            return 0
    for i in range(6 * p.n_arms):
        if not isfinite(yd[i]):
            return 0
    return 1


cdef struct Integrator:
    # everything one rollout needs; copied per member by the batch rollout
    PoseParams p
    DMPParams pos              # position part of a single-arm DMP (the shared DMP core)


cdef inline int pose_step(Integrator* it, int integrator, double t0, double t1, double int_dt,
                          double* y, double* yd, coupling_fn pos_fn, pose_coupling_fn fn,
                          void* ctx, PoseWork* w, Workspace* cw) noexcept nogil:
    # one step of either primitive; status 0 ok, 1 callback error, 2 non-finite
    cdef int status
    if it.p.n_arms == 1:
        status = integrate(integrator, &it.pos, t0, t1, int_dt, y, yd, NULL, pos_fn, ctx, cw)
        if status == 1:
            return 1
        orientation_euler(&it.p, t0, t1, int_dt, y, yd, w)
    elif integrator == 1:
        status = pose_rk4_step(&it.p, t0, t1, int_dt, y, yd, fn, ctx, w)
    else:
        status = pose_euler_step(&it.p, t0, t1, int_dt, y, yd, fn, ctx, w)
    if status == 1:
        return 1
    return 0 if finite_state(&it.p, y, yd) else 2


cdef class PoseDMPKernel:
    """State and integrators of CartesianDMP (n_arms=1) and DualCartesianDMP (n_arms=2)."""
    cdef Integrator it
    cdef PoseWork w
    cdef Workspace cw
    cdef object _mem
    cdef object _refs
    cdef int _coupling_kind
    cdef object _coupling_params
    cdef readonly object current_y
    cdef readonly object current_yd
    cdef double[::1] _y
    cdef double[::1] _yd
    cdef object _last
    cdef double[::1] _last_view
    cdef public double t
    cdef public double dt
    cdef public double int_dt

    def __cinit__(self, Py_ssize_t n_arms, Py_ssize_t n_weights):
        self.it.p.n_arms = n_arms
        self.it.p.n_weights = n_weights
        self.it.pos.n_dims = 3
        self.it.pos.n_weights = n_weights
        self.it.pos.goal_mode = 0
        cdef Py_ssize_t size = pose_work_size(n_arms, n_weights) + workspace_size(3, n_weights)
        self._mem = np.zeros(size + 18)   # + unused quintic goal of the position core (6, 3)
        cdef double[::1] mem = self._mem
        pose_work_bind(&self.w, &mem[0], n_arms, n_weights)
        workspace_bind(&self.cw, &mem[pose_work_size(n_arms, n_weights)], 3, n_weights)
        self.it.pos.goal_poly = &mem[size]
        self.current_y = np.zeros(7 * n_arms)
        self.current_yd = np.zeros(6 * n_arms)
        self._y = self.current_y
        self._yd = self.current_yd
        self._last = np.zeros(7 * n_arms)
        self._last_view = self._last
        self._refs = {}
        self.t = 0.0

    def bind(self, *, alpha_y, beta_y, centers, widths, weights, start_y, goal_y):
        """Keep references to the owner's arrays (C-contiguous float64) and their pointers."""
        cdef Py_ssize_t a = self.it.p.n_arms, m = self.it.p.n_weights
        refs = {
            "alpha_y": _contiguous(alpha_y, (6 * a,)),
            "beta_y": _contiguous(beta_y, (6 * a,)),
            "centers": _contiguous(centers, (m,)),
            "widths": _contiguous(widths, (m,)),
            "weights": _contiguous(weights, (6 * a, m)),
            "start_y": _contiguous(start_y, (7 * a,)),
            "goal_y": _contiguous(goal_y, (7 * a,)),
        }
        self._refs = refs
        self.it.p.alpha_y = _ptr(refs["alpha_y"])
        self.it.p.beta_y = _ptr(refs["beta_y"])
        self.it.p.centers = _ptr(refs["centers"])
        self.it.p.widths = _ptr(refs["widths"])
        self.it.p.weights = _ptr(refs["weights"])
        self.it.p.start_y = _ptr(refs["start_y"])
        self.it.p.goal_y = _ptr(refs["goal_y"])
        _sync_position(&self.it)

    def set_scalars(self, double execution_time, double alpha_z, double p_gain,
                    bint smooth_scaling):
        self.it.p.tau = execution_time
        self.it.p.alpha_z = alpha_z
        self.it.p.p_gain = p_gain
        self.it.p.smooth_scaling = smooth_scaling
        _sync_position(&self.it)

    def set_coupling(self, int kind, params):
        """Select a built-in coupling (kind >= 10) for open_loop_batch."""
        self._coupling_kind = kind
        self._coupling_params = np.ascontiguousarray(params, dtype=np.float64)

    def reset(self, start_yd):
        cdef double[::1] v = np.ascontiguousarray(start_yd, dtype=np.float64)
        memcpy(&self._y[0], self.it.p.start_y, 7 * self.it.p.n_arms * sizeof(double))
        memcpy(&self._yd[0], &v[0], 6 * self.it.p.n_arms * sizeof(double))
        self.t = 0.0

    cdef object _resolve(self, object coupling, coupling_fn* pos_fn, pose_coupling_fn* fn,
                         void** ctx):
        # returns the Python adapter (kept alive by the caller) or None
        cdef _PythonCoupling adapter
        pos_fn[0] = NULL
        fn[0] = NULL
        ctx[0] = NULL
        if coupling is None:
            return None
        spec = getattr(coupling, "_kernel_spec", None)
        if self.it.p.n_arms == 2 and spec is not None and builtin_pose_coupling(spec[0]) != NULL:
            fn[0] = builtin_pose_coupling(spec[0])
            ctx[0] = <void*>_ptr(spec[1])
            return None
        if self.it.p.n_arms == 1:
            adapter = _PythonCoupling(coupling, 3, 3, 3)
            pos_fn[0] = python_position_coupling
        else:
            adapter = _PythonCoupling(coupling, 14, 12, 12)
            fn[0] = python_pose_coupling
        ctx[0] = <void*>adapter
        return adapter

    def step(self, const double[::1] last_y, const double[::1] last_yd, int integrator,
             object coupling):
        """Advance by ``dt`` from (last_y, last_yd); p-gain on (current - last_y).

        Returns 3 (a quaternion of last_y is not unit) or 4 (non-finite input) without
        changing anything.
        """
        cdef coupling_fn pos_fn
        cdef pose_coupling_fn fn
        cdef void* ctx
        cdef double t0 = self.t
        cdef int status
        cdef Py_ssize_t i, a = self.it.p.n_arms
        cdef double y_in[14]
        for i in range(7 * a):
            if not isfinite(last_y[i]):
                return STATUS_BAD_INPUT
            y_in[i] = last_y[i]
        for i in range(6 * a):
            if not isfinite(last_yd[i]):
                return STATUS_BAD_INPUT
        for i in range(a):
            # checked, not renormalised (feeding back a returned state stays bit-exact);
            # every sub-step renormalises its result anyway
            if not (fabs(q_norm(&y_in[7 * i + 3]) - 1.0) <= UNIT_TOLERANCE):
                return STATUS_BAD_QUATERNION
        adapter = self._resolve(coupling, &pos_fn, &fn, &ctx)
        prepare_step(&self.it.p, &self._y[0], y_in, &self.w)
        memcpy(&self._y[0], y_in, 7 * a * sizeof(double))
        memcpy(&self._yd[0], &last_yd[0], 6 * a * sizeof(double))
        self.t = t0 + self.dt
        status = pose_step(&self.it, integrator, t0, self.t, self.int_dt, &self._y[0],
                           &self._yd[0], pos_fn, fn, ctx, &self.w, &self.cw)
        if status == 1:
            raise (<_PythonCoupling>adapter).error
        return status

    def open_loop(self, double[::1] T, double[:, ::1] Y, double[:, ::1] Yd, int integrator,
                  object coupling):
        """Integrate from Y[0], Yd[0] along ``T``, filling the rows in place."""
        cdef coupling_fn pos_fn
        cdef pose_coupling_fn fn
        cdef void* ctx
        cdef Py_ssize_t i, a = self.it.p.n_arms
        cdef int status = 0
        adapter = self._resolve(coupling, &pos_fn, &fn, &ctx)
        prepare_step(&self.it.p, &Y[0, 0], NULL, &self.w)
        for i in range(1, T.shape[0]):
            memcpy(&Y[i, 0], &Y[i - 1, 0], 7 * a * sizeof(double))
            memcpy(&Yd[i, 0], &Yd[i - 1, 0], 6 * a * sizeof(double))
            status = pose_step(&self.it, integrator, T[i - 1], T[i], self.int_dt, &Y[i, 0],
                               &Yd[i, 0], pos_fn, fn, ctx, &self.w, &self.cw)
            if status:
                break
        if status == 1:
            raise (<_PythonCoupling>adapter).error
        return status

    def open_loop_batch(self, double[::1] T, const double[:, ::1] weights,
                        const double[:, ::1] goals, const double[::1] execution_times,
                        const double[::1] start_yd, double[:, :, ::1] Y, int integrator):
        """Roll out many members without the GIL (built-in couplings only).

        Returns the number of members whose state became non-finite (NaN from then on).
        """
        cdef Py_ssize_t a = self.it.p.n_arms, m = self.it.p.n_weights
        cdef Py_ssize_t n_members = weights.shape[0], member, i, j, d
        cdef pose_coupling_fn fn = builtin_pose_coupling(self._coupling_kind)
        cdef void* ctx = NULL
        cdef double[::1] cparams
        cdef int failures = 0
        if fn != NULL:
            cparams = self._coupling_params
            ctx = <void*>&cparams[0]
        cdef Integrator it = self.it
        cdef Py_ssize_t size = pose_work_size(a, m) + workspace_size(3, m)
        cdef double* mem = <double*>malloc((size + 13 * a) * sizeof(double))
        if mem == NULL:
            raise MemoryError()
        cdef PoseWork w
        cdef Workspace cw
        memset(&cw, 0, sizeof(Workspace))  # flags of the DMP core start cleared
        pose_work_bind(&w, mem, a, m)
        workspace_bind(&cw, mem + pose_work_size(a, m), 3, m)
        cdef double* y = mem + size
        cdef double* yd = y + 7 * a
        cdef double int_dt = self.int_dt
        try:
            with nogil:
                for member in range(n_members):
                    it.p.weights = &weights[member, 0]
                    it.p.goal_y = &goals[member, 0]
                    it.p.tau = execution_times[member]
                    _sync_position(&it)
                    memcpy(y, it.p.start_y, 7 * a * sizeof(double))
                    memcpy(yd, &start_yd[0], 6 * a * sizeof(double))
                    memcpy(&Y[member, 0, 0], y, 7 * a * sizeof(double))
                    prepare_step(&it.p, y, NULL, &w)
                    for i in range(1, T.shape[0]):
                        if pose_step(&it, integrator, T[i - 1], T[i], int_dt, y, yd, NULL, fn,
                                     ctx, &w, &cw):
                            failures += 1
                            for j in range(i, T.shape[0]):
                                for d in range(7 * a):
                                    Y[member, j, d] = NAN
                            break
                        memcpy(&Y[member, i, 0], y, 7 * a * sizeof(double))
        finally:
            free(mem)
        return failures


cdef inline void _sync_position(Integrator* it) noexcept nogil:
    # the position core of a single-arm DMP views the first rows of the pose arrays
    it.pos.tau = it.p.tau
    it.pos.alpha_z = it.p.alpha_z
    it.pos.p_gain = 0.0
    it.pos.smooth_scaling = it.p.smooth_scaling
    it.pos.alpha_y = it.p.alpha_y
    it.pos.beta_y = it.p.beta_y
    it.pos.centers = it.p.centers
    it.pos.widths = it.p.widths
    it.pos.weights = it.p.weights
    it.pos.start_y = it.p.start_y
    it.pos.goal_y = it.p.goal_y


cdef object _contiguous(object array, tuple shape):
    if not isinstance(array, np.ndarray) or array.dtype != np.float64 \
            or not array.flags.c_contiguous or array.shape != shape:
        raise ValueError(f"kernel arrays must be C-contiguous float64 of shape {shape}")
    return array


cdef const double* _ptr(object array):
    cdef cnp.ndarray a = array
    return <const double*>cnp.PyArray_DATA(a)
