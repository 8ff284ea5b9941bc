# The C side of mp_gym.policies._coupling_bridge (a coupling term written in Python), cimported
# by bare name by the kernel modules: the integrators' callbacks copy the state into the
# bridge, call it with the GIL held and copy both terms out. Returns 1 (the exception kept in
# ``bridge.error``) when the coupling raises.
from libc.string cimport memcpy

from _buffers cimport data_ptr


cdef inline int call_bridge(object bridge, const double* y, const double* yd, double* cd,
                            double* cdd) noexcept:
    cdef const double* a
    cdef const double* b
    cdef Py_ssize_t i, n_out = bridge.n_out
    try:
        memcpy(<double*>data_ptr(bridge.y), y, len(bridge.y) * sizeof(double))
        memcpy(<double*>data_ptr(bridge.yd), yd, len(bridge.yd) * sizeof(double))
        terms = bridge.evaluate()
        a = data_ptr(terms[0])
        b = data_ptr(terms[1])
        for i in range(n_out):
            cd[i] = a[i]
            cdd[i] = b[i]
        return 0
    except BaseException as exc:
        bridge.error = exc
        return 1


cdef inline int python_coupling(void* ctx, Py_ssize_t n, const double* y, const double* yd,
                                double* cd, double* cdd) noexcept nogil:
    # signature of _dmp_core.coupling_fn (the position DMPs)
    with gil:
        return call_bridge(<object>ctx, y, yd, cd, cdd)


cdef inline int python_pose_coupling(void* ctx, double t, const double* y, const double* yd,
                                     double* cd, double* cdd) noexcept nogil:
    # signature of _pose_integrators.pose_coupling_fn (the dual Cartesian DMP)
    with gil:
        return call_bridge(<object>ctx, y, yd, cd, cdd)
