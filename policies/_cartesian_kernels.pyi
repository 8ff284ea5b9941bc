# Type stub of the compiled Cartesian kernels (policies/_cartesian_kernels.pyx).
from typing import Unpack

import numpy as np
import numpy.typing as npt

from mp_gym.policies._kernels import KernelArrays

EULER: int
RK4: int
COUPLING_NONE: int
COUPLING_PYTHON: int
COUPLING_DUAL_DISTANCE: int
COUPLING_DUAL_POSE: int
COUPLING_DUAL_TRAJECTORY: int
STATUS_BAD_QUATERNION: int
STATUS_BAD_INPUT: int

def quaternion_product(p: npt.NDArray[np.float64], q: npt.NDArray[np.float64]) -> np.ndarray: ...
def quaternion_conjugate(q: npt.NDArray[np.float64]) -> np.ndarray: ...
def quaternion_log(q: npt.NDArray[np.float64]) -> np.ndarray: ...
def quaternion_exp(r: npt.NDArray[np.float64]) -> np.ndarray: ...
def quaternion_error(g: npt.NDArray[np.float64], q: npt.NDArray[np.float64]) -> np.ndarray: ...
def quaternion_rotate(q: npt.NDArray[np.float64], v: npt.NDArray[np.float64]) -> np.ndarray: ...
def quaternion_slerp(
    q0: npt.NDArray[np.float64], q1: npt.NDArray[np.float64], u: float
) -> np.ndarray: ...
def quaternion_normalize_checked(
    q: npt.NDArray[np.float64], tolerance: float
) -> tuple[int, np.ndarray]: ...
def evaluate_dual_coupling(
    kind: int,
    params: npt.NDArray[np.float64],
    y: npt.NDArray[np.float64],
    yd: npt.NDArray[np.float64],
    t: float = 0.0,
) -> tuple[np.ndarray, np.ndarray]: ...

class PoseDMPKernel:
    current_y: np.ndarray
    current_yd: np.ndarray
    t: float
    dt: float
    int_dt: float
    def __init__(self, n_arms: int, n_weights: int) -> None: ...
    def bind(self, **arrays: Unpack[KernelArrays]) -> None: ...
    def set_scalars(
        self, execution_time: float, alpha_z: float, p_gain: float, smooth_scaling: bool
    ) -> None: ...
    def set_coupling(self, kind: int, params: npt.ArrayLike) -> None: ...
    def reset(self, start_yd: npt.ArrayLike) -> None: ...
    def step(
        self, last_y: np.ndarray, last_yd: np.ndarray, integrator: int, coupling: object
    ) -> int: ...
    def open_loop(
        self, T: np.ndarray, Y: np.ndarray, Yd: np.ndarray, integrator: int, coupling: object
    ) -> int: ...
    def open_loop_batch(
        self,
        T: np.ndarray,
        weights: np.ndarray,
        goals: np.ndarray,
        execution_times: np.ndarray,
        start_yd: np.ndarray,
        Y: np.ndarray,
        integrator: int,
    ) -> int: ...
