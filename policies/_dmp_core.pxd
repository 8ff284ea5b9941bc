# Inline numerics shared by every primitive kernel module (cimported, never imported).
# The equations are documented once, on the Python side (policies/_forcing_term.py,
# policies/_dmp.py). Integrator status codes: 0 ok, 1 coupling callback raised, 2 non-finite.
from libc.math cimport exp, ceil, isfinite
from libc.string cimport memcpy, memset


cdef inline double phase_of(double t, double alpha_z, double execution_time) noexcept nogil:
    # z(t) = exp(-alpha_z t / tau), closed form (Ijspeert et al. 2013, eq. 2.2)
    return exp(-alpha_z * t / execution_time)


cdef inline int substeps(double span, double int_dt) noexcept nogil:
    # number of integration sub-steps of int_dt covering span (at least 1; the last may be
    # shorter, see substep_length)
    cdef int n = <int>ceil(span / int_dt - 1e-9)
    return n if n >= 1 else 1


cdef inline double substep_length(int s, int n_sub, double span, double int_dt) noexcept nogil:
    return int_dt if s < n_sub - 1 else span - (n_sub - 1) * int_dt


cdef extern from "_simd.h" nogil:
    double mpg_exp_neg(double* e, Py_ssize_t n, double cutoff)
    double mpg_dot(const double* a, const double* b, Py_ssize_t n)


cdef inline void forcing_term(
        double z, Py_ssize_t n_dims, Py_ssize_t n_weights,
        const double* weights, const double* centers, const double* widths,
        double* activations, double* f) noexcept nogil:
    # f_d(z) = z * sum_i w_di psi_i(z) / sum_i psi_i(z), psi_i = exp(-h_i (z - c_i)^2).
    # Basis functions more than e^-36 (2.3e-16) below the largest one are skipped: each
    # changes the normalised sum by less than double round-off.
    cdef Py_ssize_t i, d, lo = 0, hi
    cdef double diff, scale, total
    cdef double cutoff = 1e300
    for i in range(n_weights):
        diff = z - centers[i]
        activations[i] = widths[i] * diff * diff
        if activations[i] < cutoff:
            cutoff = activations[i]
    cutoff += 36.0
    hi = n_weights - 1
    while activations[lo] >= cutoff:
        lo += 1
    while activations[hi] >= cutoff:
        hi -= 1
    total = mpg_exp_neg(activations + lo, hi - lo + 1, cutoff)
    # all activations vanish only far beyond the last centre, where z ~ 0 anyway
    scale = z / total if total > 1e-300 else 0.0
    for d in range(n_dims):
        f[d] = mpg_dot(weights + d * n_weights + lo, activations + lo, hi - lo + 1) * scale


ctypedef int (*coupling_fn)(void* ctx, Py_ssize_t n, const double* y, const double* yd,
                            double* cd, double* cdd) noexcept nogil


cdef struct DMPParams:
    Py_ssize_t n_dims
    Py_ssize_t n_weights
    double tau
    double alpha_z
    double p_gain
    bint smooth_scaling
    int goal_mode
    const double* alpha_y
    const double* beta_y
    const double* centers
    const double* widths
    const double* weights      # (n_dims, n_weights) row-major
    const double* start_y
    const double* goal_y
    const double* goal_poly    # (6, n_dims) quintic coefficients, GOAL_QUINTIC only


cdef struct Workspace:
    double* activations        # (n_weights,)
    double* f                  # (3, n_dims) forcing term at the stage times
    double* g                  # (3, n_dims) goal position at the stage times
    double* gd                 # (3, n_dims)
    double* gdd                # (3, n_dims)
    double* z                  # (3,) phase at the stage times
    double* cd                 # (n_dims,)
    double* cdd                # (n_dims,)
    double* k                  # (4, n_dims) RK4 accelerations
    double* ys                 # (n_dims,) stage position
    double* yds                # (n_dims,) stage velocity
    double* tdd                # (n_dims,) tracking term
    double* zeros              # (n_dims,) always zero (no coupling, no tracking)
    # RK4 may reuse the forcing term at the end of the previous step as the start of this
    # one: only within one open-loop call, where nothing can change in between (opt-in)
    bint reuse_end
    bint end_valid
    double end_t


