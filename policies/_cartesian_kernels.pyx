# Compiled kernels of the Cartesian DMP (one arm) and the dual-arm Cartesian DMP.
#
# State layout per arm: y = (x, y, z, qw, qx, qy, qz), yd = (vx, vy, vz, wx, wy, wz); the dual
# DMP stacks [left, right]. The Python classes (policies/_cartesian_dmp.py,
# policies/_dual_cartesian_dmp.py) validate everything and own the arrays; the kernel keeps
# pointers and only computes. Equations and papers are documented there: Ude et al. 2014
# (quaternion DMP), Pastor et al. 2009 (smooth scaling), Gams et al. 2013 (dual coupling).
import numpy as np
cimport numpy as cnp
from libc.math cimport fabs, isfinite, NAN
from libc.stdlib cimport malloc, free
from libc.string cimport memcpy, memset

from _dmp_core cimport Workspace, coupling_fn, workspace_bind, workspace_size
from _dual_coupling_kernels cimport builtin_pose_coupling
from _pose_integrators cimport (
    Integrator, PoseWork, pose_coupling_fn, pose_step, pose_work_bind, pose_work_size,
    prepare_step, sync_position,
)
from _quaternion cimport (
    q_conj, q_error, q_exp, q_log, q_mul, q_norm, q_normalize_checked, q_rotate, q_slerp,
)

from _buffers cimport contiguous, data_ptr
from _coupling_bridge cimport python_coupling, python_pose_coupling

from mp_gym.policies._coupling_bridge import PythonCouplingBridge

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


# --- quaternion helpers exposed for the parity tests -------------------------------------------

ctypedef void (*_unary_fn)(const double* a, double* out) noexcept nogil
ctypedef void (*_binary_fn)(const double* a, const double* b, double* out) noexcept nogil


cdef object _unary(_unary_fn fn, const double[::1] a, Py_ssize_t n_out):
    out = np.empty(n_out)
    cdef double[::1] o = out
    fn(&a[0], &o[0])
    return out


cdef object _binary(_binary_fn fn, const double[::1] a, const double[::1] b, Py_ssize_t n_out):
    out = np.empty(n_out)
    cdef double[::1] o = out
    fn(&a[0], &b[0], &o[0])
    return out


def quaternion_product(const double[::1] p, const double[::1] q):
    return _binary(q_mul, p, q, 4)


def quaternion_conjugate(const double[::1] q):
    return _unary(q_conj, q, 4)


def quaternion_log(const double[::1] q):
    return _unary(q_log, q, 3)


def quaternion_exp(const double[::1] r):
    return _unary(q_exp, r, 4)


def quaternion_error(const double[::1] g, const double[::1] q):
    return _binary(q_error, g, q, 3)


def quaternion_rotate(const double[::1] q, const double[::1] v):
    return _binary(q_rotate, q, v, 3)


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
            "alpha_y": contiguous(alpha_y, (6 * a,)),
            "beta_y": contiguous(beta_y, (6 * a,)),
            "centers": contiguous(centers, (m,)),
            "widths": contiguous(widths, (m,)),
            "weights": contiguous(weights, (6 * a, m)),
            "start_y": contiguous(start_y, (7 * a,)),
            "goal_y": contiguous(goal_y, (7 * a,)),
        }
        self._refs = refs
        self.it.p.alpha_y = data_ptr(refs["alpha_y"])
        self.it.p.beta_y = data_ptr(refs["beta_y"])
        self.it.p.centers = data_ptr(refs["centers"])
        self.it.p.widths = data_ptr(refs["widths"])
        self.it.p.weights = data_ptr(refs["weights"])
        self.it.p.start_y = data_ptr(refs["start_y"])
        self.it.p.goal_y = data_ptr(refs["goal_y"])
        sync_position(&self.it)

    def set_scalars(self, double execution_time, double alpha_z, double p_gain,
                    bint smooth_scaling):
        self.it.p.tau = execution_time
        self.it.p.alpha_z = alpha_z
        self.it.p.p_gain = p_gain
        self.it.p.smooth_scaling = smooth_scaling
        sync_position(&self.it)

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
        # returns the Python bridge (kept alive by the caller) or None
        pos_fn[0] = NULL
        fn[0] = NULL
        ctx[0] = NULL
        if coupling is None:
            return None
        spec = getattr(coupling, "_kernel_spec", None)
        if self.it.p.n_arms == 2 and spec is not None and builtin_pose_coupling(spec[0]) != NULL:
            fn[0] = builtin_pose_coupling(spec[0])
            ctx[0] = <void*>data_ptr(spec[1])
            return None
        if self.it.p.n_arms == 1:
            adapter = PythonCouplingBridge(coupling, 3, 3, 3)
            pos_fn[0] = python_coupling
        else:
            adapter = PythonCouplingBridge(coupling, 14, 12, 12)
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
            raise adapter.error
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
            raise adapter.error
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
                    sync_position(&it)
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

