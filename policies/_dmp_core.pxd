# Inline numerics shared by every primitive kernel module (cimported, never imported).
# The equations are documented once, on the Python side (policies/_forcing_term.py,
# policies/_dmp.py). Integrator status codes: 0 ok, 1 coupling callback raised, 2 non-finite.
from libc.math cimport exp, ceil, isfinite
from libc.string cimport memset


cdef inline double phase_of(double t, double alpha_z, double execution_time) noexcept nogil:
    # z(t) = exp(-alpha_z t / tau), closed form (Ijspeert et al. 2013, eq. 2.2)
    return exp(-alpha_z * t / execution_time)


cdef inline void forcing_term(
        double z, Py_ssize_t n_dims, Py_ssize_t n_weights,
        const double* weights, const double* centers, const double* widths,
        double* activations, double* f) noexcept nogil:
    # f_d(z) = z * sum_i w_di psi_i(z) / sum_i psi_i(z), psi_i = exp(-h_i (z - c_i)^2)
    cdef Py_ssize_t i, d
    cdef double diff, acc, scale
    cdef double total = 0.0
    for i in range(n_weights):
        diff = z - centers[i]
        activations[i] = exp(-widths[i] * diff * diff)
        total += activations[i]
    # all activations underflow only far beyond the last centre, where z ~ 0 anyway
    scale = z / total if total > 1e-300 else 0.0
    for d in range(n_dims):
        acc = 0.0
        for i in range(n_weights):
            acc = acc + weights[d * n_weights + i] * activations[i]
        f[d] = acc * scale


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


cdef inline Py_ssize_t workspace_size(Py_ssize_t n_dims, Py_ssize_t n_weights) noexcept nogil:
    return n_weights + 12 * n_dims + 3 + 2 * n_dims + 4 * n_dims + 3 * n_dims


cdef inline void workspace_bind(Workspace* w, double* mem, Py_ssize_t n, Py_ssize_t m) noexcept nogil:
    w.activations = mem
    mem += m
    w.f = mem
    mem += 3 * n
    w.g = mem
    mem += 3 * n
    w.gd = mem
    mem += 3 * n
    w.gdd = mem
    mem += 3 * n
    w.z = mem
    mem += 3
    w.cd = mem
    mem += n
    w.cdd = mem
    mem += n
    w.k = mem
    mem += 4 * n
    w.ys = mem
    mem += n
    w.yds = mem
    mem += n
    w.tdd = mem


# --- moving goal --------------------------------------------------------------------------

cdef inline void eval_goal(const DMPParams* p, double t, double* g, double* gd,
                           double* gdd) noexcept nogil:
    cdef Py_ssize_t d, n = p.n_dims
    cdef const double* c = p.goal_poly
    cdef double t2, t3, t4, t5
    if p.goal_mode == 0 or t > p.tau * (1.0 + 1e-9):
        # fixed goal; after tau (with a margin for accumulated time) the quintic goal rests
        for d in range(n):
            g[d] = p.goal_y[d]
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
    eval_goal(p, t, w.g + slot * n, w.gd + slot * n, w.gdd + slot * n)


cdef inline void acceleration(const DMPParams* p, Py_ssize_t slot, const double* y,
                              const double* yd, const double* cdd, const double* tdd,
                              double* ydd, Workspace* w) noexcept nogil:
    # tau^2 ydd = alpha (beta (g - y) + tau (gd - yd) - [beta (g - y0) z]) + f + C + T
    #             (+ tau^2 gdd for the moving goal)
    cdef Py_ssize_t d, n = p.n_dims
    cdef double tau = p.tau
    cdef double inv_tau2 = 1.0 / (tau * tau)
    cdef double z = w.z[slot]
    cdef const double* f = w.f + slot * n
    cdef const double* g = w.g + slot * n
    cdef const double* gd = w.gd + slot * n
    cdef const double* gdd = w.gdd + slot * n
    cdef double inner
    for d in range(n):
        inner = p.beta_y[d] * (g[d] - y[d]) + tau * (gd[d] - yd[d])
        if p.smooth_scaling:
            inner = inner - p.beta_y[d] * (p.goal_y[d] - p.start_y[d]) * z
        ydd[d] = (p.alpha_y[d] * inner + f[d] + cdd[d] + tdd[d]) * inv_tau2 + gdd[d]


cdef inline int call_coupling(coupling_fn fn, void* ctx, Py_ssize_t n, const double* y,
                              const double* yd, Workspace* w) noexcept nogil:
    memset(w.cd, 0, n * sizeof(double))
    memset(w.cdd, 0, n * sizeof(double))
    if fn == NULL:
        return 0
    return fn(ctx, n, y, yd, w.cd, w.cdd)


