"""The slow path of the compiled integrators: a coupling term written in Python.

A coupling object without a built-in kernel (no ``_kernel_spec``) is called from inside the C
integrators through a :class:`PythonCouplingBridge`; the C side, which copies the state in
and the two terms out, is ``policies/_coupling_bridge.pxd``, shared by ``_kernels.pyx``
and ``_cartesian_kernels.pyx``. An exception of the coupling is kept in ``error`` and
re-raised by the kernel after the integrator has stopped.
"""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["PythonCouplingBridge"]


class PythonCouplingBridge:
    """Calls ``coupling.coupling(y, yd)`` of a user object for a compiled integrator.

    Parameters
    ----------
    coupling : object
        Has ``coupling(y, yd) -> (cd, cdd)``; each term broadcasts to shape (n_out,).
    n_y, n_yd : int
        Lengths of the state and its derivative handed to the coupling.
    n_out : int
        Length of each returned term.
    """

    __slots__ = ("coupling", "error", "n_out", "y", "yd")

    def __init__(self, coupling: Any, n_y: int, n_yd: int, n_out: int) -> None:
        self.coupling = coupling
        self.y = np.empty(n_y)
        self.yd = np.empty(n_yd)
        self.n_out = n_out
        self.error: BaseException | None = None

    def evaluate(self) -> tuple[np.ndarray, np.ndarray]:
        """The coupling at the state in ``y``, ``yd`` (copies are passed): C-contiguous terms."""
        result = self.coupling.coupling(self.y.copy(), self.yd.copy())
        shape = (self.n_out,)
        return (np.ascontiguousarray(np.broadcast_to(np.asarray(result[0], dtype=np.float64),
                                                     shape)),
                np.ascontiguousarray(np.broadcast_to(np.asarray(result[1], dtype=np.float64),
                                                     shape)))
