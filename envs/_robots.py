"""Arm descriptions: the shipped Panda and UR5e-like arms and any MJCF arm (bring-your-own-robot).

:class:`RobotConfig` is what :class:`~mp_gym.envs._scene.SceneBuilder` attaches and what the
controller needs (joint names, TCP site, velocity limits, home posture, actuators). Everything is
re-exported by :mod:`mp_gym.envs._scene`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

from mp_gym._checks import check_real, check_vector
from mp_gym.assets import asset_path

__all__ = [
    "PANDA_ACCELERATION_LIMITS",
    "PANDA_FRICTION_LOSS",
    "PANDA_HOME",
    "PANDA_JERK_LIMITS",
    "PANDA_VELOCITY_LIMITS",
    "RobotConfig",
    "actuator_of_joint",
    "check_position_servos",
    "panda",
    "robot_from_mjcf",
    "route_gravity_compensation",
    "ur5e_like",
]

PANDA_HOME = (0.0, 0.0, 0.0, -math.pi / 2, 0.0, math.pi / 2, -math.pi / 4)
PANDA_VELOCITY_LIMITS = (2.175, 2.175, 2.175, 2.175, 2.61, 2.61, 2.61)
PANDA_ACCELERATION_LIMITS = (15.0, 7.5, 10.0, 12.5, 15.0, 20.0, 20.0)
PANDA_JERK_LIMITS = (7500.0, 3750.0, 5000.0, 6250.0, 7500.0, 10000.0, 10000.0)
"""Joint velocity (rad/s), acceleration (rad/s²) and jerk (rad/s³) limits of the Franka Emika
Panda (manufacturer's datasheet, the ``kMaxJoint*`` constants of libfranka)."""
LIMIT_REFERENCE_RATES = False
"""Whether :func:`panda` limits the controller's reference to the acceleration and jerk limits.
Off by default: the per-joint limiter inside the DLS loop kept every shipped demonstration within
the limits and successful, but drove one held-out contextual PandaReach imitation into a joint
limit (the loop overshoots when a limit binds); a trajectory-level limiter is needed first."""
PANDA_FRICTION_LOSS = (0.2731, 0.4361, 0.3203, 0.6397, 0.4195, 0.1515, 0.2824)
"""Coulomb friction (N·m) of the Panda joints: half the amplitude φ1 of the sigmoid friction
model identified by Gaz et al. (2019, "Dynamic Identification of the Franka Emika Panda Robot
With Retrieval of Feasible Parameters Using Penalty-Based Optimization", IEEE RA-L 4(4),
Table: φ1 = 0.54615, 0.87224, 0.64068, 1.2794, 0.83904, 0.30301, 0.56489), whose torque
φ1/(1 + exp(−φ2(q̇ + φ3))) − const runs from about −φ1/2 to +φ1/2 within ≈ 1/φ2 ≈ 0.1 rad/s of
rest, the shape of MuJoCo's regularised ``frictionloss``. The paper identifies no separate
viscous term, so the joints keep zero damping."""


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
    friction_loss : tuple of float or None
        Coulomb friction (N·m) of each arm joint (MuJoCo ``frictionloss``); ``None`` keeps the
        MJCF's.
    acceleration_limits, jerk_limits : tuple of float or None
        Joint acceleration (rad/s²) and jerk (rad/s³) limits of the controller's reference;
        ``None``: unlimited.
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
    friction_loss: tuple[float, ...] | None = None
    acceleration_limits: tuple[float, ...] | None = None
    jerk_limits: tuple[float, ...] | None = None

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
        velocity_limits=PANDA_VELOCITY_LIMITS,
        home_qpos=PANDA_HOME,
        actuator_names=tuple(f"actuator{i}" for i in range(1, 8)),
        gripper_actuator="gripper",
        gripper_open=0.08,
        root_body="link0",
        name="panda",
        friction_loss=PANDA_FRICTION_LOSS,
        acceleration_limits=PANDA_ACCELERATION_LIMITS if LIMIT_REFERENCE_RATES else None,
        jerk_limits=PANDA_JERK_LIMITS if LIMIT_REFERENCE_RATES else None,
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
    available_acts = [model.actuator(i).name for i in range(model.nu)]
    if actuator_names is None:
        found = [actuator_of_joint(model, model.joint(j).id) for j in names]
        for joint, act in zip(names, found, strict=True):
            if act < 0:
                raise ValueError(
                    f"no actuator drives joint {joint!r} in {path.name}; the controller needs one"
                )
        check_position_servos(model, found, path.name)
        # unnamed actuators are found again by their joint once the scene is compiled
        named = all(available_acts[a] for a in found)
        acts = tuple(available_acts[a] for a in found) if named else None
    else:
        acts = tuple(str(a) for a in actuator_names)
    for act in (*(acts or ()), *([gripper_actuator] if gripper_actuator else [])):
        if act not in available_acts:
            raise ValueError(
                f"actuator {act!r} not found in {path.name}; actuators: {available_acts}"
            )
    if acts is not None:
        check_position_servos(model, [available_acts.index(a) for a in acts], path.name)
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


def actuator_of_joint(model: mujoco.MjModel, joint_id: int) -> int:
    """Id of the first actuator whose transmission is joint ``joint_id``; -1 if none."""
    for i in range(model.nu):
        if (
            model.actuator_trntype[i] == mujoco.mjtTrn.mjTRN_JOINT
            and model.actuator_trnid[i, 0] == joint_id
        ):
            return i
    return -1


def check_position_servos(model: mujoco.MjModel, actuator_ids: Sequence[int], file: str) -> None:
    """Raise ``ValueError`` unless every actuator is a position servo (kp > 0, kv >= 0).

    A position servo has force ``kp (ctrl - q) - kv q̇``: gain (kp, 0, 0), bias (0, -kp, -kv).
    """
    for i in actuator_ids:
        kp = model.actuator_gainprm[i, 0]
        bias = model.actuator_biasprm[i, :3]
        if not (kp > 0 and bias[0] == 0 and bias[1] == -kp and bias[2] <= 0):
            name = model.actuator(i).name or f"#{i}"
            raise ValueError(
                f"actuator {name!r} in {file} must be a position servo (kp > 0, kv >= 0) for the "
                f"controller; got gain {model.actuator_gainprm[i, :3]}, bias {bias}"
            )


def route_gravity_compensation(spec: mujoco.MjSpec, robot: RobotConfig) -> None:
    """Arm joints get their gravity compensation through the actuators (``actgravcomp``) and
    the joint's total actuator torque is limited to its actuator's ``forcerange``, so the
    compensation counts against the motor limits (87/12 N·m on the Panda); applies the
    robot's ``friction_loss``. Must run on the arm's spec before compiling (a compiled model
    ignores it)."""
    force_range = {}
    for act in spec.actuators:
        limited = act.forcelimited != mujoco.mjtLimited.mjLIMITED_FALSE
        if act.trntype == mujoco.mjtTrn.mjTRN_JOINT and limited and act.forcerange[1] > 0:
            force_range[act.target] = np.array(act.forcerange, dtype=float)
    for k, name in enumerate(robot.joint_names):
        joint = spec.joint(name)
        joint.actgravcomp = True
        if name in force_range:
            joint.actfrclimited = mujoco.mjtLimited.mjLIMITED_TRUE
            joint.actfrcrange = force_range[name]
        if robot.friction_loss is not None:
            joint.frictionloss = float(robot.friction_loss[k])
