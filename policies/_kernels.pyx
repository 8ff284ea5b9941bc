# Compiled kernels of the DMP family (DMP, DMPWithFinalVelocity, SpringDamper).
#
# The Python classes in policies/ validate every input and own the arrays; the kernel keeps
# raw pointers to them and only computes. Docstrings live on the Python methods.
# Equations: Ijspeert et al. 2013 (transformation system), Pastor et al. 2009 (smooth
# scaling), Muelling et al. 2013 (moving quintic goal of the final-velocity DMP).
import numpy as np
cimport numpy as cnp
from libc.math cimport NAN, isfinite
from libc.stdlib cimport malloc, free
from libc.string cimport memcpy, memset

from _dmp_core cimport (
    DMPParams, Workspace, coupling_fn, forcing_term, integrate, phase_of, substep_length,
    substeps, workspace_bind, workspace_size,
)
from _dmp_couplings cimport builtin_coupling
from _quaternion cimport q_error, q_integrate
from _buffers cimport contiguous, data_ptr
from _coupling_bridge cimport python_coupling

from mp_gym.policies._coupling_bridge import PythonCouplingBridge

cnp.import_array()

# integrators
EULER = 0
RK4 = 1
# goal modes
GOAL_FIXED = 0
GOAL_QUINTIC = 1
# built-in coupling kinds understood by this module (0 = none, 1 = Python callback)
COUPLING_NONE = 0
COUPLING_PYTHON = 1
COUPLING_OBSTACLE_2D = 2
COUPLING_OBSTACLE_3D = 3
COUPLING_POS1D = 4
COUPLING_POS3D = 5

# status codes returned to the Python layer
STATUS_OK = 0
STATUS_CALLBACK_ERROR = 1
STATUS_NON_FINITE = 2
STATUS_BAD_INPUT = 3

def evaluate_builtin_coupling(int kind, const double[::1] params, const double[::1] y,
                              const double[::1] yd):
    """Evaluate a built-in coupling term once (used by the coupling classes' ``coupling``)."""
    cdef coupling_fn fn = builtin_coupling(kind)
    if fn == NULL:
        raise ValueError(f"unknown built-in coupling kind {kind}")
    cdef Py_ssize_t n = y.shape[0]
    cd = np.zeros(n)
    cdd = np.zeros(n)
    cdef double[::1] cd_v = cd
    cdef double[::1] cdd_v = cdd
    fn(<void*>&params[0], n, &y[0], &yd[0], &cd_v[0], &cdd_v[0])
    return cd, cdd


def evaluate_builtin_coupling_batch(int kind, const double[::1] params,
                                    const double[:, ::1] Y, const double[:, ::1] Yd):
    """Evaluate a built-in coupling term for many states (rows of Y and Yd)."""
    cdef coupling_fn fn = builtin_coupling(kind)
    if fn == NULL:
        raise ValueError(f"unknown built-in coupling kind {kind}")
    cdef Py_ssize_t i, n_rows = Y.shape[0], n = Y.shape[1]
    cd = np.zeros((n_rows, n))
    cdd = np.zeros((n_rows, n))
    cdef double[:, ::1] cd_v = cd
    cdef double[:, ::1] cdd_v = cdd
    with nogil:
        for i in range(n_rows):
            fn(<void*>&params[0], n, &Y[i, 0], &Yd[i, 0], &cd_v[i, 0], &cdd_v[i, 0])
    return cd, cdd


# --- the kernel object ----------------------------------------------------------------------

