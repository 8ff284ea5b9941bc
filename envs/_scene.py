"""Scene composition with :class:`mujoco.MjSpec`: table, objects, one or two arms.

The public pieces, used by every task:

- :class:`RobotConfig` describes an arm (MJCF file, joint names, TCP site, limits, home);
  :func:`panda` and :func:`ur5e_like` return the shipped ones, :func:`robot_from_mjcf` plugs in
  any MJCF arm (bring-your-own-robot) and fails clearly when a joint or the site is missing.
- :class:`SceneBuilder` creates a spec with options (``dt = 0.002``, ``implicitfast``), lights,
  cameras and a table (top surface at ``z = 0``, robot bases on it), attaches arms with
  prefixes (``add_arm``), lets tasks add objects to ``builder.worldbody`` and compiles to a
  :class:`Scene` with one combined ``home`` keyframe.
- :class:`ArmInfo` holds the compiled indices of one arm (qpos/dof addresses, actuators, site,
  limits) that the controller and the tasks use.

Example
-------
>>> builder = SceneBuilder()
>>> _ = builder.add_arm(panda(), prefix="left_", pos=(0.0, 0.37, 0.0))
>>> _ = builder.add_arm(panda(), prefix="right_", pos=(0.0, -0.37, 0.0))
>>> scene = builder.compile()
>>> [arm.prefix for arm in scene.arms], scene.model.nu
(['left_', 'right_'], 16)
"""

from __future__ import annotations

import contextlib
import math
import warnings
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field

import mujoco
import numpy as np

from mp_gym._checks import check_positive, check_real, check_vector
from mp_gym.envs._robots import (
    PANDA_HOME,
    RobotConfig,
    actuator_of_joint,
    check_position_servos,
    panda,
    robot_from_mjcf,
    route_gravity_compensation,
    ur5e_like,
)
from mp_gym.envs._visual_meshes import apply_visual_meshes

__all__ = [
    "DUAL_ARM_Y",
    "PANDA_HOME",
    "ArmInfo",
    "RobotConfig",
    "Scene",
    "SceneBuilder",
    "panda",
    "robot_from_mjcf",
    "ur5e_like",
]

DUAL_ARM_Y = 0.37
"""Lateral base offset (m) of the left (+y) and right (-y) arm in dual-arm scenes."""

@dataclass(frozen=True, eq=False)
class ArmInfo:
    """Compiled indices and limits of one arm in a scene (all arrays are read-only).

    Attributes
    ----------
    prefix : str
        Name prefix of the arm's elements (``""``, ``"left_"``, ``"right_"``).
    robot : RobotConfig
    joint_ids, qpos_adr, dof_adr, actuator_ids : ndarray of int, shape (n,)
    site_id : int
        Id of the TCP site.
    gripper_actuator_id : int
        ``-1`` without gripper.
    joint_range : ndarray, shape (n, 2)
    velocity_limits, home_qpos, rest_qpos, kp, kv : ndarray, shape (n,)
    base_pos : ndarray, shape (3,)
    base_yaw : float
    """

    prefix: str
    robot: RobotConfig
    joint_ids: np.ndarray
    qpos_adr: np.ndarray
    dof_adr: np.ndarray
    actuator_ids: np.ndarray
    site_id: int
    gripper_actuator_id: int
    joint_range: np.ndarray
    velocity_limits: np.ndarray
    home_qpos: np.ndarray
    rest_qpos: np.ndarray
    kp: np.ndarray
    kv: np.ndarray
    base_pos: np.ndarray
    base_yaw: float
    root_body_id: int

    @property
    def n_joints(self) -> int:
        """Number of arm joints."""
        return len(self.joint_ids)


@dataclass(frozen=True, eq=False)
class Scene:
    """A compiled scene: the model, its arms and the combined ``home`` keyframe id."""

    model: mujoco.MjModel
    arms: tuple[ArmInfo, ...]
    home_key: int
    spec_xml: str = field(repr=False, default="")