cdef inline Py_ssize_t workspace_size(Py_ssize_t n_dims, Py_ssize_t n_weights) noexcept nogil:
    return n_weights + 12 * n_dims + 3 + 2 * n_dims + 4 * n_dims + 4 * n_dims


cdef inline double* take(double** mem, Py_ssize_t size) noexcept nogil:
    # hand out the next ``size`` doubles of a workspace block
    cdef double* out = mem[0]
    mem[0] += size
    return out


cdef inline void workspace_bind(Workspace* w, double* mem, Py_ssize_t n, Py_ssize_t m) noexcept nogil:
    w.activations = take(&mem, m)
    w.f = take(&mem, 3 * n)
    w.g = take(&mem, 3 * n)
    w.gd = take(&mem, 3 * n)
    w.gdd = take(&mem, 3 * n)
    w.z = take(&mem, 3)
    w.cd = take(&mem, n)
    w.cdd = take(&mem, n)
    w.k = take(&mem, 4 * n)
    w.ys = take(&mem, n)
    w.yds = take(&mem, n)
    w.tdd = take(&mem, n)
    w.zeros = take(&mem, n)
    memset(w.zeros, 0, n * sizeof(double))
    w.reuse_end = 0
    w.end_valid = 0
    w.end_t = 0.0


# --- moving goal --------------------------------------------------------------------------

cdef inline void eval_goal(const DMPParams* p, double t, double* g, double* gd,
                           double* gdd) noexcept nogil:
    # moving (quintic) goal; after tau (with a margin for accumulated time) it rests
    cdef Py_ssize_t d, n = p.n_dims
    cdef const double* c = p.goal_poly
    cdef const double* goal = p.goal_y
    cdef double t2, t3, t4, t5
    if t > p.tau * (1.0 + 1e-9):
        for d in range(n):
            g[d] = goal[d]
            gd[d] = 0.0
            gdd[d] = 0.0
        return
    t2 = t * t
    t3 = t2 * t
    t4 = t3 * t
    t5 = t4 * t
    for d in range(n):
        g[d] = (c[d] + c[n + d] * t + c[2 * n + d] * t2 + c[3 * n + d] * t3
                + c[4 * n + d] * t4 + c[5 * n + d] * t5)
        gd[d] = (c[n + d] + 2.0 * c[2 * n + d] * t + 3.0 * c[3 * n + d] * t2
                 + 4.0 * c[4 * n + d] * t3 + 5.0 * c[5 * n + d] * t4)
        gdd[d] = (2.0 * c[2 * n + d] + 6.0 * c[3 * n + d] * t + 12.0 * c[4 * n + d] * t2
                  + 20.0 * c[5 * n + d] * t3)


cdef inline void eval_time(const DMPParams* p, double t, Py_ssize_t slot,
                           Workspace* w) noexcept nogil:
    cdef Py_ssize_t n = p.n_dims
    cdef double z = phase_of(t, p.alpha_z, p.tau)
    w.z[slot] = z
    forcing_term(z, n, p.n_weights, p.weights, p.centers, p.widths, w.activations,
                 w.f + slot * n)
    if p.goal_mode == 1:
        eval_goal(p, t, w.g + slot * n, w.gd + slot * n, w.gdd + slot * n)


