"""Task spec and episodic adapter of PandaDoorOpen."""

from __future__ import annotations

from typing import Any

import numpy as np

from mp_gym._specs._task import TaskAdapter, TaskSpec

__all__ = ["SPEC", "PandaDoorOpenAdapter"]


class PandaDoorOpenAdapter(TaskAdapter):
    """PandaDoorOpen: imitate the lever-and-arc demonstration; the gripper is a timed event.

    As for :class:`PandaPickPlaceAdapter`, the gripper is not a primitive dimension: it is
    pre-opened to 3.5 cm and closes at :data:`~mp_gym.envs.panda_door_open.CLOSE_TIME`
    × θ's duration scale.

    Contextual mode (the held-out imitation): **learned** from the 30 recorded training
    demonstrations of ``assets/demos/panda_door_open.npz`` (30 training contexts, one demo
    each, opening to 0.45 rad × (1 + N(0, 0.05))): a ridge regression
    (:class:`~mp_gym._specs._demo_regression.DemoRegression`) from the door's x, y and width
    to the whole commanded pose trajectory, one model per hinge side (mirror images, not a
    linear change). Why a linear model: the grasp path is an arc about the hinge, whose
    centre moves with x, y and width and whose radius grows with the width, so each control
    step's target is close to linear in them; why the trajectory and not the weights: the
    same model serves CartesianDMP and ProMP. The demonstrator never runs on a held-out
    context (oracle mode is separate).
    """

    def demonstration(self, env: Any, context: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        from mp_gym.envs.panda_door_open import demonstration

        # the whole episode (the primitive then holds still: no extrapolation past its end)
        return self.episode_demonstration(env, context, demonstration)

    def goal(self, env: Any, context: np.ndarray) -> np.ndarray:
        return self.contextual_demonstration(env, context)[1][-1]

    def reference_context(self, env: Any) -> np.ndarray:
        return np.array([0.60, 0.0, 1.0, 0.325])

    @staticmethod
    def features(context: np.ndarray) -> np.ndarray:
        """Regression input of a context: door x, y and width (the side picks the model)."""
        return np.array([context[0], context[1], context[3]])

    def contextual_demonstration(self, env: Any, context: np.ndarray
                                 ) -> tuple[np.ndarray, np.ndarray]:
        """The trajectory predicted for ``context`` by the regression over the recorded
        demonstration set (class docstring), from the home pose over the whole episode."""
        from mp_gym._specs._demo_regression import episode_prediction, fit_demo_set

        fitted = self.__dict__.get("_fitted")
        if fitted is None:
            fitted = self._fitted = fit_demo_set(SPEC.demo_file, self.features,
                                                 lambda c: float(np.sign(c[2])))
        T, model = fitted
        context = np.asarray(context, dtype=float)
        Y = model.predict(self.features(context), float(np.sign(context[2])))
        return episode_prediction(env, T, Y)

    def gripper_commands(self, env: Any, context: np.ndarray, times: np.ndarray,
                         time_scale: float) -> np.ndarray:
        from mp_gym.envs.panda_door_open import gripper_schedule

        return gripper_schedule(times, time_scale)

    def invalid(self, contexts: np.ndarray) -> tuple[np.ndarray, str]:
        return ~np.isin(contexts[:, 2], (-1.0, 1.0)), "the context `side` must be -1 or +1"


# the gripper is open, except where the timed events (gripper_commands) close it
SPEC = TaskSpec.conventional(
    "PandaDoorOpen", PandaDoorOpenAdapter,
    ("CartesianDMP", "ProMP", "ProDMP"), n_weights_per_dim=30,
    search_scales=dict(goal_position=0.004, goal_rotation=0.02, weights=0.05, duration=0.01))
"""PandaDoorOpen: unlatch a door by its lever and open it (context: door x, y, hinge side,
width)."""
