"""Panel object, pre-attached weld grasps with internal-force measurement, panel-frame demo.

Pieces of :mod:`mp_gym.envs.dual_panda_panel_rotate` that need no robot:

- :func:`add_panel` builds a rectangular panel (free body) with two handles and the grasp sites
  ``panel_grasp_left`` / ``panel_grasp_right`` at ``±grasp_offset(width)`` along its x axis;
- :class:`WeldGrasps` adds soft weld equalities between TCP sites and grasp sites, measures the
  force each weld exerts on the panel and the internal (squeeze/shear) force, and breaks the
  welds (the panel drops) when the internal force exceeds a limit;
- :func:`panel_rotation_trajectory` rotates the panel frame about its normal with a
  minimum-jerk angle and returns both grasp poses, which are fixed in the panel frame.

The internal force is the force part of the internal wrench of the symmetric ("virtual stick")
decomposition of two-arm grasps (Uchiyama & Dauchez 1988),
:math:`f_{int} = \\tfrac12 (f_L - f_R)`, where :math:`f_L, f_R` are the world-frame forces the
two welds exert on the panel; its norm is reported and limited.
"""

from __future__ import annotations

from collections.abc import Sequence

import mujoco
import numpy as np

from mp_gym._checks import check_positive

__all__ = [
    "GRASP_SITES",
    "WeldGrasps",
    "add_panel",
    "grasp_offset",
    "minimum_jerk",
    "panel_grasp_frames",
    "panel_rotation_trajectory",
]

GRASP_SITES = ("panel_grasp_left", "panel_grasp_right")
HANDLE_INSET = 0.015  # grasp site distance (m) inside each short edge of the panel
HANDLE_HEIGHT = 0.04  # handle height (m) above the panel's top surface
PANEL_THICKNESS = 0.012
PANEL_DEPTH = 0.2


def grasp_offset(width: float) -> float:
    """Distance (m) of each grasp site from the panel centre along the panel's x axis."""
    return 0.5 * width - HANDLE_INSET


def add_panel(
    parent: mujoco.MjsBody,
    width: float,
    *,
    pos: Sequence[float] = (0.0, 0.0, 0.0),
    quat: Sequence[float] = (1.0, 0.0, 0.0, 0.0),
    mass: float = 0.8,
    grasp_yaw: float = 0.0,
    name: str = "panel",
) -> mujoco.MjsBody:
    """Add a panel body (free joint ``<name>_free``) with two handles and two grasp sites.

    Parameters
    ----------
    parent : mujoco.MjsBody
        Usually the world body of the scene spec.
    width : float
        Length of the panel along its x axis (m); the grasp sites sit
        :func:`grasp_offset` from the centre. Its depth is 0.2 m, its thickness 12 mm.
    pos, quat : sequence of float
        Pose of the panel frame (centre of the plate; z is the normal, wxyz quaternion).
    mass : float
        Total mass (kg), spread over the plate and the handles.
    grasp_yaw : float
        Hand yaw of the grasp frames (see :func:`panel_grasp_frames`); the grasp sites carry
        these frames, since a site weld aligns the TCP frame with the site frame.
    name : str
        Body name; the sites are ``<name>_grasp_left/right`` and ``<name>_centre``.
    """
    width = check_positive(width, "width")
    if width <= 4 * HANDLE_INSET:
        raise ValueError(f"`width` must be > {4 * HANDLE_INSET} m; got {width}")
    mass = check_positive(mass, "mass")
    body = parent.add_body(name=name, pos=list(pos), quat=list(quat))
    body.add_freejoint(name=f"{name}_free")
    box = mujoco.mjtGeom.mjGEOM_BOX
    body.add_geom(
        name=f"{name}_plate", type=box, size=[width / 2, PANEL_DEPTH / 2, PANEL_THICKNESS / 2],
        mass=0.8 * mass, rgba=[0.3, 0.55, 0.8, 1.0],
    )
    off = grasp_offset(width)
    frames = panel_grasp_frames(width, grasp_yaw)
    for k, (side, sign) in enumerate((("left", 1.0), ("right", -1.0))):
        body.add_geom(
            name=f"{name}_handle_{side}", type=box, size=[0.008, 0.04, HANDLE_HEIGHT / 2],
            pos=[sign * off, 0.0, PANEL_THICKNESS / 2 + HANDLE_HEIGHT / 2], mass=0.1 * mass,
            rgba=[0.2, 0.2, 0.25, 1.0],
        )
        site_quat = np.zeros(4)
        mujoco.mju_mat2Quat(site_quat, frames[k, :3, :3].ravel())
        body.add_site(
            name=f"{name}_grasp_{side}", pos=list(frames[k, :3, 3]), quat=list(site_quat),
            size=[0.008], rgba=[1, 0.6, 0, 1], group=4,
        )
    body.add_site(name=f"{name}_centre", size=[0.006], rgba=[1, 1, 1, 1], group=4)
    return body


