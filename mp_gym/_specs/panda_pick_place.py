"""Task spec and episodic adapter of PandaPickPlace."""

from __future__ import annotations

from typing import Any

import numpy as np

from mp_gym._specs._task import TaskAdapter, TaskSpec

__all__ = ["SPEC", "PandaPickPlaceAdapter"]


class PandaPickPlaceAdapter(TaskAdapter):
    """PandaPickPlace: imitate the waypoint demonstrations; the gripper is a timed event.

    The primitive (CartesianDMP or the ProMP mean) moves the TCP pose only; the gripper is a
    timed open/close event at fixed times of the movement (close at
    :data:`~mp_gym.envs._pick_planner.CLOSE_TIME`, open at
    :data:`~mp_gym.envs._pick_planner.OPEN_TIME` on table goals), stretched with θ's
    duration scale, so θ's ``duration`` entry times the events together with the motion.
    Why not one more primitive dimension: the Cartesian primitives' state is a pose (position
    and unit quaternion); an 8th "opening" dimension would need a new primitive type, and a
    smoothed opening would close slowly and late (the grasp needs a step).

    Contextual mode (the held-out imitation): **learned** from the 30 recorded training
    demonstrations of ``assets/demos/panda_pick_place.npz`` (30 training contexts, one demo
    each, waypoints perturbed by N(0, 2 mm)): a ridge regression
    (:class:`~mp_gym._specs._demo_regression.DemoRegression`) from the context features
    (:meth:`features`) to the whole commanded pose trajectory, one model for table goals and
    one for air goals (they differ in structure: put down and release, or hold). Why a
    regression and not the nearest demonstration: every control step's target depends
    almost linearly on the cube and goal positions (a pick-and-place path is a blend of the
    two), so a linear model learns the contextual path from 30 demos, while the nearest of
    30 demos in a 6-D box would be centimetres off; why the trajectory and not the weights:
    the same model then serves CartesianDMP and ProMP. The demonstrator is never run on a
    held-out context (oracle mode is separate).
    """

    def demonstration(self, env: Any, context: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        from mp_gym.envs.panda_pick_place import demonstration

        # the whole episode, holding after the movement: past its execution time a DMP's
        # forcing term (normalised basis functions) keeps the last weight's push (measured:
        # imitating only the 3.9 s movement, the TCP rose 28 cm in the last 0.5 s)
        return self.episode_demonstration(env, context, demonstration)

    def goal(self, env: Any, context: np.ndarray) -> np.ndarray:
        return self.contextual_demonstration(env, context)[1][-1]

    def reference_context(self, env: Any) -> np.ndarray:
        return np.array([0.5, 0.0, 0.0, 0.5, 0.1, 0.025])

    @staticmethod
    def features(context: np.ndarray) -> np.ndarray:
        """Regression input of a context: cube x, y, the grasp yaw g and g², goal x, y, z.

        g is the cube's yaw folded into the hand's [−π/4, π/4) by the cube's quarter-turn
        symmetry (:func:`~mp_gym.envs._pick_planner.grasp_yaw`): a raw angle of period 2π
        is not a linear feature; g² carries the quaternion's second-order term.
        """
        from mp_gym.envs._pick_planner import grasp_yaw

        g = grasp_yaw(context[2], 0.0)
        return np.array([context[0], context[1], g, g * g, *context[3:6]])

    def contextual_demonstration(self, env: Any, context: np.ndarray
                                 ) -> tuple[np.ndarray, np.ndarray]:
        """The trajectory predicted for ``context`` by the regression over the recorded
        demonstration set (class docstring), from the home pose over the whole episode."""
        from mp_gym._specs._demo_regression import episode_prediction, fit_demo_set
        from mp_gym.envs._pick_planner import is_table_goal

        fitted = self.__dict__.get("_fitted")
        if fitted is None:
            fitted = self._fitted = fit_demo_set(
                SPEC.demo_file, self.features, lambda c: bool(is_table_goal(c[5])))
        T, model = fitted
        context = np.asarray(context, dtype=float)
        Y = model.predict(self.features(context), bool(is_table_goal(context[5])))
        return episode_prediction(env, T, Y)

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


# 40 basis functions: eight waypoint segments in 3.9 s need narrow ones (imitation error);
# the gripper is open, except where the timed events (gripper_commands) close it
SPEC = TaskSpec.conventional(
    "PandaPickPlace", PandaPickPlaceAdapter,
    ("CartesianDMP", "ProMP", "ProDMP"), n_weights_per_dim=40,
    search_scales=dict(goal_position=0.004, goal_rotation=0.02, weights=0.05, duration=0.01))
"""PandaPickPlace: pick a 5 cm cube and place it on the table or hold it in the air (context:
cube x, y, yaw, goal x, y, z)."""
