"""The primitive names of the episodic envs, and which of them can re-plan.

- ``"CartesianDMP"``, ``"DualCartesianDMP"``: the compiled DMPs of :mod:`mp_gym.policies`.
- ``"ProMP"``: :class:`~mp_gym._episodic._promp_pose.PoseProMP` (the mean of a ProMP over the
  pose); ``"DualProMP"``: :class:`~mp_gym._episodic._dual_pose.DualPoseProMP`.
- ``"ProDMP"``: :class:`~mp_gym._episodic._prodmp_pose.PoseProDMP` (a ProDMP on position and
  rotation vector); ``"DualProDMP"``: :class:`~mp_gym._episodic._dual_pose.DualPoseProDMP`.
- ``"<name>-Replan"`` (only ``ProDMP`` and ``DualProDMP``): the same primitive re-planned
  from the measured TCP state every :data:`DEFAULT_REPLAN_EVERY` control steps (the ids
  ``mp_gym/<Task>-ProDMP-Replan-v0``).
"""

from __future__ import annotations

__all__ = ["DEFAULT_REPLAN_EVERY", "REPLANNABLE", "REPLAN_SUFFIX", "check_replannable",
           "pose_primitive_class", "split_primitive"]

REPLAN_SUFFIX = "-Replan"
REPLANNABLE = ("ProDMP", "DualProDMP")
"""Primitives whose segments start from a measured position *and* velocity."""
DEFAULT_REPLAN_EVERY = 25
"""Control steps between replans of the ``-Replan`` ids (0.5 s at 50 Hz; divides the 200
steps of PandaBoxPush and DualPandaPanelRotate and the 125 of PandaReach)."""

_NO_BOUNDARY = ("the ProMP's mean trajectory is fixed by its weights: it has no boundary "
                "conditions, so a segment cannot start from a measured velocity")
_NO_SEGMENTS = ("the episodic DMPs integrate from t = 0 without a closed form for a segment "
                "that starts mid-movement (not implemented)")
_WHY_NOT = {"ProMP": _NO_BOUNDARY, "DualProMP": _NO_BOUNDARY,
            "CartesianDMP": _NO_SEGMENTS, "DualCartesianDMP": _NO_SEGMENTS}


def pose_primitive_class(name: str) -> type | None:
    """The episodic wrapper class of a primitive name, or ``None`` for a class of
    :mod:`mp_gym.policies` (the DMPs)."""
    if name == "ProMP":
        from mp_gym._episodic._promp_pose import PoseProMP

        return PoseProMP
    if name == "ProDMP":
        from mp_gym._episodic._prodmp_pose import PoseProDMP

        return PoseProDMP
    if name in ("DualProMP", "DualProDMP"):
        from mp_gym._episodic import _dual_pose

        return getattr(_dual_pose, "DualPose" + name[4:])
    return None


def split_primitive(name: str) -> tuple[str, bool]:
    """``"ProDMP-Replan"`` -> ``("ProDMP", True)``; ``"ProDMP"`` -> ``("ProDMP", False)``."""
    if name.endswith(REPLAN_SUFFIX):
        return name[: -len(REPLAN_SUFFIX)], True
    return name, False


def check_replannable(name: str) -> None:
    """``ValueError`` when the primitive ``name`` cannot re-plan from the measured state."""
    if name not in REPLANNABLE:
        raise ValueError(f"`replan_every` needs a primitive whose segments start from the "
                         f"measured position and velocity, one of {list(REPLANNABLE)}; "
                         f"{name!r} cannot: {_WHY_NOT.get(name, 'unknown primitive')}")
