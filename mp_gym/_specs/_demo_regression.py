"""Contextual imitation learned from a recorded demonstration set: a ridge regression.

:class:`DemoRegression` fits, per group of contexts (e.g. table / air goals, left / right
hinge), one linear map from context features to the whole demonstrated pose trajectory:

    Y(c)[k] = b[k] + W[k] φ(c),     k = 1 … n (every control step, position and quaternion)

fitted by ridge regression over the demonstrations of the group on standardised features.
This is the mean of a contextual ProMP with one basis function per control step (Paraschos
et al., "Probabilistic Movement Primitives", NIPS 2013, conditioning the weights on the
context) or, equivalently for a primitive whose imitation is linear in the demonstration,
a linear regression from the context to the primitive's weights; regressing the trajectory
keeps it independent of the primitive kind (CartesianDMP and ProMP imitate the prediction).
Predicted quaternions are normalised (the regression of unit quaternions of one sign
convention is close to unit for the small rotations between demonstrations).

Importing this module imports neither gymnasium nor mujoco.
"""

from __future__ import annotations

from collections.abc import Callable, Hashable, Sequence
from typing import Any

import numpy as np

__all__ = ["DemoRegression", "episode_prediction", "fit_demo_set"]


class DemoRegression:
    """Ridge regression from context features to demonstrated pose trajectories, per group.

    Parameters
    ----------
    features : ndarray, shape (N, d)
        Context features of the N demonstrations.
    groups : sequence of hashable, length N
        Group of each demonstration; :meth:`predict` uses the model of the context's group.
    poses : ndarray, shape (N, n, 7)
        Demonstrated poses (position, unit quaternion wxyz, one sign convention).
    ridge : float
        Ridge penalty on the standardised feature weights (not on the intercept), relative
        to the group's number of demonstrations.

    Raises
    ------
    ValueError
        Shapes that disagree, a group with fewer than two demonstrations, a negative or
        non-finite ``ridge``.
    """

    def __init__(self, features: np.ndarray, groups: Sequence[Hashable], poses: np.ndarray,
                 ridge: float = 1e-3) -> None:
        features = np.asarray(features, dtype=float)
        poses = np.asarray(poses, dtype=float)
        groups = list(groups)
        if features.ndim != 2 or poses.ndim != 3 or poses.shape[2] != 7:
            raise ValueError(f"features must be (N, d) and poses (N, n, 7); got "
                             f"{features.shape} and {poses.shape}")
        if not len(features) == len(poses) == len(groups):
            raise ValueError(f"features, groups and poses must have one row per demonstration;"
                             f" got {len(features)}, {len(groups)} and {len(poses)}")
        if not (np.isfinite(ridge) and ridge >= 0.0):
            raise ValueError(f"ridge must be finite and >= 0; got {ridge}")
        self.n_steps = poses.shape[1]
        self._models: dict[Hashable, tuple[np.ndarray, ...]] = {}
        for group in dict.fromkeys(groups):
            rows = np.array([g == group for g in groups])
            if rows.sum() < 2:
                raise ValueError(f"group {group!r} needs at least 2 demonstrations; got "
                                 f"{int(rows.sum())}")
            self._models[group] = self._fit(features[rows], poses[rows], ridge)

    @staticmethod
    def _fit(X: np.ndarray, Y: np.ndarray, ridge: float) -> tuple[np.ndarray, ...]:
        mean, scale = X.mean(axis=0), X.std(axis=0)
        varies = scale > 1e-12  # a constant feature (e.g. goal_z of table goals): weight 0
        scale = np.where(varies, scale, 1.0)
        Z = ((X - mean) / scale)[:, varies]
        targets = Y.reshape(len(Y), -1)
        intercept = targets.mean(axis=0)
        gram = Z.T @ Z + ridge * len(Z) * np.eye(Z.shape[1])
        weights = np.zeros((X.shape[1], targets.shape[1]))
        weights[varies] = np.linalg.solve(gram, Z.T @ (targets - intercept))
        return mean, scale, intercept, weights

    @property
    def groups(self) -> tuple[Hashable, ...]:
        """The groups with a fitted model."""
        return tuple(self._models)

    def predict(self, features: np.ndarray, group: Hashable) -> np.ndarray:
        """Predicted poses (n, 7) for one context's ``features`` (d,) in ``group``."""
        if group not in self._models:
            raise ValueError(f"group must be one of {self.groups}; got {group!r}")
        mean, scale, intercept, weights = self._models[group]
        features = np.asarray(features, dtype=float)
        if features.shape != mean.shape:
            raise ValueError(f"features must have shape {mean.shape}; got {features.shape}")
        Y = (intercept + ((features - mean) / scale) @ weights).reshape(self.n_steps, 7)
        Y[:, 3:] /= np.linalg.norm(Y[:, 3:], axis=1, keepdims=True)
        return Y


def fit_demo_set(demo_file: str, features: Callable[[np.ndarray], np.ndarray],
                 group: Callable[[np.ndarray], Hashable], ridge: float = 1e-3
                 ) -> tuple[np.ndarray, DemoRegression]:
    """The control times ``T`` (n,) and the :class:`DemoRegression` of a shipped set.

    ``demo_file`` is a file of ``assets/demos`` (arrays ``T``, ``Y`` commanded poses,
    ``contexts``: training contexts only, :mod:`mp_gym.envs.protocol`); ``features(context)``
    and ``group(context)`` give each demonstration's regression input.
    """
    from mp_gym.assets import asset_path

    with np.load(asset_path("demos", demo_file)) as demos:
        T, Y, contexts = demos["T"], demos["Y"], demos["contexts"]
    X = np.array([features(c) for c in contexts])
    return T, DemoRegression(X, [group(c) for c in contexts], Y, ridge)


def episode_prediction(env: Any, T: np.ndarray, Y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Times from 0 and poses over ``env``'s whole episode: the start pose (home) at t = 0,
    then the predicted poses ``Y`` (n, 7) at the demonstration's control times ``T`` (n,),
    held after the demonstration's end and resampled (linear, quaternions renormalised) if
    ``env``'s control period differs from the demonstrations'."""
    from mp_gym.envs._demo_tools import home_pose

    pos, quat = home_pose(env)
    sign = 1.0 if quat @ Y[0, 3:] >= 0.0 else -1.0  # the predictions' sign convention
    times = env.dt * np.arange(int(env.episode_steps) + 1)
    known_t = np.r_[0.0, T]
    known = np.vstack([np.r_[pos, sign * quat], Y])
    if len(known_t) >= len(times) and np.allclose(known_t[:len(times)], times, atol=1e-9):
        return times, known[:len(times)]
    poses = np.column_stack([np.interp(times, known_t, column) for column in known.T])
    poses[:, 3:] /= np.linalg.norm(poses[:, 3:], axis=1, keepdims=True)
    return times, poses