cdef inline void acceleration(const DMPParams* p, Py_ssize_t slot, const double* y,
                              const double* yd, const double* cdd, const double* tdd,
                              double* ydd, Workspace* w) noexcept nogil:
    # tau^2 ydd = alpha (beta (g - y) - tau yd - [beta (g - y0) z]) + f + C + T   (fixed goal)
    # tau^2 ydd = alpha (beta (g_m - y) + tau (gd_m - yd)) + f + C + T + tau^2 gdd_m
    # (struct fields are copied to locals so the loops need no reloads)
    cdef Py_ssize_t d, n = p.n_dims
    cdef double tau = p.tau
    cdef double inv_tau2 = 1.0 / (tau * tau)
    cdef double z = w.z[slot]
    cdef const double* f = w.f + slot * n
    cdef const double* ay = p.alpha_y
    cdef const double* by = p.beta_y
    cdef const double* goal = p.goal_y
    cdef const double* y0 = p.start_y
    cdef const double* g
    cdef const double* gd
    cdef const double* gdd
    if p.goal_mode == 0 and not p.smooth_scaling:
        for d in range(n):
            ydd[d] = (ay[d] * (by[d] * (goal[d] - y[d]) - tau * yd[d])
                      + f[d] + cdd[d] + tdd[d]) * inv_tau2
    elif p.goal_mode == 0:
        for d in range(n):
            ydd[d] = (ay[d] * (by[d] * (goal[d] - y[d]) - tau * yd[d]
                               - by[d] * (goal[d] - y0[d]) * z)
                      + f[d] + cdd[d] + tdd[d]) * inv_tau2
    else:
        g = w.g + slot * n
        gd = w.gd + slot * n
        gdd = w.gdd + slot * n
        for d in range(n):
            ydd[d] = (ay[d] * (by[d] * (g[d] - y[d]) + tau * (gd[d] - yd[d]))
                      + f[d] + cdd[d] + tdd[d]) * inv_tau2 + gdd[d]


cdef inline int call_coupling(coupling_fn fn, void* ctx, Py_ssize_t n, const double* y,
                              const double* yd, Workspace* w) noexcept nogil:
    # only called with a coupling term; without one the integrators read w.zeros
    memset(w.cd, 0, n * sizeof(double))
    memset(w.cdd, 0, n * sizeof(double))
    return fn(ctx, n, y, yd, w.cd, w.cdd)


cdef inline const double* tracking_term(const DMPParams* p, const double* tracking_error,
                                        double h, Workspace* w) noexcept nogil:
    # p-gain on the tracking error of the last step, as an acceleration (pydmps convention)
    cdef Py_ssize_t d
    cdef double gain = p.p_gain / h
    cdef double* tdd = w.tdd
    if tracking_error == NULL or p.p_gain == 0.0:
        return w.zeros
    for d in range(p.n_dims):
        tdd[d] = gain * tracking_error[d]
    return tdd


cdef inline int euler_step(const DMPParams* p, double t0, double t1, double int_dt, double* y,
                           double* yd, const double* tracking_error, coupling_fn fn,
                           void* ctx, Workspace* w) noexcept nogil:
    # semi-implicit Euler in sub-steps of int_dt (the last one shorter); the phase and the
    # forcing term are evaluated at the end of each sub-step, the velocity is updated first
    cdef Py_ssize_t d, n = p.n_dims
    cdef double span = t1 - t0
    cdef int s, n_sub = substeps(span, int_dt)
    cdef double h, t
    cdef double inv_tau = 1.0 / p.tau
    cdef double* ydd = w.k
    cdef const double* cd = w.cd
    cdef const double* cdd = w.zeros if fn == NULL else w.cdd
    cdef const double* tdd
    cdef int status
    for s in range(n_sub):
        h = substep_length(s, n_sub, span, int_dt)
        t = t0 + s * int_dt + h
        if fn != NULL:
            status = call_coupling(fn, ctx, n, y, yd, w)
            if status:
                return status
        tdd = tracking_term(p, tracking_error, h, w)
        eval_time(p, t, 0, w)
        acceleration(p, 0, y, yd, cdd, tdd, ydd, w)
        for d in range(n):
            yd[d] += h * ydd[d]
            y[d] += h * yd[d]
        if fn != NULL:
            status = call_coupling(fn, ctx, n, y, yd, w)
            if status:
                return status
            for d in range(n):
                yd[d] += cd[d] * inv_tau
    return 0


cdef inline int rk4_stage(coupling_fn fn, void* ctx, const DMPParams* p, Py_ssize_t slot,
                          const double* ys, const double* yds, const double* tdd, double* k,
                          Workspace* w) noexcept nogil:
    cdef int status
    if fn == NULL:
        acceleration(p, slot, ys, yds, w.zeros, tdd, k, w)
        return 0
    status = call_coupling(fn, ctx, p.n_dims, ys, yds, w)
    if status:
        return status
    acceleration(p, slot, ys, yds, w.cdd, tdd, k, w)
    return 0


