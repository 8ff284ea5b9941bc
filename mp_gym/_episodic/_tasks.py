"""Per-task knowledge of the episodic envs: the demonstration of a context, its goal, coupling.

A :class:`TaskAdapter` turns a context into the pose demonstration that the primitive imitates
(per-context mode), into the primitive's goal (contextual mode) and, for dual-arm tasks, into
the coupling term of the rollout. Add a task with one adapter class and one entry in
:data:`ADAPTERS`.
"""

from __future__ import annotations

import abc
from typing import Any, ClassVar

import numpy as np

__all__ = [
    "ADAPTERS",
    "DualPandaPanelRotateAdapter",
    "PandaBoxPushAdapter",
    "PandaDoorOpenAdapter",
    "PandaPickPlaceAdapter",
    "PandaReachAdapter",
    "TaskAdapter",
]


class TaskAdapter(abc.ABC):
    """Base of the task adapters.

    Attributes
    ----------
    env_id : str
        Id of the step-based task.
    primitives : tuple of str
        Primitive class names of :mod:`mp_gym.policies` the task supports (first: default).
    gripper : float
        Constant gripper action (−1 closed … +1 open) of arms with a gripper.
    n_weights_per_dim : int
        Default basis functions per dimension of the primitive.
    success_tolerances : dict of str to float
        Terminal metric (``info`` key) -> tolerance of the task's success criterion; the
        terms of :func:`~mp_gym._episodic._search.success_objective`.
    search_scales : dict of str to float
        Initial CMA-ES standard deviations per θ part (``weights`` in RMS units,
        ``goal_position`` m, ``goal_rotation`` rad, ``duration`` log scale), see
        :func:`~mp_gym._episodic._search.search_stdevs`: goal offsets get about a fifth of the
        matching success tolerance, so most of the first generation still succeeds.
    """

    env_id: ClassVar[str]
    primitives: ClassVar[tuple[str, ...]]
    gripper: ClassVar[float] = 1.0
    n_weights_per_dim: ClassVar[int] = 10
    """Default basis functions per dimension (long movements need more)."""
    success_tolerances: ClassVar[dict[str, float]]
    search_scales: ClassVar[dict[str, float]] = {}

    @abc.abstractmethod
    def demonstration(self, env: Any, context: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Times (n,) from 0 and poses (n, n_arms * 7) of the movement for ``context``.

        The last time is the primitive's execution time (the movement without the hold).
        """

    @abc.abstractmethod
    def goal(self, env: Any, context: np.ndarray) -> np.ndarray:
        """The primitive's goal (n_arms * 7,) for ``context`` (contextual mode)."""

    def start(self, env: Any, context: np.ndarray) -> np.ndarray:
        """The primitive's start (n_arms * 7,) for ``context`` (contextual mode)."""
        return self.demonstration(env, context)[1][0]

    def coupling(self, env: Any, context: np.ndarray) -> Any:
        """Coupling term of the rollout for ``context`` (default none)."""
        return None

    def contextual_demonstration(self, env: Any, context: np.ndarray
                                 ) -> tuple[np.ndarray, np.ndarray] | None:
        """Contextual mode: a reference demonstration moved to ``context``, to imitate there.

        Default ``None``: the contextual primitive is the reference imitation with its start
        and goal set from the context (:meth:`start`, :meth:`goal`).
        """
        return None

    def reference_context(self, env: Any) -> np.ndarray:
        """The context whose demonstration the contextual primitive imitates (box centre)."""
        return 0.5 * (env.context_low + env.context_high)

    def contextual_reference(self, env: Any, context: np.ndarray) -> np.ndarray:
        """Reference context of the contextual primitive used at ``context`` (default: one)."""
        return self.reference_context(env)

    def invalid(self, contexts: np.ndarray) -> tuple[np.ndarray, str]:
        """Rows (n,) of in-box ``contexts`` the task still rejects, and why (default none)."""
        return np.zeros(len(contexts), dtype=bool), ""

    def gripper_commands(self, env: Any, context: np.ndarray, times: np.ndarray,
                         time_scale: float) -> float | np.ndarray:
        """Gripper action per control step at ``times`` (n,) (default: constant ``gripper``).

        ``time_scale`` is θ's execution-time scale of the primitive (1 at θ = 0): timed
        gripper events move with the movement.
        """
        return self.gripper


class PandaReachAdapter(TaskAdapter):
    """PandaReach: the minimum-jerk demonstrator; the goal is the context's goal pose."""

    env_id = "mp_gym/PandaReach-v0"
    primitives = ("CartesianDMP", "ProMP")
    # PandaReach's defaults: 1 cm, 0.1 rad, 5 cm/s
    success_tolerances: ClassVar[dict[str, float]] = {
        "position_error": 0.01, "angle_error": 0.1, "tcp_speed": 0.05}
    search_scales: ClassVar[dict[str, float]] = {
        "goal_position": 0.002, "goal_rotation": 0.02, "weights": 0.05, "duration": 0.03}

    def demonstration(self, env: Any, context: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        from mp_gym.envs.panda_reach import MOVE_DURATION, demonstrate

        T, Y = demonstrate(env, context)
        n = round(MOVE_DURATION / env.dt) + 1
        return T[:n], Y[:n]

    def goal(self, env: Any, context: np.ndarray) -> np.ndarray:
        pos, quat = env.goal_pose(context)
        return np.concatenate([pos, quat])


class DualPandaPanelRotateAdapter(TaskAdapter):
    """DualPandaPanelRotate: close, lift and rotate; both grasps fixed in the panel frame.

    The grippers are closed from the first step (the movement holds still while they close);
    the coupling term :class:`~mp_gym.policies.CouplingTermDualCartesianPose` holds the
    right-in-left hand pose of the panel width; the contextual goal is the demonstrator's final
    grasp pose pair for the context.
    """

    env_id = "mp_gym/DualPandaPanelRotate-v0"
    primitives = ("DualCartesianDMP",)
    gripper = -1.0  # closed: the friction grasp
    coupling_lf = (0.5, 0.5)
    """Leader/follower weights of the coupling (both arms share the correction)."""
    # angle 3°, centre 2 cm, peak internal force 50 N and torque 3 N·m, slip 1 cm
    # (ANGLE_TOL, CENTRE_TOL, FORCE_LIMIT, TORQUE_LIMIT, SLIP_POSITION_TOL)
    success_tolerances: ClassVar[dict[str, float]] = {
        "angle_error": float(np.deg2rad(3.0)), "position_error": 0.02,
        "peak_internal_force": 50.0, "peak_internal_torque": 3.0, "slip_position": 0.01}
    search_scales: ClassVar[dict[str, float]] = {
        "goal_position": 0.004, "goal_rotation": 0.01, "weights": 0.05, "duration": 0.03}

    def reference_context(self, env: Any) -> np.ndarray:
        return np.array([0.40, np.deg2rad(75.0), 1.0])

    def contextual_reference(self, env: Any, context: np.ndarray) -> np.ndarray:
        """One imitation per direction: a ccw forcing term cannot turn the panel cw."""
        return np.array([0.40, np.deg2rad(75.0), 1.0 if context[2] > 0 else -1.0])

    def _poses(self, context: np.ndarray, times: np.ndarray) -> np.ndarray:
        from mp_gym.envs.dual_panda_panel_rotate import grasp_pose_trajectory

        return grasp_pose_trajectory(context, times)

    def demonstration(self, env: Any, context: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        from mp_gym.envs.dual_panda_panel_rotate import MOVE_TIME

        T = env.dt * np.arange(round(MOVE_TIME / env.dt) + 1)
        return T, self._poses(context, T).reshape(len(T), 14)

    def goal(self, env: Any, context: np.ndarray) -> np.ndarray:
        from mp_gym.envs.dual_panda_panel_rotate import MOVE_TIME

        return self._poses(context, np.array([MOVE_TIME]))[0].reshape(14)

    def start(self, env: Any, context: np.ndarray) -> np.ndarray:
        return self._poses(context, np.array([0.0]))[0].reshape(14)

    def coupling(self, env: Any, context: np.ndarray) -> Any:
        from mp_gym.policies import (
            CouplingTermDualCartesianPose,
            poses_to_transforms,
            relative_pose,
        )

        start = self._poses(context, np.array([0.0]))[0]
        desired = poses_to_transforms(relative_pose(start[0], start[1]))
        return CouplingTermDualCartesianPose(desired, self.coupling_lf)


class PandaBoxPushAdapter(TaskAdapter):
    """PandaBoxPush: imitate the TCP trajectory that the state-feedback demonstrator executed.

    The demonstrator (:class:`~mp_gym.envs.panda_box_push.BoxPushDemonstrator`) reacts to the
    measured box pose, so it is run once per context in the step-based env and the
    controller's TCP target after every control step (what the arm was made to follow, 0.2 mm
    from the measured TCP) is imitated over the whole episode (14 s, 60 basis functions per
    dimension). Contextual mode: a goal shift does not move the box (a DMP goal offset of 3 cm
    deforms the whole path and misses the box), so the contextual primitive imitates the
    nearest of 48 reference demonstrations (2 x × 2 sides × 12 yaws) expressed in the
    target's frame (:meth:`contextual_demonstration`).
    """

    env_id = "mp_gym/PandaBoxPush-v0"
    primitives = ("CartesianDMP",)
    gripper = -1.0  # closed on the rod
    n_weights_per_dim = 60
    # fancy_gym's BoxPushing criterion: 5 cm, 0.5 rad (POS_TOL, YAW_TOL)
    success_tolerances: ClassVar[dict[str, float]] = {"position_error": 0.05,
                                                      "angle_error": 0.5}
    # the rod must enter a box corner: far below the 5 cm tolerance (measured: goal noise of
    # 1 cm + 0.05 rad together with 3 % duration noise failed 4 of 4 draws)
    search_scales: ClassVar[dict[str, float]] = {
        "goal_position": 0.003, "goal_rotation": 0.02, "weights": 0.1, "duration": 0.01}

    reference_yaws = 2.0 * np.pi * np.arange(12) / 12
    """Yaws of the contextual references (30° apart: within 0.26 rad of every target yaw)."""
    reference_x = (0.37, 0.53)
    """x of the contextual references; y is ±0.36 (the side of the target)."""

    def _run_demonstrator(self, env: Any, context: np.ndarray
                          ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Times (n,), commanded TCP poses (n, 7) and box progress (n,) in [0, 1]."""
        from mp_gym.envs._demo_tools import canonical_quaternions
        from mp_gym.envs.panda_box_push import BoxPushDemonstrator

        # a private env (built once): the episodic env's own instance must not change here
        demo_env = self.__dict__.get("_demo_env")
        if demo_env is None:
            demo_env = self._demo_env = type(env)()
        demo_env.reset(options={"context": np.asarray(context, dtype=float)})
        demo = BoxPushDemonstrator(demo_env)
        demo.reset()
        poses = [np.concatenate(demo_env.target_pose(0))]
        box = [demo_env.box_pose()[0].copy()]
        for _ in range(demo_env.episode_steps):
            _, _, _, truncated, _ = demo_env.step(demo.act())
            poses.append(np.concatenate(demo_env.target_pose(0)))
            box.append(demo_env.box_pose()[0].copy())
            if truncated:
                break
        Y = np.array(poses)
        Y[:, 3:] = canonical_quaternions(Y[:, 3:])
        path = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(np.array(box), axis=0), axis=1))]
        return env.dt * np.arange(len(Y)), Y, path / max(path[-1], 1e-12)

    def demonstration(self, env: Any, context: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return self._run_demonstrator(env, context)[:2]

    def contextual_reference(self, env: Any, context: np.ndarray) -> np.ndarray:
        """The reference nearest to ``context``: same side, nearer x, nearest yaw."""
        x = min(self.reference_x, key=lambda v: abs(v - context[0]))
        gap = np.abs((self.reference_yaws - context[2] + np.pi) % (2.0 * np.pi) - np.pi)
        return np.array([x, 0.36 if context[1] >= 0 else -0.36,
                         self.reference_yaws[int(np.argmin(gap))]])

    def contextual_demonstration(self, env: Any, context: np.ndarray
                                 ) -> tuple[np.ndarray, np.ndarray]:
        """The reference demonstration in the target's frame: its TCP path is shifted by the
        target's offset from the reference target in proportion to the box's progress along
        its demonstrated path (0 while the rod picks up the box, 1 at the end), so the box is
        dragged to the new target; the yaw comes from the nearest reference (30° grid)."""
        reference = self.contextual_reference(env, context)
        cache = self.__dict__.setdefault("_references", {})
        key = reference.tobytes()
        if key not in cache:
            cache[key] = self._run_demonstrator(env, reference)
        T, Y, progress = cache[key]
        Y = Y.copy()
        Y[:, :2] += progress[:, None] * (np.asarray(context[:2]) - reference[:2])
        return T, Y

    def goal(self, env: Any, context: np.ndarray) -> np.ndarray:
        return self.contextual_demonstration(env, context)[1][-1]

    def reference_context(self, env: Any) -> np.ndarray:
        return np.array([0.45, 0.35, 0.0])  # the box centre is too close to the box start

    def invalid(self, contexts: np.ndarray) -> tuple[np.ndarray, str]:
        from mp_gym.envs.panda_box_push import BOX_START, MIN_DISTANCE

        near = np.linalg.norm(contexts[:, :2] - BOX_START, axis=1) < MIN_DISTANCE
        return near, f"the target must be at least {MIN_DISTANCE} m from the box start"


class PandaPickPlaceAdapter(TaskAdapter):
    """PandaPickPlace: imitate the waypoint demonstration; the gripper is a timed event.

    The primitive (CartesianDMP or the ProMP mean) moves the TCP pose only; the gripper is a
    timed open/close event at fixed times of the movement (close at
    :data:`~mp_gym.envs._pick_planner.CLOSE_TIME`, open at
    :data:`~mp_gym.envs._pick_planner.OPEN_TIME` on table goals), stretched with θ's
    duration scale, so θ's ``duration`` entry times the events together with the motion.
    Why not one more primitive dimension: the Cartesian primitives' state is a pose (position
    and unit quaternion); an 8th "opening" dimension would need a new primitive type, and a
    smoothed opening would close slowly and late (the grasp needs a step). Contextual mode:
    two reference demonstrations (a table goal and an air goal) moved to the context: before
    the grasp by the cube's offset and yaw, after the lift by the goal's offset, blended
    during the lift and carry (:meth:`contextual_demonstration`).
    """

    env_id = "mp_gym/PandaPickPlace-v0"
    primitives = ("CartesianDMP", "ProMP")
    gripper = 1.0
    n_weights_per_dim = 40
    """Eight waypoint segments in 3.9 s need narrow basis functions (imitation error)."""
    # 2 cm (POS_TOL of mp_gym.envs.panda_pick_place)
    success_tolerances: ClassVar[dict[str, float]] = {"position_error": 0.02}
    search_scales: ClassVar[dict[str, float]] = {
        "goal_position": 0.004, "goal_rotation": 0.02, "weights": 0.05, "duration": 0.01}

    def demonstration(self, env: Any, context: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        from mp_gym.envs.panda_pick_place import demonstration

        # the whole episode, holding after the movement: past its execution time a DMP's
        # forcing term (normalised basis functions) keeps the last weight's push (measured:
        # imitating only the 3.9 s movement, the TCP rose 28 cm in the last 0.5 s)
        T, Y, _ = demonstration(env, context, duration=env.episode_steps * env.dt,
                                from_zero=True)
        return T, Y

    def goal(self, env: Any, context: np.ndarray) -> np.ndarray:
        return self.contextual_demonstration(env, context)[1][-1]

    def reference_context(self, env: Any) -> np.ndarray:
        return np.array([0.5, 0.0, 0.0, 0.5, 0.1, 0.025])

    def contextual_reference(self, env: Any, context: np.ndarray) -> np.ndarray:
        """The table reference for table goals, the air reference (goal 0.175 m up) else."""
        from mp_gym.envs._pick_planner import is_table_goal

        if is_table_goal(context[5]):
            return self.reference_context(env)
        return np.array([0.5, 0.0, 0.0, 0.5, 0.1, 0.175])

    def contextual_demonstration(self, env: Any, context: np.ndarray
                                 ) -> tuple[np.ndarray, np.ndarray]:
        """The reference demonstration moved to ``context`` (see the class docstring)."""
        from mp_gym.envs._pick_planner import PHASES, grasp_yaw
        from mp_gym.policies._rotations import minimum_jerk, quaternion_product

        reference = self.contextual_reference(env, context)
        cache = self.__dict__.setdefault("_references", {})
        key = reference.tobytes()
        if key not in cache:
            cache[key] = self.demonstration(env, reference)
        T, Y = cache[key]
        Y = Y.copy()
        context = np.asarray(context, dtype=float)
        blend = minimum_jerk((T - PHASES["close"]) / (PHASES["carry"] - PHASES["close"]))[0]
        approach = minimum_jerk(T / PHASES["approach"])[0]
        d_cube = np.r_[context[:2] - reference[:2], 0.0]
        d_goal = context[3:6] - reference[3:6]
        Y[:, :3] += ((1.0 - blend) * approach)[:, None] * d_cube + blend[:, None] * d_goal
        half = 0.5 * (grasp_yaw(context[2], 0.0) - grasp_yaw(reference[2], 0.0)) * approach
        zero = np.zeros_like(half)
        turn = np.stack([np.cos(half), zero, zero, np.sin(half)], axis=1)
        Y[:, 3:] = quaternion_product(turn, Y[:, 3:])
        return T, Y

    def gripper_commands(self, env: Any, context: np.ndarray, times: np.ndarray,
                         time_scale: float) -> np.ndarray:
        from mp_gym.envs._pick_planner import gripper_schedule

        return gripper_schedule(context, times, time_scale)

    def invalid(self, contexts: np.ndarray) -> tuple[np.ndarray, str]:
        from mp_gym.envs._pick_planner import TABLE_GOAL_MAX_Z
        from mp_gym.envs.panda_pick_place import MIN_DISTANCE

        near = (contexts[:, 5] <= TABLE_GOAL_MAX_Z) & (
            np.linalg.norm(contexts[:, 3:5] - contexts[:, :2], axis=1) < MIN_DISTANCE)
        return near, f"a table goal must be at least {MIN_DISTANCE} m from the cube start"


class PandaDoorOpenAdapter(TaskAdapter):
    """PandaDoorOpen: imitate the lever-and-arc demonstration; the gripper is a timed event.

    As for :class:`PandaPickPlaceAdapter`, the gripper is not a primitive dimension: it is
    pre-opened to 3.5 cm and closes at :data:`~mp_gym.envs.panda_door_open.CLOSE_TIME`
    × θ's duration scale. Contextual mode: one reference demonstration per hinge side (the
    box centre: door at (0.60, 0.00), width 0.325 m) mapped to the context by the similarity
    about the hinge axis that takes the reference lever grasp point onto the context's (a
    rotation and a scaling in the horizontal plane; heights and orientations unchanged), so
    the arc about the hinge maps exactly onto the context's arc; blended in during the
    approach so that the start stays the home pose.
    """

    env_id = "mp_gym/PandaDoorOpen-v0"
    primitives = ("CartesianDMP", "ProMP")
    gripper = 1.0
    n_weights_per_dim = 30
    # hinge angle >= 0.3 rad: the shortfall's tolerance is the goal itself
    success_tolerances: ClassVar[dict[str, float]] = {"hinge_shortfall": 0.3}
    search_scales: ClassVar[dict[str, float]] = {
        "goal_position": 0.004, "goal_rotation": 0.02, "weights": 0.05, "duration": 0.01}

    def demonstration(self, env: Any, context: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        from mp_gym.envs.panda_door_open import demonstration

        # the whole episode (the primitive then holds still: no extrapolation past its end)
        T, Y, _ = demonstration(env, context, duration=env.episode_steps * env.dt,
                                from_zero=True)
        return T, Y

    def goal(self, env: Any, context: np.ndarray) -> np.ndarray:
        return self.contextual_demonstration(env, context)[1][-1]

    def reference_context(self, env: Any) -> np.ndarray:
        return np.array([0.60, 0.0, 1.0, 0.325])

    def contextual_reference(self, env: Any, context: np.ndarray) -> np.ndarray:
        """The reference of the context's hinge side."""
        return np.array([0.60, 0.0, 1.0 if context[2] > 0 else -1.0, 0.325])

    @staticmethod
    def _hinge_and_grasp(context: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        from mp_gym.envs._door import HANDLE_HEIGHT, door_geometry, grasp_pose

        x, y, side, width = (float(v) for v in context)
        frame = np.array([x, y, HANDLE_HEIGHT])
        hinge = frame + door_geometry(width, side)["hinge"]
        return hinge[:2], grasp_pose(frame, width, side, 0.0, 0.0)[0][:2]

    def contextual_demonstration(self, env: Any, context: np.ndarray
                                 ) -> tuple[np.ndarray, np.ndarray]:
        """The side's reference demonstration mapped to ``context`` (class docstring)."""
        from mp_gym.envs.panda_door_open import PHASES
        from mp_gym.policies._rotations import minimum_jerk

        reference = self.contextual_reference(env, context)
        cache = self.__dict__.setdefault("_references", {})
        key = reference.tobytes()
        if key not in cache:
            cache[key] = self.demonstration(env, reference)
        T, Y = cache[key]
        Y = Y.copy()
        h_ref, g_ref = self._hinge_and_grasp(reference)
        h_ctx, g_ctx = self._hinge_and_grasp(np.asarray(context, dtype=float))
        a, b = g_ref - h_ref, g_ctx - h_ctx
        scale = np.linalg.norm(b) / np.linalg.norm(a)
        angle = np.arctan2(a[0] * b[1] - a[1] * b[0], a @ b)
        c, s = np.cos(angle), np.sin(angle)
        mapped = h_ctx + scale * (Y[:, :2] - h_ref) @ np.array([[c, s], [-s, c]])
        blend = minimum_jerk(T / PHASES["approach"])[0][:, None]
        Y[:, :2] = (1.0 - blend) * Y[:, :2] + blend * mapped
        return T, Y

    def gripper_commands(self, env: Any, context: np.ndarray, times: np.ndarray,
                         time_scale: float) -> np.ndarray:
        from mp_gym.envs.panda_door_open import gripper_schedule

        return gripper_schedule(times, time_scale)

    def invalid(self, contexts: np.ndarray) -> tuple[np.ndarray, str]:
        return ~np.isin(contexts[:, 2], (-1.0, 1.0)), "the context `side` must be -1 or +1"


ADAPTERS: dict[str, type[TaskAdapter]] = {
    "PandaDoorOpen": PandaDoorOpenAdapter,
    "PandaPickPlace": PandaPickPlaceAdapter,
    "PandaBoxPush": PandaBoxPushAdapter,
    "PandaReach": PandaReachAdapter,
    "DualPandaPanelRotate": DualPandaPanelRotateAdapter,
}
"""Task name (the part of the id before the primitive) -> adapter."""
