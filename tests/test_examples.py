"""Every example runs headless with its tiny budget (``--quick``), as CI smoke-runs them."""

import os
import subprocess
import sys
from pathlib import Path

import pytest

EXAMPLES = sorted((Path(__file__).resolve().parents[1] / "examples").glob("*.py"))


def test_examples_exist_and_follow_the_convention():
    assert EXAMPLES
    for path in EXAMPLES:
        text = path.read_text()
        assert text.lstrip().startswith('"""'), f"{path.name} needs a docstring (what it shows)"
        assert 'if __name__ == "__main__":' in text, path.name
        assert "--quick" in text, f"{path.name} needs a tiny-budget --quick flag"


@pytest.mark.parametrize("path", EXAMPLES, ids=lambda p: p.name)
def test_example_runs_quick(path, tmp_path):
    env = {**os.environ, "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")}
    run = subprocess.run([sys.executable, str(path), "--quick", "--output-dir", str(tmp_path)],
                         capture_output=True, text=True, timeout=600, cwd=tmp_path, env=env)
    assert run.returncode == 0, run.stderr[-3000:]
    assert any(tmp_path.iterdir()), f"{path.name} wrote nothing to --output-dir"
