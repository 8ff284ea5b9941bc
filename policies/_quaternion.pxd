# Inline unit-quaternion numerics (w-first, Hamilton convention), cimported by the Cartesian
# kernels. The equations are documented on the Python side (policies/_pose.py,
# policies/_cartesian_dmp.py). Output pointers must not alias the inputs unless stated.
from libc.math cimport atan2, cos, fabs, sin, sqrt


cdef inline void q_mul(const double* p, const double* q, double* out) noexcept nogil:
    # Hamilton product p (x) q
    out[0] = p[0] * q[0] - p[1] * q[1] - p[2] * q[2] - p[3] * q[3]
    out[1] = p[0] * q[1] + p[1] * q[0] + p[2] * q[3] - p[3] * q[2]
    out[2] = p[0] * q[2] - p[1] * q[3] + p[2] * q[0] + p[3] * q[1]
    out[3] = p[0] * q[3] + p[1] * q[2] - p[2] * q[1] + p[3] * q[0]


cdef inline void q_conj(const double* q, double* out) noexcept nogil:
    out[0] = q[0]
    out[1] = -q[1]
    out[2] = -q[2]
    out[3] = -q[3]


cdef inline void q_mul_conj(const double* p, const double* q, double* out) noexcept nogil:
    # p (x) conj(q)
    cdef double c[4]
    q_conj(q, c)
    q_mul(p, c, out)


cdef inline void q_log(const double* q, double* r) noexcept nogil:
    # rotation vector of a unit quaternion, short way: angle 2 atan2(|v|, |w|) in [0, pi]
    cdef double s = sqrt(q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    cdef double w = q[0]
    cdef double sign = -1.0 if w < 0.0 else 1.0
    cdef double scale
    if s > 1e-10:
        scale = 2.0 * atan2(s, fabs(w)) / s
    else:
        # atan2(s, |w|) / s = (1 - s^2 / (3 w^2)) / |w| + O(s^4): the correction is < 1e-20
        scale = 2.0 / fabs(w) if w != 0.0 else 0.0
    scale = sign * scale
    r[0] = scale * q[1]
    r[1] = scale * q[2]
    r[2] = scale * q[3]


cdef inline void q_exp(const double* r, double* q) noexcept nogil:
    # unit quaternion of a rotation vector: (cos(a/2), sin(a/2) r / a), a = |r|
    cdef double a = sqrt(r[0] * r[0] + r[1] * r[1] + r[2] * r[2])
    cdef double scale
    if a < 1e-5:
        # sin(a/2)/a = 1/2 - a^2/48 + a^4/3840 - ...: truncation < 3e-24
        scale = 0.5 - a * a / 48.0
    else:
        scale = sin(0.5 * a) / a
    q[0] = cos(0.5 * a)
    q[1] = scale * r[0]
    q[2] = scale * r[1]
    q[3] = scale * r[2]


cdef inline double q_norm(const double* q) noexcept nogil:
    return sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])


cdef inline int q_normalize_checked(double* q, double tolerance) noexcept nogil:
    # normalise in place if | |q| - 1 | <= tolerance; returns 1 (q untouched) otherwise,
    # in particular for a zero quaternion: nothing is normalised silently
    cdef double n = q_norm(q)
    if not (fabs(n - 1.0) <= tolerance):
        return 1
    q[0] /= n
    q[1] /= n
    q[2] /= n
    q[3] /= n
    return 0


cdef inline void q_error(const double* g, const double* q, double* r) noexcept nogil:
    # orientation error Log(g (x) conj(q)) (Ude et al. 2014, eq. 17), short way
    cdef double d[4]
    q_mul_conj(g, q, d)
    q_log(d, r)


cdef inline void q_integrate(double* q, const double* omega, double h) noexcept nogil:
    # q <- Exp(h omega) (x) q, renormalised (keeps |q| = 1 to rounding over long rollouts)
    cdef double r[3]
    cdef double e[4]
    cdef double out[4]
    cdef double n
    r[0] = h * omega[0]
    r[1] = h * omega[1]
    r[2] = h * omega[2]
    q_exp(r, e)
    q_mul(e, q, out)
    n = q_norm(out)
    q[0] = out[0] / n
    q[1] = out[1] / n
    q[2] = out[2] / n
    q[3] = out[3] / n


cdef inline void q_rotate(const double* q, const double* v, double* out) noexcept nogil:
    # R(q) v = v + 2 w (u x v) + 2 u x (u x v), u the vector part
    cdef double cx = q[2] * v[2] - q[3] * v[1]
    cdef double cy = q[3] * v[0] - q[1] * v[2]
    cdef double cz = q[1] * v[1] - q[2] * v[0]
    out[0] = v[0] + 2.0 * (q[0] * cx + q[2] * cz - q[3] * cy)
    out[1] = v[1] + 2.0 * (q[0] * cy + q[3] * cx - q[1] * cz)
    out[2] = v[2] + 2.0 * (q[0] * cz + q[1] * cy - q[2] * cx)


cdef inline void q_rotate_inverse(const double* q, const double* v, double* out) noexcept nogil:
    # R(q)^T v
    cdef double c[4]
    q_conj(q, c)
    q_rotate(c, v, out)


cdef inline void q_slerp(const double* q0, const double* q1, double u, double* out) noexcept nogil:
    # q0 (x) Exp(u Log(conj(q0) (x) q1)), short way, renormalised
    cdef double c[4]
    cdef double d[4]
    cdef double r[3]
    cdef double e[4]
    cdef double n
    q_conj(q0, c)
    q_mul(c, q1, d)
    q_log(d, r)
    r[0] *= u
    r[1] *= u
    r[2] *= u
    q_exp(r, e)
    q_mul(q0, e, out)
    n = q_norm(out)
    out[0] /= n
    out[1] /= n
    out[2] /= n
    out[3] /= n
