"""Every registered env id survives pickle, copy.copy, copy.deepcopy and cloudpickle.

The copy is independent (stepping it leaves the original alone) and bit-identical (both
continue exactly as an untouched env of the same seed does).
"""

from __future__ import annotations

import copy
import functools
import pickle

import gymnasium as gym
import numpy as np
import pytest

import mp_gym  # noqa: F401  (registers the ids)

cloudpickle = pytest.importorskip("cloudpickle")

IDS = [name for name in gym.registry if name.startswith("mp_gym/")]
COPIES = {
    "pickle": lambda env: pickle.loads(pickle.dumps(env)),
    "copy": copy.copy,
    "deepcopy": copy.deepcopy,
    "cloudpickle": lambda env: cloudpickle.loads(cloudpickle.dumps(env)),
}
STEPS = {"step": (2, 3), "episodic": (1, 1)}  # an episodic step is a whole episode


def _actions(env, n: int) -> list[np.ndarray]:
    env.action_space.seed(5)
    return [env.action_space.sample() * 0.1 for _ in range(n)]  # small: stay in the workspace


def _steps(env, actions) -> list[tuple]:
    rows = []
    for action in actions:
        obs, reward, terminated, truncated, _ = env.step(action)
        rows.append((np.asarray(obs).copy(), float(reward), terminated, truncated))
        if terminated or truncated:
            env.reset(seed=11)
    return rows


def _same(a: list[tuple], b: list[tuple]) -> None:
    assert len(a) == len(b)
    for x, y in zip(a, b, strict=True):
        np.testing.assert_array_equal(x[0], y[0])
        assert x[1:] == y[1:]


@functools.cache
def _reference(env_id: str) -> tuple[int, list[np.ndarray], list[tuple]]:
    """An untouched env's run: (steps before the copy, actions, expected rows after it)."""
    reference = gym.make(env_id).unwrapped
    reference.reset(seed=3)
    before, after = STEPS["episodic" if hasattr(reference, "theta_size") else "step"]
    actions = _actions(reference, before + after)
    expected = _steps(reference, actions)[before:]
    reference.close()
    return before, actions, expected


def test_every_registered_id_is_covered():
    assert len(IDS) >= 7
    assert {"mp_gym/PandaReach-v0", "mp_gym/PandaReach-CartesianDMP-v0"} <= set(IDS)


@pytest.mark.parametrize("how", list(COPIES))
@pytest.mark.parametrize("env_id", IDS)
def test_copies_are_independent_and_bit_identical(env_id, how):
    before, actions, expected = _reference(env_id)
    env = gym.make(env_id).unwrapped
    env.reset(seed=3)
    _steps(env, actions[:before])
    clone = COPIES[how](env)  # the episodic envs' primitives pickle through to_dict
    assert clone is not env
    _same(_steps(clone, actions[before:]), expected)  # the copy continues the run
    _same(_steps(env, actions[before:]), expected)  # and left the original alone
    for e in (env, clone):
        e.close()
