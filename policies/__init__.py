"""Movement primitives as parametric policies.

The API matches the ``movement_primitives`` library (0.9.1) so its users can switch by changing
imports; see ``docs/compatibility.md`` for the deliberate differences. This package imports
only numpy, scipy and pytransform3d (never mujoco, gymnasium, torch or cma).
"""

# --- canonical system, forcing term, DMP family (issue: DMP core) ---

# --- Cartesian and dual Cartesian DMPs, pose toolkit (issue: Cartesian DMPs) ---

# --- ProMP, contextual ProMP, ProDMP, persistence (issue: ProMP) ---

__all__: list[str] = []