cdef class DMPKernel:
    """State and integrator of one DMP-family primitive (see policies/_dmp.py)."""
    cdef DMPParams p
    cdef Workspace w
    cdef object _refs
    cdef object _workspace
    cdef object _coupling_params
    cdef int _coupling_kind
    cdef readonly object current_y
    cdef readonly object current_yd
    cdef double[::1] _y
    cdef double[::1] _yd
    cdef object _tracking
    cdef double[::1] _tracking_view
    cdef public double t
    cdef public double last_t
    cdef public double dt
    cdef public double int_dt

    def __cinit__(self, Py_ssize_t n_dims, Py_ssize_t n_weights):
        self.p.n_dims = n_dims
        self.p.n_weights = n_weights
        self._workspace = np.zeros(workspace_size(n_dims, n_weights))
        cdef double[::1] mem = self._workspace
        workspace_bind(&self.w, &mem[0], n_dims, n_weights)
        # steps may start from the forcing term cached at the end of the previous step:
        # every parameter change through the Python API invalidates it (invalidate())
        self.w.reuse_end = 1
        self.current_y = np.zeros(n_dims)
        self.current_yd = np.zeros(n_dims)
        self._y = self.current_y
        self._yd = self.current_yd
        self._tracking = np.zeros(n_dims)
        self._tracking_view = self._tracking
        self._refs = {}
        self.t = 0.0
        self.last_t = float("nan")

    def bind(self, *, alpha_y, beta_y, centers, widths, weights, start_y, goal_y,
             goal_poly=None):
        """Keep references to the owner's arrays (C-contiguous float64) and their pointers."""
        cdef Py_ssize_t n = self.p.n_dims
        cdef Py_ssize_t m = self.p.n_weights
        refs = {
            "alpha_y": contiguous(alpha_y, (n,)),
            "beta_y": contiguous(beta_y, (n,)),
            "centers": contiguous(centers, (m,)),
            "widths": contiguous(widths, (m,)),
            "weights": contiguous(weights, (n, m)),
            "start_y": contiguous(start_y, (n,)),
            "goal_y": contiguous(goal_y, (n,)),
        }
        refs["goal_poly"] = contiguous(
            goal_poly if goal_poly is not None else np.zeros((6, n)), (6, n))
        self._refs = refs
        self.p.alpha_y = data_ptr(refs["alpha_y"])
        self.p.beta_y = data_ptr(refs["beta_y"])
        self.p.centers = data_ptr(refs["centers"])
        self.p.widths = data_ptr(refs["widths"])
        self.p.weights = data_ptr(refs["weights"])
        self.p.start_y = data_ptr(refs["start_y"])
        self.p.goal_y = data_ptr(refs["goal_y"])
        self.p.goal_poly = data_ptr(refs["goal_poly"])
        self.w.end_valid = 0

    def set_scalars(self, double execution_time, double alpha_z, double p_gain,
                    bint smooth_scaling, int goal_mode):
        self.p.tau = execution_time
        self.p.alpha_z = alpha_z
        self.p.p_gain = p_gain
        self.p.smooth_scaling = smooth_scaling
        self.p.goal_mode = goal_mode
        self.w.end_valid = 0

    def invalidate(self):
        """Forget the forcing term cached at the end of the last step (weights changed)."""
        self.w.end_valid = 0

    def set_coupling(self, int kind, params):
        """Select a built-in coupling term (kind >= 2) for open_loop_batch."""
        self._coupling_kind = kind
        self._coupling_params = np.ascontiguousarray(params, dtype=np.float64)

    def reset(self, start_yd):
        cdef double[::1] v = np.ascontiguousarray(start_yd, dtype=np.float64)
        memcpy(&self._y[0], self.p.start_y, self.p.n_dims * sizeof(double))
        memcpy(&self._yd[0], &v[0], self.p.n_dims * sizeof(double))
        self.t = 0.0
        self.w.end_valid = 0

    cdef object _resolve(self, object coupling, coupling_fn* fn, void** ctx):
        # returns the Python bridge (kept alive by the caller) or None
        fn[0] = NULL
        ctx[0] = NULL
        if coupling is None:
            return None
        spec = getattr(coupling, "_kernel_spec", None)
        if spec is not None and builtin_coupling(spec[0]) != NULL:
            fn[0] = builtin_coupling(spec[0])
            ctx[0] = <void*>data_ptr(spec[1])
            return None
        adapter = PythonCouplingBridge(coupling, self.p.n_dims, self.p.n_dims, self.p.n_dims)
        fn[0] = python_coupling
        ctx[0] = <void*>adapter
        return adapter

    def step(self, const double[:] last_y, int integrator, object coupling):
        """Advance by ``dt`` (p-gain on current - last_y); returns (status, y, yd copies)."""
        cdef coupling_fn fn
        cdef void* ctx
        cdef Py_ssize_t d
        cdef double t0 = self.t
        cdef int status
        for d in range(self.p.n_dims):
            if not isfinite(last_y[d]):
                return (3, None, None)
            self._tracking_view[d] = self._y[d] - last_y[d]
        adapter = self._resolve(coupling, &fn, &ctx)
        self.last_t = t0
        self.t = t0 + self.dt
        status = integrate(integrator, &self.p, t0, self.t, self.int_dt, &self._y[0],
                           &self._yd[0], &self._tracking_view[0], fn, ctx, &self.w)
        if status == 1:
            raise adapter.error
        return (status, cnp.PyArray_NewCopy(<cnp.ndarray>self.current_y, cnp.NPY_CORDER),
                cnp.PyArray_NewCopy(<cnp.ndarray>self.current_yd, cnp.NPY_CORDER))

    def open_loop(self, double[::1] T, double[:, ::1] Y, double[:, ::1] Yd, int integrator,
                  object coupling):
        """Integrate from Y[0], Yd[0] along ``T``, filling the rows in place.

        The stepwise state (current_y, current_yd, t) is left untouched.
        """
        cdef coupling_fn fn
        cdef void* ctx
        cdef Py_ssize_t i, n = self.p.n_dims
        cdef int status = 0
        adapter = self._resolve(coupling, &fn, &ctx)
        self.w.end_valid = 0
        for i in range(1, T.shape[0]):
            memcpy(&Y[i, 0], &Y[i - 1, 0], n * sizeof(double))
            memcpy(&Yd[i, 0], &Yd[i - 1, 0], n * sizeof(double))
            status = integrate(integrator, &self.p, T[i - 1], T[i], self.int_dt, &Y[i, 0],
                               &Yd[i, 0], NULL, fn, ctx, &self.w)
            if status:
                break
        self.w.end_valid = 0  # the stepwise execution must not see the open-loop cache
        if status == 1:
            raise adapter.error
        return status

    def open_loop_batch(self, double[::1] T, const double[:, ::1] weights,
                        const double[:, ::1] goals, const double[::1] execution_times,
                        const double[:, :, ::1] goal_polys, const double[::1] start_yd,
                        double[:, :, ::1] Y, int integrator):
        """Roll out many weight vectors without the GIL; built-in couplings only.

        Returns the number of members whose state became non-finite (their rows hold NaN
        from the failing step on).
        """
        cdef Py_ssize_t n = self.p.n_dims, m = self.p.n_weights
        cdef Py_ssize_t n_members = weights.shape[0]
        cdef Py_ssize_t member, i, j, d
        cdef coupling_fn fn = builtin_coupling(self._coupling_kind)
        cdef void* ctx = NULL
        cdef double[::1] cparams
        cdef int failures = 0
        if fn != NULL:
            cparams = self._coupling_params
            ctx = <void*>&cparams[0]
        cdef DMPParams q = self.p
        cdef double* mem = <double*>malloc(
            (workspace_size(n, m) + 2 * n) * sizeof(double))
        if mem == NULL:
            raise MemoryError()
        cdef Workspace w
        workspace_bind(&w, mem, n, m)
        w.reuse_end = 1
        cdef double* y = mem + workspace_size(n, m)
        cdef double* yd = y + n
        cdef double alpha_z = self.p.alpha_z
        cdef double int_dt = self.int_dt
        cdef bint quintic = self.p.goal_mode == 1
        try:
            with nogil:
                for member in range(n_members):
                    q.weights = &weights[member, 0]
                    q.goal_y = &goals[member, 0]
                    q.tau = execution_times[member]
                    if quintic:
                        q.goal_poly = &goal_polys[member, 0, 0]
                    w.end_valid = 0
                    memcpy(y, q.start_y, n * sizeof(double))
                    memcpy(yd, &start_yd[0], n * sizeof(double))
                    memcpy(&Y[member, 0, 0], y, n * sizeof(double))
                    for i in range(1, T.shape[0]):
                        if integrate(integrator, &q, T[i - 1], T[i], int_dt, y, yd, NULL,
                                     fn, ctx, &w):
                            failures += 1
                            for j in range(i, T.shape[0]):
                                for d in range(n):
                                    Y[member, j, d] = NAN
                            break
                        memcpy(&Y[member, i, 0], y, n * sizeof(double))
        finally:
            free(mem)
        return failures


