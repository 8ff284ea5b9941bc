"""The contextual imitation of PandaPickPlace / PandaDoorOpen is learned from the recorded set.

:class:`~mp_gym._specs._demo_regression.DemoRegression` against a NumPy least-squares oracle,
its validation, and the adapters: trained on the shipped demonstrations (training seeds only),
close to the scripted plan on held-out contexts but not equal to it (it is not the oracle).
"""

from __future__ import annotations

import numpy as np
import pytest

from mp_gym._specs._demo_regression import DemoRegression
from mp_gym.assets import asset_path
from mp_gym.episodic import make_episodic


def _quat_rows(n: int) -> np.ndarray:
    q = np.tile([0.0, 1.0, 0.0, 0.0], (n, 1))  # pointing down: the poses' own convention
    return q


def test_exact_linear_data_is_recovered_as_the_least_squares_oracle() -> None:
    rng = np.random.default_rng(0)
    X = rng.uniform(-1.0, 1.0, size=(12, 3))
    A, b = rng.normal(size=(3, 5 * 3)), rng.normal(size=5 * 3)
    positions = (X @ A + b).reshape(12, 5, 3)
    poses = np.concatenate([positions, np.repeat(_quat_rows(5)[None], 12, axis=0)], axis=2)
    model = DemoRegression(X, ["a"] * 12, poses, ridge=0.0)
    x = rng.uniform(-1.0, 1.0, size=3)
    oracle = np.linalg.lstsq(np.c_[np.ones(12), X], positions.reshape(12, -1), rcond=None)[0]
    expected = (np.r_[1.0, x] @ oracle).reshape(5, 3)
    # ridge 0 on exact data: the normal equations' round-off only
    np.testing.assert_allclose(model.predict(x, "a")[:, :3], expected, atol=1e-10)
    np.testing.assert_allclose(model.predict(x, "a")[:, 3:], _quat_rows(5), atol=1e-12)


def test_groups_have_their_own_model_and_a_constant_feature_is_harmless() -> None:
    X = np.array([[0.0, 1.0], [1.0, 1.0], [2.0, 1.0], [0.0, 1.0], [1.0, 1.0]])
    shift = np.array([0.0, 0.0, 0.0, 5.0, 5.0])  # group "b" lies 5 m higher
    positions = np.stack([np.c_[X[:, :1], X[:, :1], shift[:, None]]] * 2, axis=1)
    poses = np.concatenate([positions, np.repeat(_quat_rows(2)[None], 5, axis=0)], axis=2)
    model = DemoRegression(X, ["a", "a", "a", "b", "b"], poses, ridge=0.0)
    np.testing.assert_allclose(model.predict([1.5, 1.0], "a")[0, :3], [1.5, 1.5, 0.0],
                               atol=1e-12)
    np.testing.assert_allclose(model.predict([0.5, 1.0], "b")[0, :3], [0.5, 0.5, 5.0],
                               atol=1e-12)
    assert model.groups == ("a", "b")


def test_bad_input_names_the_argument() -> None:
    poses = np.zeros((3, 4, 7))
    poses[..., 4] = 1.0
    X = np.zeros((3, 2))
    with pytest.raises(ValueError, match="features"):
        DemoRegression(X[:2], ["a"] * 3, poses)
    with pytest.raises(ValueError, match="poses"):
        DemoRegression(X, ["a"] * 3, poses[..., :6])
    with pytest.raises(ValueError, match="ridge"):
        DemoRegression(X, ["a"] * 3, poses, ridge=-1.0)
    with pytest.raises(ValueError, match="group 'b'"):
        DemoRegression(X, ["a", "a", "b"], poses)
    model = DemoRegression(X, ["a"] * 3, poses)
    with pytest.raises(ValueError, match="group"):
        model.predict([0.0, 0.0], "c")
    with pytest.raises(ValueError, match="features"):
        model.predict([0.0], "a")


@pytest.mark.parametrize(("task", "demo_file", "train_tol", "plan_tol"), [
    # tolerances: the recorded demos' own variation (waypoints moved by N(0, 2 mm); door
    # opening × (1 + N(0, 0.05))) and the regression's held-out error, measured: pick
    # residual max 3.9 mm, held-out 13.7 mm (table goals at the box's edge); door 7.2 mm,
    # 3.7 mm
    ("PandaPickPlace", "panda_pick_place.npz", 0.006, 0.025),
    ("PandaDoorOpen", "panda_door_open.npz", 0.010, 0.010),
])
def test_contextual_imitation_is_learned_from_the_recorded_demonstrations(
        task: str, demo_file: str, train_tol: float, plan_tol: float) -> None:
    env = make_episodic(task, mode="contextual")
    with np.load(asset_path("demos", demo_file)) as demos:
        contexts, Y, T = demos["contexts"], demos["Y"], demos["T"]
    assert len(contexts) <= 30
    for context, recorded in zip(contexts[:5], Y[:5], strict=True):  # fits its training data
        times, poses = env.adapter.contextual_demonstration(env.env, context)
        np.testing.assert_allclose(times[1:], T, atol=1e-12)
        assert np.abs(poses[1:, :3] - recorded[:, :3]).max() < train_tol
    deviations = []
    for seed in (10_000, 10_001, 10_002, 10_003):  # held out: near the plan, not the plan
        context = env.reset(seed=seed)[0]
        assert not any(np.allclose(context, c) for c in contexts)
        _, learned = env.adapter.contextual_demonstration(env.env, context)
        _, plan = env.adapter.demonstration(env.env, context)
        np.testing.assert_allclose(learned[0], plan[0], atol=1e-9)  # both start at home
        deviations.append(np.abs(learned[:, :3] - plan[:, :3]).max())
        norms = np.linalg.norm(learned[:, 3:], axis=1)
        np.testing.assert_allclose(norms, 1.0, atol=1e-12)
    assert max(deviations) < plan_tol and min(deviations) > 1e-4
    env.close()


def test_a_longer_episode_holds_the_last_prediction_and_another_dt_resamples() -> None:
    from types import SimpleNamespace

    from mp_gym._specs._demo_regression import episode_prediction

    env = make_episodic("PandaPickPlace", mode="contextual").env
    T = env.dt * np.arange(1, 4)
    Y = np.tile([0.5, 0.0, 0.3, 0.0, 1.0, 0.0, 0.0], (3, 1))
    Y[:, 0] += [0.01, 0.02, 0.03]
    fake = SimpleNamespace(dt=env.dt, episode_steps=5, controller=env.controller, arms=env.arms)
    times, poses = episode_prediction(fake, T, Y)
    np.testing.assert_allclose(times, env.dt * np.arange(6), atol=1e-15)
    np.testing.assert_array_equal(poses[1:4], Y)
    np.testing.assert_array_equal(poses[4], Y[-1])  # held after the demonstrations' end
    fake.dt, fake.episode_steps = env.dt / 2, 4  # half the control period: midpoints
    times, poses = episode_prediction(fake, T, Y)
    np.testing.assert_allclose(poses[3, 0], 0.5 * (Y[0, 0] + Y[1, 0]), atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(poses[:, 3:], axis=1), 1.0, atol=1e-12)
