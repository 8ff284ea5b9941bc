# Array helpers shared by the kernel modules (cimported by bare name).
cimport numpy as cnp
import numpy as np


cdef inline object contiguous(object array, tuple shape):
    # the owner's arrays are bound by pointer: they must be C-contiguous float64
    if not isinstance(array, np.ndarray) or array.dtype != np.float64 \
            or not array.flags.c_contiguous or array.shape != shape:
        raise ValueError(f"kernel arrays must be C-contiguous float64 of shape {shape}")
    return array


cdef inline const double* data_ptr(object array):
    cdef cnp.ndarray a = array
    return <const double*>cnp.PyArray_DATA(a)