# --- state-following DMP (Vidakovic et al. 2019) --------------------------------------------

cdef int state_following_euler(const DMPParams* p, double t0, double t1, double int_dt,
                               double* y, double* yd, coupling_fn fn, void* ctx,
                               Workspace* w) noexcept nogil:
    # tau' = tau / 2; attractor g(t) = sum_i psi~_i(z) v_i (normalised RBFs over the phase,
    # the via-points v stored like forcing weights, (n_dims, n_viapoints)):
    # ydd = (alpha (beta (g - y) - tau' yd) + C) / tau'^2; yd += h ydd + cd / tau'; y += h yd
    cdef Py_ssize_t d, n = p.n_dims
    cdef double span = t1 - t0
    cdef int s, n_sub = substeps(span, int_dt)
    cdef double h, t, z
    cdef double tau2 = 0.5 * p.tau
    cdef double inv = 1.0 / (tau2 * tau2)
    cdef double* g = w.f
    cdef const double* cd = w.zeros
    cdef const double* cdd = w.zeros
    cdef int status
    for s in range(n_sub):
        h = substep_length(s, n_sub, span, int_dt)
        t = t0 + s * int_dt + h
        if fn != NULL:
            memset(w.cd, 0, n * sizeof(double))
            memset(w.cdd, 0, n * sizeof(double))
            status = fn(ctx, n, y, yd, w.cd, w.cdd)
            if status:
                return status
            cd = w.cd
            cdd = w.cdd
        z = phase_of(t, p.alpha_z, p.tau)
        # forcing_term returns z * attractor; phase_of never returns 0 for finite t/tau
        forcing_term(z, n, p.n_weights, p.weights, p.centers, p.widths, w.activations, g)
        for d in range(n):
            yd[d] += (h * (p.alpha_y[d] * (p.beta_y[d] * (g[d] / z - y[d]) - tau2 * yd[d])
                           + cdd[d]) * inv + cd[d] / tau2)
            y[d] += h * yd[d]
    for d in range(n):
        if not (isfinite(y[d]) and isfinite(yd[d])):
            return 2
    return 0


