# Inline integrators of the pose DMPs (Cartesian: one arm, dual: two), cimported by
# policies/_cartesian_kernels.pyx. Equations are documented on the Python side
# (policies/_pose_dmp.py, policies/_cartesian_dmp.py, policies/_dual_cartesian_dmp.py).
# Status codes: 0 ok, 1 coupling callback error, 2 non-finite state (as in the DMP core).
from libc.math cimport isfinite
from libc.string cimport memset

from _dmp_core cimport (
    DMPParams, Workspace, coupling_fn, forcing_term, integrate, phase_of, substep_length,
    substeps, take,
)
from _quaternion cimport q_error, q_integrate, q_log, q_mul_conj


ctypedef int (*pose_coupling_fn)(void* ctx, double t, const double* y, const double* yd,
                                 double* cd, double* cdd) noexcept nogil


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
    w.activations = take(&mem, m)
    w.f = take(&mem, 3 * n)
    w.cd = take(&mem, n)
    w.cdd = take(&mem, n)
    w.tdd = take(&mem, n)
    w.terr = take(&mem, n)
    w.smoothing = take(&mem, n)
    w.k = take(&mem, 4 * n)
    w.ys = take(&mem, n)
    w.yds = take(&mem, n)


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
        h = substep_length(s, n_sub, t1 - t0, int_dt)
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
    cdef Py_ssize_t a, i, j, v, n = 6 * p.n_arms
    cdef double h = t1 - t0, h2 = 0.5 * (t1 - t0), hs, t, z, c, e
    cdef const double* kpos
    cdef const double* kvel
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
    # stages 1-3 as in the DMP core's rk4_step (positions only, velocity layout 6 a + i)
    for j in range(1, 4):
        c = h if j == 3 else h2
        e = 0.0 if j == 1 else h2
        kpos = w.k + (j - 2 if j > 1 else 0) * n
        kvel = w.k + (j - 1) * n
        for a in range(p.n_arms):
            for i in range(3):
                v = 6 * a + i
                w.ys[v] = y[7 * a + i] + c * (yd[v] + e * kpos[v])
                w.yds[v] = yd[v] + c * kvel[v]
        position_accelerations(p, 2 if j == 3 else 1, z1 if j == 3 else zm, w.ys, w.yds,
                               w.k + j * n, w)
    for a in range(p.n_arms):
        for i in range(3):
            v = 6 * a + i
            y[7 * a + i] += h * (yd[v] + h / 6.0 * (k0[v] + k1[v] + k2[v]))
            yd[v] += h / 6.0 * (k0[v] + 2.0 * k1[v] + 2.0 * k2[v] + k3[v]) + w.cd[v] / p.tau
    n_sub = substeps(h, int_dt)
    for s in range(n_sub):
        hs = substep_length(s, n_sub, h, int_dt)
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
        h = substep_length(s, n_sub, t1 - t0, int_dt)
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



cdef inline void sync_position(Integrator* it) noexcept nogil:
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