@dataclass
class _PendingArm:
    robot: RobotConfig
    prefix: str
    pos: np.ndarray
    yaw: float


class SceneBuilder:
    """Compose a scene: options, lights, cameras, a table, arms and task objects.

    Parameters
    ----------
    timestep : float
        Physics step (s); the project default is 0.002 (500 Hz).
    table : bool
        Add the table (top surface at ``z = 0``, spanning x ∈ [−0.3, 1.1], y ∈ [−0.9, 0.9]).

    Notes
    -----
    Tasks add their objects to :attr:`worldbody` (a :class:`mujoco.MjsBody`) or anything else
    to :attr:`spec` before :meth:`compile`. Arms face +x; the dual-arm convention places them at
    ``y = ±DUAL_ARM_Y``.
    """

    def __init__(self, *, timestep: float = 0.002, table: bool = True) -> None:
        self.spec = mujoco.MjSpec()
        self.spec.modelname = "mp_gym_scene"
        self.spec.compiler.degree = False
        self.spec.option.timestep = check_positive(timestep, "timestep")
        self.spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
        self.spec.visual.global_.offwidth = 640
        self.spec.visual.global_.offheight = 480
        self._arms: list[_PendingArm] = []
        self._add_environment(table)

    @property
    def worldbody(self) -> mujoco.MjsBody:
        """The world body, where tasks add their objects."""
        return self.spec.worldbody

    def _add_environment(self, table: bool) -> None:
        spec, world = self.spec, self.spec.worldbody
        spec.add_texture(
            name="grid", type=mujoco.mjtTexture.mjTEXTURE_2D,
            builtin=mujoco.mjtBuiltin.mjBUILTIN_CHECKER, width=256, height=256,
            rgb1=[0.25, 0.28, 0.32], rgb2=[0.32, 0.35, 0.4],
        )
        floor_mat = spec.add_material(name="floor", texrepeat=[4, 4])
        floor_mat.textures[mujoco.mjtTextureRole.mjTEXROLE_RGB] = "grid"
        world.add_light(pos=[0.4, 0.0, 2.5], dir=[0, 0, -1], diffuse=[0.7, 0.7, 0.7])
        world.add_light(pos=[-1.0, 1.0, 2.0], dir=[0.5, -0.5, -1], diffuse=[0.3, 0.3, 0.3])
        world.add_geom(
            name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[3, 3, 0.05],
            pos=[0, 0, -0.75], material="floor", contype=0, conaffinity=0,
        )
        if table:
            world.add_geom(
                name="table", type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.7, 0.9, 0.025],
                pos=[0.4, 0.0, -0.025], rgba=[0.75, 0.6, 0.45, 1.0], friction=[0.6, 0.005, 1e-4],
            )
            for sx in (-1, 1):
                for sy in (-1, 1):
                    world.add_geom(
                        type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.03, 0.03, 0.36],
                        pos=[0.4 + sx * 0.64, sy * 0.84, -0.41], rgba=[0.5, 0.4, 0.3, 1.0],
                        contype=0, conaffinity=0,
                    )
        cameras = {
            "front": ([1.9, 0.0, 0.9], [0.0, 0.8, 0.0], [-0.44, 0.0, 0.9]),
            "side": ([0.45, -1.7, 0.8], [1.0, 0.0, 0.0], [0.0, 0.45, 0.89]),
            "top": ([0.45, 0.0, 2.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]),
        }
        for name, (pos, xaxis, yaxis) in cameras.items():
            cam = world.add_camera(name=name, pos=pos, fovy=50)
            cam.alt.type = mujoco.mjtOrientation.mjORIENTATION_XYAXES
            cam.alt.xyaxes = [*xaxis, *yaxis]

    def add_camera(
        self,
        name: str,
        pos: Sequence[float],
        lookat: Sequence[float],
        *,
        fovy: float = 45.0,
    ) -> mujoco.MjsCamera:
        """A fixed camera at ``pos`` looking at ``lookat`` (m) with the world z axis up.

        The camera frame (MuJoCo looks along its −z axis) has x = f × z and y = x × f with
        f the unit viewing direction. A task names its framing view ``"task"``: the env then
        renders from it by default.
        """
        eye = check_vector(pos, "pos", 3)
        forward = check_vector(lookat, "lookat", 3) - eye
        norm = float(np.linalg.norm(forward))
        if norm == 0.0:
            raise ValueError("`lookat` must differ from `pos`")
        forward /= norm
        x = np.cross(forward, [0.0, 0.0, 1.0])
        if np.linalg.norm(x) < 1e-9:
            raise ValueError("the camera must not look straight up or down; tilt `lookat`")
        x /= np.linalg.norm(x)
        y = np.cross(x, forward)
        cam = self.spec.worldbody.add_camera(name=name, pos=eye.tolist(),
                                             fovy=check_positive(fovy, "fovy"))
        cam.alt.type = mujoco.mjtOrientation.mjORIENTATION_XYAXES
        cam.alt.xyaxes = [*x.tolist(), *y.tolist()]
        return cam

    def add_arm(
        self,
        robot: RobotConfig,
        *,
        prefix: str = "",
        pos: Sequence[float] = (0.0, 0.0, 0.0),
        yaw: float = 0.0,
    ) -> str:
        """Attach an arm with its base at ``pos`` rotated by ``yaw`` (rad) about z.

        Returns the prefix. Prefixes must be unique (``""`` only for a single arm).
        """
        if not isinstance(robot, RobotConfig):
            raise ValueError(f"`robot` must be a RobotConfig; got {type(robot).__name__}")
        if any(a.prefix == prefix for a in self._arms) or (
            self._arms and ("" in (prefix, self._arms[0].prefix))
        ):
            raise ValueError(f"`prefix` {prefix!r} clashes with an arm already in the scene")
        base = check_vector(pos, "pos", 3)
        yaw = check_real(yaw, "yaw")
        child = mujoco.MjSpec.from_file(robot.xml_path)
        apply_visual_meshes(child, robot.xml_path)  # optional 'meshes' extra, rendering only
        root = child.body(robot.root_body) if robot.root_body else child.worldbody.first_body()
        if root is None:
            raise ValueError(f"root body {robot.root_body!r} not found in {robot.xml_path}")
        frame = self.spec.worldbody.add_frame(
            pos=base, quat=[math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)]
        )
        route_gravity_compensation(child, robot)
        child.option.integrator = self.spec.option.integrator
        child.option.timestep = self.spec.option.timestep
        with _quiet_empty_prefix():
            self.spec.attach(child, prefix=prefix, frame=frame)
        self._arms.append(_PendingArm(robot, prefix, base, yaw))
        return prefix

    def compile(self) -> Scene:
        """Compile, build the combined ``home`` keyframe and resolve every arm's indices."""
        if not self._arms:
            raise ValueError("a scene needs at least one arm; call add_arm first")
        for key in list(self.spec.keys):
            self.spec.delete(key)
        model = _quiet_compile(self.spec)
        arms = tuple(_resolve_arm(model, a) for a in self._arms)
        qpos = model.qpos0.copy()
        ctrl = np.zeros(model.nu)
        for arm, pending in zip(arms, self._arms, strict=True):
            qpos[arm.qpos_adr] = arm.home_qpos
            ctrl[arm.actuator_ids] = arm.home_qpos
            if arm.gripper_actuator_id >= 0:
                ctrl[arm.gripper_actuator_id] = pending.robot.gripper_open
                _open_gripper_joints(model, arm, qpos, pending.robot.gripper_open)
        self.spec.add_key(name="home", qpos=qpos, ctrl=ctrl)
        model = _quiet_compile(self.spec)
        arms = tuple(_resolve_arm(model, a) for a in self._arms)
        return Scene(model=model, arms=arms, home_key=model.key("home").id)