def panel_grasp_frames(width: float, grasp_yaw: float = 0.0) -> np.ndarray:
    """Both grasp poses in the panel frame, shape (2, 4, 4) (left, right).

    The TCP's z axis points down onto the handle (opposite the panel normal); ``grasp_yaw``
    turns the hand about that axis relative to the panel's x axis.
    """
    off = grasp_offset(width)
    c, s = np.cos(grasp_yaw), np.sin(grasp_yaw)
    # columns: TCP x, y, z axes in the panel frame (z down, x along panel y at grasp_yaw = 0)
    rot = np.array([[c, s, 0.0], [s, -c, 0.0], [0.0, 0.0, -1.0]])  # R_z(yaw) diag(1, -1, -1)
    frames = np.tile(np.eye(4), (2, 1, 1))
    height = PANEL_THICKNESS / 2 + 0.75 * HANDLE_HEIGHT
    for i, sign in enumerate((1.0, -1.0)):
        frames[i, :3, :3] = rot
        frames[i, :3, 3] = (sign * off, 0.0, height)
    return frames


def minimum_jerk(tau: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Minimum-jerk phase and its derivative (Flash & Hogan 1985).

    .. math:: s = 10\\tau^3 - 15\\tau^4 + 6\\tau^5,\\qquad
              \\frac{ds}{d\\tau} = 30\\tau^2 (1 - \\tau)^2
    """
    tau = np.clip(np.asarray(tau, dtype=float), 0.0, 1.0)
    return tau**3 * (10 - 15 * tau + 6 * tau**2), 30 * tau**2 * (1 - tau) ** 2


def _rotz(angle: np.ndarray) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    out = np.zeros((*np.shape(angle), 3, 3))
    out[..., 0, 0], out[..., 0, 1], out[..., 1, 0], out[..., 1, 1] = c, -s, s, c
    out[..., 2, 2] = 1.0
    return out


def panel_rotation_trajectory(
    panel_pose: np.ndarray, grasps: np.ndarray, angle: float, duration: float, times: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Rotate the panel frame about its normal by ``angle`` with a minimum-jerk profile.

    .. math:: T_{W,G_i}(t) = T_{W,P_0}\\, R_z(\\theta(t))\\, T_{P,G_i},\\qquad
              \\theta(t) = \\theta_f\\, s(t / T)

    Parameters
    ----------
    panel_pose : ndarray, shape (4, 4)
        Initial panel frame in the world.
    grasps : ndarray, shape (2, 4, 4)
        Grasp frames in the panel frame (:func:`panel_grasp_frames`).
    angle : float
        Final rotation about the panel normal (rad, counter-clockwise positive).
    duration : float
        Duration of the rotation (s); the panel holds still afterwards.
    times : ndarray, shape (n,)
        Sample times (s).

    Returns
    -------
    grasp_poses : ndarray, shape (n, 2, 4, 4)
        World grasp frames (left, right) over time.
    theta : ndarray, shape (n,)
        Panel angle.
    omega : ndarray, shape (n,)
        Panel angular velocity about the normal (rad/s).
    """
    s, ds = minimum_jerk(np.asarray(times) / duration)
    theta, omega = angle * s, angle * ds / duration
    panel = np.einsum("ij,njk->nik", panel_pose, _homogeneous(_rotz(theta)))
    return np.einsum("nij,gjk->ngik", panel, grasps), theta, omega


def _homogeneous(rot: np.ndarray) -> np.ndarray:
    out = np.zeros((*rot.shape[:-2], 4, 4))
    out[..., :3, :3] = rot
    out[..., 3, 3] = 1.0
    return out


class WeldGrasps:
    """Two soft weld equalities (TCP site ↔ grasp site) that break above an internal-force limit.

    Call :meth:`add` on the spec before compiling, :meth:`bind` with the compiled model, then
    :meth:`forces` / :meth:`internal_force` / :meth:`enforce_limit` on each measured state.

    Parameters
    ----------
    tcp_sites, grasp_sites : sequence of str
        Two site names each (left, right).
    limit : float
        Internal force (N) above which both welds break.
    solref : (float, float)
        Weld softness: time constant (s) and damping ratio. The default 0.04 s gives about
        6 N/mm against a rigid holder.
    """

    def __init__(
        self,
        tcp_sites: Sequence[str],
        grasp_sites: Sequence[str],
        *,
        limit: float = 50.0,
        solref: tuple[float, float] = (0.04, 1.0),
    ) -> None:
        if len(tcp_sites) != 2 or len(grasp_sites) != 2:
            raise ValueError("`tcp_sites` and `grasp_sites` must name two sites each")
        self.tcp_sites, self.grasp_sites = tuple(tcp_sites), tuple(grasp_sites)
        self.limit = check_positive(limit, "limit")
        self.solref = (
            check_positive(solref[0], "solref[0]"), check_positive(solref[1], "solref[1]")
        )
        self.names = ("weld_left", "weld_right")
        self.eq_ids = np.zeros(2, dtype=int)

    def add(self, spec: mujoco.MjSpec) -> None:
        """Add the two weld equalities (active) to ``spec``."""
        for name, tcp, grasp in zip(self.names, self.tcp_sites, self.grasp_sites, strict=True):
            eq = spec.add_equality(
                name=name, type=mujoco.mjtEq.mjEQ_WELD, objtype=mujoco.mjtObj.mjOBJ_SITE,
                name1=tcp, name2=grasp,
            )
            eq.solref = list(self.solref)

    def bind(self, model: mujoco.MjModel) -> None:
        """Resolve the equality ids in the compiled model."""
        self.eq_ids = np.array([model.equality(n).id for n in self.names])

    def attached(self, data: mujoco.MjData) -> bool:
        """``True`` while both welds are active."""
        return bool(np.all(data.eq_active[self.eq_ids]))

    def forces(self, data: mujoco.MjData) -> np.ndarray:
        """World-frame force (N) each weld exerts on the panel, shape (2, 3); zero when broken.

        The first three constraint rows of a weld are ``p_tcp - p_grasp`` in world coordinates;
        their force acts with the opposite sign on the second object, the panel.
        """
        out = np.zeros((2, 3))
        is_eq = data.efc_type[: data.nefc] == mujoco.mjtConstraint.mjCNSTR_EQUALITY
        for i, eq in enumerate(self.eq_ids):
            rows = np.flatnonzero(is_eq & (data.efc_id[: data.nefc] == eq))
            if rows.size >= 3:
                out[i] = -data.efc_force[rows[:3]]
        return out

    def internal_force(self, data: mujoco.MjData) -> float:
        """Norm of the internal force :math:`\\tfrac12 (f_L - f_R)` (N)."""
        f = self.forces(data)
        return float(0.5 * np.linalg.norm(f[0] - f[1]))

    def enforce_limit(self, data: mujoco.MjData) -> tuple[float, bool]:
        """Measure the internal force and break both welds if it exceeds the limit.

        Returns the internal force and whether the welds broke at this call.
        """
        force = self.internal_force(data)
        broke = force > self.limit and self.attached(data)
        if broke:
            data.eq_active[self.eq_ids] = 0
        return force, broke
