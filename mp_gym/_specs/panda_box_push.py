"""Task spec and episodic adapter of PandaBoxPush."""

from __future__ import annotations

from typing import Any

import numpy as np

from mp_gym._specs._task import TaskAdapter, TaskSpec

__all__ = ["SPEC", "PandaBoxPushAdapter"]


REFERENCE_SEEDS = (3, 515, 506, 1189, 1621, 1728, 1968, 1995, 380, 1342, 1939, 1063, 123, 1471,
                   93, 850, 428, 1922, 1430, 1605, 635, 683, 1556, 688, 557, 753, 1641, 1098,
                   757, 1482)
"""Training seeds of the 30 reference contexts of the contextual imitation, as
:func:`select_reference_seeds` chooses them (a test checks that it does)."""


def select_reference_seeds(n: int = 30, candidates: range = range(2000),
                           scales: tuple[float, float] = (0.05, 0.1)) -> tuple[int, ...]:
    """Training seeds of ``n`` reference contexts: farthest-point samples of the box-frame
    targets of the contexts of the ``candidates`` seeds (up to the box's symmetries,
    :func:`~mp_gym._specs._box_push_references.select_references`), accepting a context only
    if the demonstrator pushes the box there cleanly (within half of both tolerances, so
    that the moved push keeps a margin).
    """
    from mp_gym._specs._box_push_references import select_references
    from mp_gym.envs.panda_box_push import BOX_START, PandaBoxPush, run_demonstrator
    from mp_gym.envs.protocol import context_seed

    env = PandaBoxPush()
    contexts = np.array([_context_of(env, s) for s in candidates])
    tolerances = env.success_tolerances()

    def clean(row: int) -> bool:
        info = run_demonstrator(env, context_seed(contexts[row]), context=contexts[row])
        return bool(info["is_success"]) and all(
            info[k] < 0.5 * t for k, t in tolerances.items())

    rows = select_references(contexts, n, BOX_START, scales, accept=clean)
    env.close()
    return tuple(int(candidates[r]) for r in rows)


def _context_of(env: Any, seed: int) -> np.ndarray:
    env.reset(seed=seed)
    return env.unwrapped.context.copy()


class PandaBoxPushAdapter(TaskAdapter):
    """PandaBoxPush: imitate the TCP trajectory that the state-feedback demonstrator executed.

    The demonstrator (:class:`~mp_gym.envs.panda_box_push.BoxPushDemonstrator`) reacts to the
    measured box pose, so it is run once per context in the step-based env and the
    controller's TCP target after every control step (what the arm was made to follow) is
    imitated over the whole episode (4 s, 60 basis functions per dimension).

    Contextual mode (object-centric): a goal shift does not move the box, so the contextual
    primitive imitates one of 30 reference demonstrations, recorded on the training contexts
    of :data:`REFERENCE_SEEDS`, moved onto the context's box start: the reference whose target
    *in the box start's frame* is nearest to the context's, up to the square box's quarter
    turns and mirror images (:mod:`mp_gym._specs._box_push_references`), so the box start
    offset is a rigid motion of the push and one demonstration serves eight target
    directions (:meth:`contextual_demonstration`).
    """

    reference_scales = (0.05, 0.1)
    """Units (m, rad) of the box-frame distance between targets (nearest reference and the
    farthest-point selection of the references)."""

    def reference_contexts(self, env: Any) -> np.ndarray:
        """Contexts (30, 6) of the reference demonstrations: those of the training seeds
        :data:`REFERENCE_SEEDS` (once per adapter)."""
        refs = self.__dict__.get("_reference_contexts")
        if refs is None:
            demo_env = self._private_env(env)
            refs = self._reference_contexts = np.array(
                [_context_of(demo_env, s) for s in REFERENCE_SEEDS])
        return refs

    def _private_env(self, env: Any) -> Any:
        # a private env (built once): the episodic env's own instance must not change here
        demo_env = self.__dict__.get("_demo_env")
        if demo_env is None:
            demo_env = self._demo_env = type(env.unwrapped)()
        return demo_env

    def _run_demonstrator(self, env: Any, context: np.ndarray
                          ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Times (n,), commanded TCP poses (n, 7) and box progress (n,) in [0, 1]."""
        from mp_gym.envs._demo_tools import canonical_quaternions
        from mp_gym.envs.panda_box_push import BoxPushDemonstrator
        from mp_gym.envs.protocol import context_seed

        demo_env = self._private_env(env)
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
        """The reference context whose box-frame target (up to the box's symmetries) is
        nearest to that of ``context``."""
        from mp_gym._specs._box_push_references import nearest_image
        from mp_gym.envs.panda_box_push import BOX_START

        refs = self.reference_contexts(env)
        return refs[nearest_image(context, refs, BOX_START, self.reference_scales).index]

    def contextual_demonstration(self, env: Any, context: np.ndarray
                                 ) -> tuple[np.ndarray, np.ndarray]:
        """The nearest reference demonstration moved onto the context's box start.

        The reference TCP path is moved rigidly with the box (:func:`move_path`: into the
        reference box's frame, the symmetry of the match, out of the context box's frame),
        blended from the context's start pose over the approach, and shifted by the
        remaining target offset ``p (target - moved reference target)`` with the box's
        progress ``p`` along its demonstrated path; the hand turns with the base direction
        as the demonstrator's does.
        """
        from mp_gym._specs._box_push_references import move_path, moved_target, nearest_image
        from mp_gym.envs._demo_tools import canonical_quaternions, mul_quat
        from mp_gym.envs.panda_box_push import BOX_START, BoxPushDemonstrator
        from mp_gym.policies._rotations import minimum_jerk

        context = np.asarray(context, dtype=float)
        refs = self.reference_contexts(env)
        match = nearest_image(context, refs, BOX_START, self.reference_scales)
        reference = refs[match.index]
        cache = self.__dict__.setdefault("_references", {})
        key = reference.tobytes()
        if key not in cache:
            cache[key] = self._run_demonstrator(env, reference)
        T, Y0, progress = cache[key]
        Y = Y0.copy()
        moved = move_path(Y0[:, :2], reference, context, match, BOX_START)
        ramp = minimum_jerk(T / BoxPushDemonstrator.APPROACH)[0][:, None]
        Y[:, :2] = moved + (1.0 - ramp) * (Y0[0, :2] - moved[0])
        Y[:, :2] += progress[:, None] * (context[:2] - moved_target(reference, context, match,
                                                                    BOX_START))
        # the hand turns with the base direction (as the demonstrator's): by the change of
        # the base direction of the moved path
        turn = np.arctan2(Y[:, 1], Y[:, 0]) - np.arctan2(Y0[:, 1], Y0[:, 0])
        Y[:, 3:] = canonical_quaternions(np.array([
            mul_quat(np.array([np.cos(a / 2), 0.0, 0.0, np.sin(a / 2)]), q)
            for a, q in zip(turn, Y0[:, 3:], strict=True)]))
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


# 60 basis functions: the feedback path of the 4 s push needs narrow ones; the gripper stays
# closed on the rod; the rod must meet the box's face where it steers it: goal scales far
# below the 5 cm tolerance
SPEC = TaskSpec.conventional(
    "PandaBoxPush", PandaBoxPushAdapter,
    ("CartesianDMP", "ProMP", "ProDMP", "ProDMP-Replan"), n_weights_per_dim=60, gripper=-1.0,
    search_scales=dict(goal_position=0.005, goal_rotation=0.02, weights=0.1, duration=0.01))
"""PandaBoxPush: push a closed box to a target pose (context: target x, y, yaw, then the box
start offset dx, dy, dyaw)."""