cdef inline void tracking_term(const DMPParams* p, const double* tracking_error, double h,
                               Workspace* w) noexcept nogil:
    # p-gain on the tracking error of the last step, as an acceleration (pydmps convention)
    cdef Py_ssize_t d
    for d in range(p.n_dims):
        w.tdd[d] = p.p_gain * tracking_error[d] / h if tracking_error != NULL else 0.0


cdef inline int euler_step(const DMPParams* p, double t0, double t1, double int_dt, double* y,
                    double* yd, const double* tracking_error, coupling_fn fn, void* ctx,
                    Workspace* w) noexcept nogil:
    # semi-implicit Euler in sub-steps of int_dt (the last one shorter); the phase and the
    # forcing term are evaluated at the end of each sub-step, the velocity is updated first
    cdef Py_ssize_t d, s, n = p.n_dims
    cdef double span = t1 - t0
    cdef Py_ssize_t n_sub = <Py_ssize_t>ceil(span / int_dt - 1e-9)
    cdef double h, t
    cdef int status
    if n_sub < 1:
        n_sub = 1
    for s in range(n_sub):
        h = int_dt if s < n_sub - 1 else span - (n_sub - 1) * int_dt
        t = t0 + s * int_dt + h
        status = call_coupling(fn, ctx, n, y, yd, w)
        if status:
            return status
        tracking_term(p, tracking_error, h, w)
        eval_time(p, t, 0, w)
        acceleration(p, 0, y, yd, w.cdd, w.tdd, w.k, w)
        for d in range(n):
            yd[d] += h * w.k[d]
            y[d] += h * yd[d]
        if fn != NULL:
            status = call_coupling(fn, ctx, n, y, yd, w)
            if status:
                return status
            for d in range(n):
                yd[d] += w.cd[d] / p.tau
    return 0


cdef inline int rk4_step(const DMPParams* p, double t0, double t1, double* y, double* yd,
                  const double* tracking_error, coupling_fn fn, void* ctx,
                  Workspace* w) noexcept nogil:
    # classical RK4 on the first-order system (y, yd), stage times t0, t0 + h/2, t0 + h/2, t1
    cdef Py_ssize_t d, n = p.n_dims
    cdef double h = t1 - t0
    cdef double h2 = 0.5 * h
    cdef double* k0 = w.k
    cdef double* k1 = w.k + n
    cdef double* k2 = w.k + 2 * n
    cdef double* k3 = w.k + 3 * n
    cdef int status
    eval_time(p, t0, 0, w)
    eval_time(p, t0 + h2, 1, w)
    eval_time(p, t1, 2, w)
    tracking_term(p, tracking_error, h, w)

    status = call_coupling(fn, ctx, n, y, yd, w)
    if status:
        return status
    acceleration(p, 0, y, yd, w.cdd, w.tdd, k0, w)

    for d in range(n):
        w.ys[d] = y[d] + h2 * yd[d]
        w.yds[d] = yd[d] + h2 * k0[d]
    status = call_coupling(fn, ctx, n, w.ys, w.yds, w)
    if status:
        return status
    acceleration(p, 1, w.ys, w.yds, w.cdd, w.tdd, k1, w)

    for d in range(n):
        w.ys[d] = y[d] + h2 * (yd[d] + h2 * k0[d])
        w.yds[d] = yd[d] + h2 * k1[d]
    status = call_coupling(fn, ctx, n, w.ys, w.yds, w)
    if status:
        return status
    acceleration(p, 1, w.ys, w.yds, w.cdd, w.tdd, k2, w)

    for d in range(n):
        w.ys[d] = y[d] + h * (yd[d] + h2 * k1[d])
        w.yds[d] = yd[d] + h * k2[d]
    status = call_coupling(fn, ctx, n, w.ys, w.yds, w)
    if status:
        return status
    acceleration(p, 2, w.ys, w.yds, w.cdd, w.tdd, k3, w)

    for d in range(n):
        y[d] += h * (yd[d] + h / 6.0 * (k0[d] + k1[d] + k2[d]))
        yd[d] += h / 6.0 * (k0[d] + 2.0 * k1[d] + 2.0 * k2[d] + k3[d])
    if fn != NULL:
        status = call_coupling(fn, ctx, n, y, yd, w)
        if status:
            return status
        for d in range(n):
            yd[d] += w.cd[d] / p.tau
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
