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
from pathlib import Path

import mujoco
import numpy as np
from mp_gym.assets import asset_path

from mp_gym._checks import check_positive, check_real, check_vector

__all__ = [
    "DUAL_ARM_Y",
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

PANDA_HOME = (0.0, 0.0, 0.0, -math.pi / 2, 0.0, math.pi / 2, -math.pi / 4)


@dataclass(frozen=True)
class RobotConfig:
    """Description of one arm for :class:`SceneBuilder` and the controller.

    Parameters
    ----------
    xml_path : str
        Absolute path of the arm's MJCF file (the arm's root is the first body of its worldbody
        unless ``root_body`` is given).
    joint_names : tuple of str
        Hinge joints of the arm, base to tip (names inside the MJCF, without prefix).
    tcp_site : str
        Site at the tool centre point.
    velocity_limits : tuple of float
        Joint velocity limits (rad/s), one per joint.
    home_qpos : tuple of float
        Home configuration of the arm joints; also the nullspace rest posture unless
        ``rest_qpos`` is given.
    actuator_names : tuple of str or None
        Position actuators of the arm joints in joint order; ``None`` finds the actuator whose
        transmission is each joint.
    gripper_actuator : str or None
        The single gripper actuator (ctrl = opening width), if the arm has a gripper.
    gripper_open : float
        Gripper ctrl value that opens the gripper.
    rest_qpos : tuple of float or None
        Nullspace rest posture.
    name : str
        Human-readable name.
    """

    xml_path: str
    joint_names: tuple[str, ...]
    tcp_site: str
    velocity_limits: tuple[float, ...]
    home_qpos: tuple[float, ...]
    actuator_names: tuple[str, ...] | None = None
    gripper_actuator: str | None = None
    gripper_open: float = 0.0
    rest_qpos: tuple[float, ...] | None = None
    root_body: str | None = None
    name: str = "robot"

    @property
    def n_joints(self) -> int:
        """Number of arm joints."""
        return len(self.joint_names)


def panda() -> RobotConfig:
    """The shipped Franka Emika Panda with its hand (``assets/panda/panda.xml``)."""
    return RobotConfig(
        xml_path=str(asset_path("panda", "panda.xml")),
        joint_names=tuple(f"joint{i}" for i in range(1, 8)),
        tcp_site="tcp",
        velocity_limits=(2.175, 2.175, 2.175, 2.175, 2.61, 2.61, 2.61),
        home_qpos=PANDA_HOME,
        actuator_names=tuple(f"actuator{i}" for i in range(1, 8)),
        gripper_actuator="gripper",
        gripper_open=0.08,
        root_body="link0",
        name="panda",
    )


def ur5e_like() -> RobotConfig:
    """The shipped UR5e-like 6-DoF arm without gripper (``assets/ur5e_like/ur5e_like.xml``)."""
    return robot_from_mjcf(
        asset_path("ur5e_like", "ur5e_like.xml"),
        joint_names=[f"ur_joint{i}" for i in range(1, 7)],
        tcp_site="flange",
        velocity_limits=[math.pi] * 6,
        # base joint at pi: the UR DH frame points the arm along -x, the scenes work along +x
        home_qpos=[math.pi, -math.pi / 2, math.pi / 2, -math.pi / 2, -math.pi / 2, 0.0],
        name="ur5e_like",
    )


def robot_from_mjcf(
    xml_path: str | Path,
    joint_names: Sequence[str],
    tcp_site: str,
    *,
    velocity_limits: Sequence[float] | None = None,
    home_qpos: Sequence[float] | None = None,
    actuator_names: Sequence[str] | None = None,
    gripper_actuator: str | None = None,
    gripper_open: float = 0.0,
    rest_qpos: Sequence[float] | None = None,
    name: str = "robot",
) -> RobotConfig:
    """Describe any MJCF arm with named hinge joints, a TCP site and position actuators.

    The file is compiled once to check that every named element exists; a missing one raises
    ``ValueError`` listing what the file contains. ``velocity_limits`` defaults to 2 rad/s per
    joint, ``home_qpos`` to the middle of each joint range.
    """
    path = Path(xml_path).resolve()
    if not path.is_file():
        raise FileNotFoundError(f"`xml_path` {str(path)!r} does not exist")
    model = mujoco.MjModel.from_xml_path(str(path))
    names = tuple(str(j) for j in joint_names)
    if not names:
        raise ValueError("`joint_names` must name at least one joint")
    available = [model.joint(i).name for i in range(model.njnt)]
    for joint in names:
        if joint not in available:
            raise ValueError(f"joint {joint!r} not found in {path.name}; joints: {available}")
        if model.jnt_type[model.joint(joint).id] != mujoco.mjtJoint.mjJNT_HINGE:
            raise ValueError(f"joint {joint!r} must be a hinge joint")
    sites = [model.site(i).name for i in range(model.nsite)]
    if tcp_site not in sites:
        raise ValueError(f"TCP site {tcp_site!r} not found in {path.name}; sites: {sites}")
    n = len(names)
    ids = [model.joint(j).id for j in names]
    if velocity_limits is None:
        velocity_limits = [2.0] * n
    vmax = check_vector(velocity_limits, "velocity_limits", n)
    if np.any(vmax <= 0):
        raise ValueError("`velocity_limits` must be > 0")
    if home_qpos is None:
        home_qpos = model.jnt_range[ids].mean(axis=1)
    home = check_vector(home_qpos, "home_qpos", n)
    rest = None if rest_qpos is None else tuple(check_vector(rest_qpos, "rest_qpos", n))
    if actuator_names is None:
        actuator_names = [_actuator_of_joint(model, j, path.name) for j in names]
    acts = tuple(str(a) for a in actuator_names)
    available_acts = [model.actuator(i).name for i in range(model.nu)]
    for act in (*acts, *([gripper_actuator] if gripper_actuator else [])):
        if act not in available_acts:
            raise ValueError(
                f"actuator {act!r} not found in {path.name}; actuators: {available_acts}"
            )
    return RobotConfig(
        xml_path=str(path),
        joint_names=names,
        tcp_site=tcp_site,
        velocity_limits=tuple(float(v) for v in vmax),
        home_qpos=tuple(float(v) for v in home),
        actuator_names=acts,
        gripper_actuator=gripper_actuator,
        gripper_open=check_real(gripper_open, "gripper_open"),
        rest_qpos=rest,
        name=name,
    )


def _actuator_of_joint(model: mujoco.MjModel, joint: str, file: str) -> str:
    jid = model.joint(joint).id
    for i in range(model.nu):
        if (
            model.actuator_trntype[i] == mujoco.mjtTrn.mjTRN_JOINT
            and model.actuator_trnid[i, 0] == jid
        ):
            return model.actuator(i).name
    raise ValueError(f"no actuator drives joint {joint!r} in {file}; the controller needs one")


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
        root = child.body(robot.root_body) if robot.root_body else child.worldbody.first_body()
        if root is None:
            raise ValueError(f"root body {robot.root_body!r} not found in {robot.xml_path}")
        frame = self.spec.worldbody.add_frame(
            pos=base, quat=[math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)]
        )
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
    if robot.actuator_names is None:
        raise ValueError("RobotConfig.actuator_names must be set (use robot_from_mjcf)")
    act_ids = np.array([find("actuator", a) for a in robot.actuator_names])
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