def state_following_rollout(DMPKernel kernel, double[::1] T, double[:, ::1] Y,
                            double[:, ::1] Yd, object coupling):
    """Integrate a state-following DMP from Y[0], Yd[0] along T (rows filled in place)."""
    cdef coupling_fn fn
    cdef void* ctx
    cdef Py_ssize_t i, n = kernel.p.n_dims
    cdef int status = 0
    adapter = kernel._resolve(coupling, &fn, &ctx)
    for i in range(1, T.shape[0]):
        memcpy(&Y[i, 0], &Y[i - 1, 0], n * sizeof(double))
        memcpy(&Yd[i, 0], &Yd[i - 1, 0], n * sizeof(double))
        status = state_following_euler(&kernel.p, T[i - 1], T[i], kernel.int_dt, &Y[i, 0],
                                       &Yd[i, 0], fn, ctx, &kernel.w)
        if status:
            break
    if status == 1:
        raise adapter.error
    return status


# --- orientation spring-damper (quaternion attractor without forcing term) -------------------

def orientation_spring_damper_rollout(double[::1] T, double[:, ::1] Q, double[:, ::1] W,
                                      const double[::1] goal, double k, double c,
                                      double int_dt):
    """Rows i >= 1 of Q (quaternions) and W (angular velocities) from row 0 along T.

    omega_dot = k Log(g (x) conj(q)) - c omega; omega += h omega_dot; q <- Exp(h omega) (x) q
    """
    cdef Py_ssize_t i, d
    cdef int s, n_sub
    cdef double h, span
    cdef double err[3]
    with nogil:
        for i in range(1, T.shape[0]):
            memcpy(&Q[i, 0], &Q[i - 1, 0], 4 * sizeof(double))
            memcpy(&W[i, 0], &W[i - 1, 0], 3 * sizeof(double))
            span = T[i] - T[i - 1]
            n_sub = substeps(span, int_dt)
            for s in range(n_sub):
                h = substep_length(s, n_sub, span, int_dt)
                q_error(&goal[0], &Q[i, 0], err)
                for d in range(3):
                    W[i, d] += h * (k * err[d] - c * W[i, d])
                q_integrate(&Q[i, 0], &W[i, 0], h)
    return 0
