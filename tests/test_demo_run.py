"""The pieces of ``mp-gym demo`` (the whole run is tested in ``tests/test_cli.py``)."""

import numpy as np
import pytest

from mp_gym._demo_run import DemoConfig, fit_shipped_demos, run_demo


def test_fit_reproduces_every_shipped_demonstration():
    dmp, summary = fit_shipped_demos()
    assert summary["n_demos"] == 30
    assert summary["max_position_error_m"] < 5e-3  # 10 RBFs per dim on smooth 3 s reaches
    assert summary["max_rotation_error_rad"] < np.deg2rad(1.0)
    _, Y = dmp.open_loop()
    assert Y.shape[1] == 7
    assert np.allclose(np.linalg.norm(Y[:, 3:], axis=1), 1.0)  # unit quaternions


@pytest.mark.parametrize(("field", "value", "message"), [
    ("n_contexts", 0, "n_contexts"), ("budget", -1, "budget"),
    ("evaluator", "ray", "evaluator")])
def test_bad_settings_fail_before_any_work(tmp_path, field, value, message):
    with pytest.raises(ValueError, match=message):
        run_demo(tmp_path / "out", DemoConfig()._replace(**{field: value}))
    assert not (tmp_path / "out").exists()
