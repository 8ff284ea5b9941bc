# Built-in coupling terms of the dual Cartesian DMP (Gams et al. 2013), cimported by
# policies/_cartesian_kernels.pyx; parameters are documented in policies/_dual_coupling.py.
from libc.math cimport sqrt
from libc.string cimport memcpy

from _pose_integrators cimport pose_coupling_fn
from _quaternion cimport q_conj, q_error, q_mul, q_rotate, q_rotate_inverse, q_slerp


# --- built-in dual couplings (Gams et al. 2013) ------------------------------------------------

cdef inline int coupling_dual_distance(void* ctx, double t, const double* y, const double* yd,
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


cdef inline int coupling_dual_pose(void* ctx, double t, const double* y, const double* yd,
                            double* cd, double* cdd) noexcept nogil:
    # params: gains (7, see pose_spring), desired right-in-left pose (7)
    cdef const double* q = <const double*>ctx
    pose_spring(q, q + 7, y, yd, cd, cdd)
    return 0


cdef inline int coupling_dual_trajectory(void* ctx, double t, const double* y, const double* yd,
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


cdef inline pose_coupling_fn builtin_pose_coupling(int kind) noexcept nogil:
    # kind codes 10 + index (COUPLING_DUAL_* of _cartesian_kernels.pyx); NULL for any other
    cdef pose_coupling_fn table[3]
    table[0] = coupling_dual_distance
    table[1] = coupling_dual_pose
    table[2] = coupling_dual_trajectory
    return table[kind - 10] if 10 <= kind <= 12 else NULL
