"""Task spec and episodic adapter of PandaBoxPush."""

from __future__ import annotations

from typing import Any

import numpy as np

from mp_gym._specs._task import TaskAdapter, TaskSpec

__all__ = ["SPEC", "PandaBoxPushAdapter"]


class PandaBoxPushAdapter(TaskAdapter):
    """PandaBoxPush: imitate the TCP trajectory that the state-feedback demonstrator executed.

    The demonstrator (:class:`~mp_gym.envs.panda_box_push.BoxPushDemonstrator`) reacts to the
    measured box pose, so it is run once per context in the step-based env and the
    controller's TCP target after every control step (what the arm was made to follow) is
    imitated over the whole episode (4 s, 60 basis functions per dimension). Contextual mode:
    a goal shift does not move the box, so the contextual primitive imitates the nearest of 28
    reference demonstrations (2 x × 2 sides × 7 yaws, box start without offset) moved to the
    context's box start and target (:meth:`contextual_demonstration`).
    """

    reference_yaws = 2.0 * np.pi * np.arange(7) / 7
    """Yaws of the contextual references (51° apart: within 0.45 rad of every target yaw, so
    that 2 x × 2 sides × 7 yaws = 28 demonstrations stay within the 30 of the held-out
    protocol)."""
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
        from mp_gym.envs.protocol import context_seed

        context = np.asarray(context, dtype=float)  # the episode's physics (context_seed)
        demo_env.reset(seed=context_seed(context), options={"context": context})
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
        """The reference nearest to ``context``: same side, nearer x, nearest yaw, box start
        without offset."""
        x = min(self.reference_x, key=lambda v: abs(v - context[0]))
        gap = np.abs((self.reference_yaws - context[2] + np.pi) % (2.0 * np.pi) - np.pi)
        return np.array([x, 0.36 if context[1] >= 0 else -0.36,
                         self.reference_yaws[int(np.argmin(gap))], 0.0, 0.0, 0.0])

    def contextual_demonstration(self, env: Any, context: np.ndarray
                                 ) -> tuple[np.ndarray, np.ndarray]:
        """The reference demonstration moved to the context's box start and target.

        With the box's progress ``p`` along its demonstrated path (0 while the rod picks up
        the box, 1 at the end), the TCP path is
        ``Y + (1 - p) (S(Y) - Y) + p (target - target_ref)``: ``S`` is the rigid motion of the
        box start (rotation by ``dyaw`` about the nominal start, then the shift ``(dx, dy)``),
        so the rod enters the moved box's corner, and the end is shifted to the new target;
        the yaw comes from the nearest reference (51° grid).
        """
        from mp_gym.envs.panda_box_push import BOX_START

        reference, T, Y, progress = self.reference_demonstration(env, context,
                                                                 self._run_demonstrator)
        dx, dy, dyaw = (float(v) for v in context[3:6])
        c, s = np.cos(dyaw), np.sin(dyaw)
        rel = Y[:, :2] - BOX_START
        start_moved = BOX_START + np.array([dx, dy]) + rel @ np.array([[c, s], [-s, c]])
        Y[:, :2] += (1.0 - progress[:, None]) * (start_moved - Y[:, :2]) \
            + progress[:, None] * (np.asarray(context[:2]) - reference[:2])
        return T, Y

    def goal(self, env: Any, context: np.ndarray) -> np.ndarray:
        return self.contextual_demonstration(env, context)[1][-1]

    def reference_context(self, env: Any) -> np.ndarray:
        return np.array([0.45, 0.35, 0.0, 0.0, 0.0, 0.0])  # the box centre is too close

    def invalid(self, contexts: np.ndarray) -> tuple[np.ndarray, str]:
        from mp_gym.envs.panda_box_push import BOX_START, MIN_DISTANCE

        start = BOX_START + contexts[:, 3:5]
        near = np.linalg.norm(contexts[:, :2] - start, axis=1) < MIN_DISTANCE
        return near, f"the target must be at least {MIN_DISTANCE} m from the box start"


SPEC = TaskSpec(
    name="PandaBoxPush",
    entry_point="mp_gym.envs.panda_box_push:PandaBoxPush",
    adapter=PandaBoxPushAdapter,
    primitives=("CartesianDMP", "ProMP", "ProDMP", "ProDMP-Replan"),
    demo_file="panda_box_push.npz",
    n_weights_per_dim=60,  # the feedback path of the 4 s push needs narrow basis functions
    gripper=-1.0,  # closed on the rod
    # the rod must meet the box's face where it steers it: far below the 5 cm tolerance
    search_scales={"goal_position": 0.003, "goal_rotation": 0.02, "weights": 0.1,
                   "duration": 0.01},
)
"""PandaBoxPush: push a closed box to a target pose (context: target x, y, yaw, then the box
start offset dx, dy, dyaw)."""