cdef inline void rk4_stage_state(Py_ssize_t n, const double* y, const double* yd, double c,
                                 double e, const double* kpos, const double* kvel, double* ys,
                                 double* yds) noexcept nogil:
    # the state at which an RK4 stage is evaluated: y + c (yd + e kpos), yd + c kvel
    # (e = 0 gives y + c yd exactly)
    cdef Py_ssize_t d
    for d in range(n):
        ys[d] = y[d] + c * (yd[d] + e * kpos[d])
        yds[d] = yd[d] + c * kvel[d]


cdef inline int rk4_step(const DMPParams* p, double t0, double t1, double* y, double* yd,
                         const double* tracking_error, coupling_fn fn, void* ctx,
                         Workspace* w) noexcept nogil:
    # classical RK4 on the first-order system (y, yd), stage times t0, t0 + h/2, t0 + h/2, t1
    cdef Py_ssize_t d, j, n = p.n_dims
    cdef double h = t1 - t0
    cdef double h2 = 0.5 * h
    cdef double h6 = h / 6.0
    cdef double c
    cdef double* k0 = w.k
    cdef double* k1 = w.k + n
    cdef double* k2 = w.k + 2 * n
    cdef double* k3 = w.k + 3 * n
    cdef double* ys = w.ys
    cdef double* yds = w.yds
    cdef const double* cd = w.cd
    cdef const double* tdd
    cdef int status
    if w.reuse_end and w.end_valid and w.end_t == t0:
        w.z[0] = w.z[2]
        memcpy(w.f, w.f + 2 * n, n * sizeof(double))
        if p.goal_mode == 1:
            memcpy(w.g, w.g + 2 * n, n * sizeof(double))
            memcpy(w.gd, w.gd + 2 * n, n * sizeof(double))
            memcpy(w.gdd, w.gdd + 2 * n, n * sizeof(double))
    else:
        eval_time(p, t0, 0, w)
    eval_time(p, t0 + h2, 1, w)
    eval_time(p, t1, 2, w)
    w.end_t = t1
    w.end_valid = 1
    tdd = tracking_term(p, tracking_error, h, w)

    # stages 1-3 at (y + c (yd + e k_{j-2}), yd + c k_{j-1}), (c, e) = (h/2, 0), (h/2, h/2),
    # (h, h/2); the stage times are slots 1, 1, 2 of eval_time
    status = rk4_stage(fn, ctx, p, 0, y, yd, tdd, k0, w)
    for j in range(1, 4):
        if status:
            return status
        c = h if j == 3 else h2
        rk4_stage_state(n, y, yd, c, 0.0 if j == 1 else h2, w.k + (j - 2 if j > 1 else 0) * n,
                        w.k + (j - 1) * n, ys, yds)
        status = rk4_stage(fn, ctx, p, 2 if j == 3 else 1, ys, yds, tdd, w.k + j * n, w)
    if status:
        return status
    for d in range(n):
        y[d] += h * (yd[d] + h6 * (k0[d] + k1[d] + k2[d]))
        yd[d] += h6 * (k0[d] + 2.0 * k1[d] + 2.0 * k2[d] + k3[d])
    if fn != NULL:
        status = call_coupling(fn, ctx, n, y, yd, w)
        if status:
            return status
        for d in range(n):
            yd[d] += cd[d] / p.tau
    return 0


cdef inline int integrate(int integrator, const DMPParams* p, double t0, double t1,
                          double int_dt, double* y, double* yd, const double* tracking_error,
                          coupling_fn fn, void* ctx, Workspace* w) noexcept nogil:
    cdef Py_ssize_t d
    cdef int status
    if integrator == 1:
        status = rk4_step(p, t0, t1, y, yd, tracking_error, fn, ctx, w)
    else:
        status = euler_step(p, t0, t1, int_dt, y, yd, tracking_error, fn, ctx, w)
    if status:
        return status
    for d in range(p.n_dims):
        if not (isfinite(y[d]) and isfinite(yd[d])):
            return 2
    return 0
