# Built-in coupling terms of the DMP kernel (Gams et al. 2013; Ijspeert et al. 2013,
# eq. 4.12), cimported by bare name. Kinds: 2 obstacle 2-D, 3 obstacle 3-D, 4 pos 1-D to 1-D,
# 5 pos 3-D to 3-D (the Python classes in policies/_coupling.py document the equations).
from libc.math cimport acos, exp, sqrt

from _dmp_core cimport coupling_fn


cdef inline double obstacle_angle_term(const double* diff, const double* yd, Py_ssize_t n,
                                       double beta, double* theta_out) noexcept nogil:
    cdef Py_ssize_t i
    cdef double dot = 0.0, nd = 0.0, nv = 0.0, c
    for i in range(n):
        dot += diff[i] * yd[i]
        nd += diff[i] * diff[i]
        nv += yd[i] * yd[i]
    c = dot / (sqrt(nd) * sqrt(nv) + 1e-10)
    if c > 1.0:
        c = 1.0
    elif c < -1.0:
        c = -1.0
    theta_out[0] = acos(c)
    return theta_out[0] * exp(-beta * theta_out[0])


cdef inline int coupling_obstacle_2d(void* ctx, Py_ssize_t n, const double* y, const double* yd,
                              double* cd, double* cdd) noexcept nogil:
    # params: obstacle (2), gamma, beta. The velocity is rotated by +-90 degrees about the
    # axis (o - y) x yd, i.e. towards the side away from the obstacle.
    cdef const double* q = <const double*>ctx
    cdef double diff[2]
    cdef double theta, scale, cross
    diff[0] = q[0] - y[0]
    diff[1] = q[1] - y[1]
    scale = q[2] * obstacle_angle_term(diff, yd, 2, q[3], &theta)
    cross = diff[0] * yd[1] - diff[1] * yd[0]
    if cross > 0.0:
        cdd[0] = -scale * yd[1]
        cdd[1] = scale * yd[0]
    elif cross < 0.0:
        cdd[0] = scale * yd[1]
        cdd[1] = -scale * yd[0]
    else:
        # no rotation axis (yd zero or parallel to o - y): the rotation is the identity
        cdd[0] = scale * yd[0]
        cdd[1] = scale * yd[1]
    return 0


cdef inline int coupling_obstacle_3d(void* ctx, Py_ssize_t n, const double* y, const double* yd,
                              double* cd, double* cdd) noexcept nogil:
    # params: obstacle (3), gamma, beta. cdd = gamma R yd theta exp(-beta theta), R the
    # rotation by 90 degrees about r = (o - y) x yd (Rodrigues with r unit, r . yd = 0).
    cdef const double* q = <const double*>ctx
    cdef double diff[3]
    cdef double r[3]
    cdef double theta, scale, nr
    cdef Py_ssize_t i
    for i in range(3):
        diff[i] = q[i] - y[i]
    scale = q[3] * obstacle_angle_term(diff, yd, 3, q[4], &theta)
    r[0] = diff[1] * yd[2] - diff[2] * yd[1]
    r[1] = diff[2] * yd[0] - diff[0] * yd[2]
    r[2] = diff[0] * yd[1] - diff[1] * yd[0]
    nr = sqrt(r[0] * r[0] + r[1] * r[1] + r[2] * r[2])
    if nr == 0.0:
        # no rotation axis (yd zero or parallel to o - y): the rotation is the identity
        for i in range(3):
            cdd[i] = scale * yd[i]
        return 0
    for i in range(3):
        r[i] /= nr
    # R yd = yd cos(90) + (r x yd) sin(90) + r (r . yd)(1 - cos(90)), with r . yd = 0
    cdd[0] = scale * (r[1] * yd[2] - r[2] * yd[1])
    cdd[1] = scale * (r[2] * yd[0] - r[0] * yd[2])
    cdd[2] = scale * (r[0] * yd[1] - r[1] * yd[0])
    return 0


cdef inline int coupling_pos1d(void* ctx, Py_ssize_t n, const double* y, const double* yd,
                        double* cd, double* cdd) noexcept nogil:
    # params: desired distance, lf0, lf1, k, c1, c2 (Gams et al. 2013, virtual spring)
    cdef const double* q = <const double*>ctx
    cdef double f12 = q[3] * (-q[0] - (y[0] - y[1]))
    cd[0] = q[4] * f12 * q[1]
    cd[1] = -q[4] * f12 * q[2]
    cdd[0] = q[5] * q[4] * f12 * q[1]
    cdd[1] = -q[5] * q[4] * f12 * q[2]
    return 0


cdef inline int coupling_pos3d(void* ctx, Py_ssize_t n, const double* y, const double* yd,
                        double* cd, double* cdd) noexcept nogil:
    # params: desired distance (3), lf0, lf1, k, c1, c2
    cdef const double* q = <const double*>ctx
    cdef Py_ssize_t i
    cdef double f12
    for i in range(3):
        f12 = q[5] * (-q[i] - (y[i] - y[3 + i]))
        cd[i] = q[6] * f12 * q[3]
        cd[3 + i] = -q[6] * f12 * q[4]
        cdd[i] = q[7] * f12 * q[3]
        cdd[3 + i] = -q[7] * f12 * q[4]
    return 0


cdef inline coupling_fn builtin_coupling(int kind) noexcept nogil:
    if kind == 2:
        return coupling_obstacle_2d
    if kind == 3:
        return coupling_obstacle_3d
    if kind == 4:
        return coupling_pos1d
    if kind == 5:
        return coupling_pos3d
    return NULL