@contextlib.contextmanager
def _quiet_empty_prefix() -> Iterator[None]:
    """Silence MuJoCo's empty-prefix attach warning (a single arm keeps its own names)."""
    previous = mujoco.get_mju_user_warning()

    def handler(text: str) -> None:
        if "empty prefix" in text:
            return
        if previous is not None:
            previous(text)
        else:
            warnings.warn(f"MuJoCo: {text}", RuntimeWarning, stacklevel=3)

    mujoco.set_mju_user_warning(handler)
    try:
        with warnings.catch_warnings():
            warnings.filterwarnings("ignore", message=".*empty prefix.*")
            yield
    finally:
        mujoco.set_mju_user_warning(previous)


def _quiet_compile(spec: mujoco.MjSpec) -> mujoco.MjModel:
    with _quiet_empty_prefix():
        return spec.compile()


def _open_gripper_joints(
    model: mujoco.MjModel, arm: ArmInfo, qpos: np.ndarray, width: float
) -> None:
    """Put the finger joints driven (through a tendon) by the gripper actuator at ``width``."""
    act = arm.gripper_actuator_id
    if model.actuator_trntype[act] == mujoco.mjtTrn.mjTRN_TENDON:
        tendon = model.actuator_trnid[act, 0]
        start, num = model.tendon_adr[tendon], model.tendon_num[tendon]
        coefs = model.wrap_prm[start : start + num]
        joints = model.wrap_objid[start : start + num]
        total = float(np.sum(coefs))
        for j, c in zip(joints, coefs, strict=True):
            qpos[model.jnt_qposadr[j]] = width / total if c else 0.0
    elif model.actuator_trntype[act] == mujoco.mjtTrn.mjTRN_JOINT:
        qpos[model.jnt_qposadr[model.actuator_trnid[act, 0]]] = width


