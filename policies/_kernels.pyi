# Type stub of the compiled DMP-family kernels (policies/_kernels.pyx).
# The Python classes in policies/ validate all inputs; these only compute.
from typing import TypedDict, Unpack

import numpy as np

class KernelArrays(TypedDict):
    """The owner's arrays that a kernel's ``bind`` keeps by pointer (C-contiguous float64)."""

    alpha_y: np.ndarray
    beta_y: np.ndarray
    centers: np.ndarray
    widths: np.ndarray
    weights: np.ndarray
    start_y: np.ndarray
    goal_y: np.ndarray

EULER: int
RK4: int
GOAL_FIXED: int
GOAL_QUINTIC: int
COUPLING_NONE: int
COUPLING_PYTHON: int
COUPLING_OBSTACLE_2D: int
COUPLING_OBSTACLE_3D: int
COUPLING_POS1D: int
COUPLING_POS3D: int
STATUS_OK: int
STATUS_CALLBACK_ERROR: int
STATUS_NON_FINITE: int
STATUS_BAD_INPUT: int

def evaluate_builtin_coupling(
    kind: int, params: np.ndarray, y: np.ndarray, yd: np.ndarray
) -> tuple[np.ndarray, np.ndarray]: ...
def evaluate_builtin_coupling_batch(
    kind: int, params: np.ndarray, Y: np.ndarray, Yd: np.ndarray
) -> tuple[np.ndarray, np.ndarray]: ...

class DMPKernel:
    current_y: np.ndarray
    current_yd: np.ndarray
    t: float
    last_t: float
    dt: float
    int_dt: float
    def __init__(self, n_dims: int, n_weights: int) -> None: ...
    def bind(
        self, *, goal_poly: np.ndarray | None = ..., **arrays: Unpack[KernelArrays]
    ) -> None: ...
    def set_scalars(
        self, execution_time: float, alpha_z: float, p_gain: float, smooth_scaling: bool,
        goal_mode: int,
    ) -> None: ...
    def invalidate(self) -> None: ...
    def set_coupling(self, kind: int, params: np.ndarray) -> None: ...
    def reset(self, start_yd: np.ndarray) -> None: ...
    def step(
        self, last_y: np.ndarray, integrator: int, coupling: object
    ) -> tuple[int, np.ndarray | None, np.ndarray | None]: ...
    def open_loop(
        self, T: np.ndarray, Y: np.ndarray, Yd: np.ndarray, integrator: int, coupling: object
    ) -> int: ...
    def open_loop_batch(
        self, T: np.ndarray, weights: np.ndarray, goals: np.ndarray,
        execution_times: np.ndarray, goal_polys: np.ndarray, start_yd: np.ndarray,
        Y: np.ndarray, integrator: int,
    ) -> int: ...

def state_following_rollout(
    kernel: DMPKernel, T: np.ndarray, Y: np.ndarray, Yd: np.ndarray, coupling: object
) -> int: ...
def orientation_spring_damper_rollout(
    T: np.ndarray, Q: np.ndarray, W: np.ndarray, goal: np.ndarray, k: float, c: float,
    int_dt: float,
) -> int: ...
