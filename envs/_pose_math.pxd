# Small matrix helpers (row-major 3x3 matrices; rotation matrix -> quaternion w, x, y, z) and a
# 6x6 Cholesky solve, shared by the compiled controller kernels; inline, no Python objects,
# nogil. Quaternion algebra lives in policies/_quaternion.pxd (the one C quaternion header).

from libc.math cimport cos, sin, sqrt


cdef inline void mat2quat(const double* R, double* q) noexcept nogil:
    cdef double tr = R[0] + R[4] + R[8], s
    if tr > 0:
        s = 0.5 / sqrt(tr + 1.0)
        q[0] = 0.25 / s; q[1] = (R[7] - R[5]) * s; q[2] = (R[2] - R[6]) * s
        q[3] = (R[3] - R[1]) * s
    elif R[0] > R[4] and R[0] > R[8]:
        s = 2.0 * sqrt(1.0 + R[0] - R[4] - R[8])
        q[0] = (R[7] - R[5]) / s; q[1] = 0.25 * s; q[2] = (R[1] + R[3]) / s
        q[3] = (R[2] + R[6]) / s
    elif R[4] > R[8]:
        s = 2.0 * sqrt(1.0 + R[4] - R[0] - R[8])
        q[0] = (R[2] - R[6]) / s; q[1] = (R[1] + R[3]) / s; q[2] = 0.25 * s
        q[3] = (R[5] + R[7]) / s
    else:
        s = 2.0 * sqrt(1.0 + R[8] - R[0] - R[4])
        q[0] = (R[3] - R[1]) / s; q[1] = (R[2] + R[6]) / s; q[2] = (R[5] + R[7]) / s
        q[3] = 0.25 * s
    if q[0] < 0:
        q[0] = -q[0]; q[1] = -q[1]; q[2] = -q[2]; q[3] = -q[3]


cdef inline void mat_mul3(const double* A, const double* B, double* C) noexcept nogil:
    cdef int i, j
    for i in range(3):
        for j in range(3):
            C[3 * i + j] = A[3 * i] * B[j] + A[3 * i + 1] * B[3 + j] + A[3 * i + 2] * B[6 + j]


cdef inline void mat_vec3(const double* A, const double* v, double* out) noexcept nogil:
    out[0] = A[0] * v[0] + A[1] * v[1] + A[2] * v[2]
    out[1] = A[3] * v[0] + A[4] * v[1] + A[5] * v[2]
    out[2] = A[6] * v[0] + A[7] * v[1] + A[8] * v[2]


cdef inline void axis_rot(const double* u, double t, double* R) noexcept nogil:
    cdef double c = cos(t), s = sin(t), v = 1.0 - c
    R[0] = c + u[0] * u[0] * v; R[1] = u[0] * u[1] * v - u[2] * s
    R[2] = u[0] * u[2] * v + u[1] * s
    R[3] = u[1] * u[0] * v + u[2] * s; R[4] = c + u[1] * u[1] * v
    R[5] = u[1] * u[2] * v - u[0] * s
    R[6] = u[2] * u[0] * v - u[1] * s; R[7] = u[2] * u[1] * v + u[0] * s
    R[8] = c + u[2] * u[2] * v


cdef inline int cholesky_solve6(double* A, double* b) noexcept nogil:
    """Solve A x = b in place (A symmetric positive definite 6x6, overwritten by L)."""
    cdef int i, j, k
    cdef double s
    for j in range(6):
        s = A[6 * j + j]
        for k in range(j):
            s -= A[6 * j + k] * A[6 * j + k]
        if s <= 0:
            return -1
        A[6 * j + j] = sqrt(s)
        for i in range(j + 1, 6):
            s = A[6 * i + j]
            for k in range(j):
                s -= A[6 * i + k] * A[6 * j + k]
            A[6 * i + j] = s / A[6 * j + j]
    for i in range(6):
        s = b[i]
        for k in range(i):
            s -= A[6 * i + k] * b[k]
        b[i] = s / A[6 * i + i]
    for i in range(5, -1, -1):
        s = b[i]
        for k in range(i + 1, 6):
            s -= A[6 * k + i] * b[k]
        b[i] = s / A[6 * i + i]
    return 0