def _resolve_arm(model: mujoco.MjModel, pending: _PendingArm) -> ArmInfo:
    robot, p = pending.robot, pending.prefix

    def find(kind: str, name: str) -> int:
        try:
            return int(getattr(model, kind)(p + name).id)
        except KeyError:
            raise ValueError(f"{kind} {p + name!r} not found in the compiled scene") from None

    joint_ids = np.array([find("joint", j) for j in robot.joint_names])
    if robot.actuator_names is None:  # find each joint's actuator (unnamed actuators)
        act_ids = np.array([actuator_of_joint(model, j) for j in joint_ids])
        if np.any(act_ids < 0):
            raise ValueError(f"arm {p!r}: every arm joint needs a position actuator")
    else:
        act_ids = np.array([find("actuator", a) for a in robot.actuator_names])
    check_position_servos(model, act_ids, "the scene")
    kp = model.actuator_gainprm[act_ids, 0].copy()
    kv = -model.actuator_biasprm[act_ids, 2].copy()
    root = robot.root_body or model.body(model.jnt_bodyid[joint_ids[0]]).name[len(p):]
    rest = robot.rest_qpos if robot.rest_qpos is not None else robot.home_qpos
    arrays = {
        "joint_ids": joint_ids,
        "qpos_adr": model.jnt_qposadr[joint_ids].copy(),
        "dof_adr": model.jnt_dofadr[joint_ids].copy(),
        "actuator_ids": act_ids,
        "joint_range": model.jnt_range[joint_ids].copy(),
        "velocity_limits": np.array(robot.velocity_limits, dtype=float),
        "home_qpos": np.array(robot.home_qpos, dtype=float),
        "rest_qpos": np.array(rest, dtype=float),
        "kp": kp,
        "kv": kv,
        "base_pos": np.array(pending.pos, dtype=float),
    }
    for value in arrays.values():
        value.setflags(write=False)
    return ArmInfo(
        prefix=p,
        robot=robot,
        site_id=find("site", robot.tcp_site),
        gripper_actuator_id=(
            find("actuator", robot.gripper_actuator) if robot.gripper_actuator else -1
        ),
        base_yaw=pending.yaw,
        root_body_id=find("body", root),
        **arrays,
    )
