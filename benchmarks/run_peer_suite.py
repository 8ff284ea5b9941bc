"""Run movement_primitives' own test suite against mp_gym through an import alias.

Outside CI only: it needs a git snapshot of dfki-ric/movement_primitives (the tag of the
installed version, 0.9.1) and writes everything into a scratch folder (never the repo).
Nothing of the peer's test code is kept in this project; the script extracts ``test/`` from
the snapshot with ``git archive`` into the scratch folder and puts a ``movement_primitives``
alias package in front of it on ``PYTHONPATH``. The alias maps every
``movement_primitives[.sub[.module]]`` import to

* ``--target compat``:   ``mp_gym.compat.movement_primitives[.sub[.module]]`` one to one;
* ``--target policies``: ``mp_gym.policies`` for every module (where the names coincide);
* ``--target peer``:     the installed library itself (the baseline).

Excluded (``docs/compatibility.md`` lists why): the tests of the private Cython module
``dmp_fast`` (whole file, and the tests elsewhere that import it), URDF kinematics and
PyBullet simulation (need numba/pybullet and URDF files), and the LASA download.

Usage::

    python benchmarks/run_peer_suite.py --snapshot /path/to/movement_primitives.git \
        --target compat --workdir /tmp/peer_suite_compat
"""

from __future__ import annotations

import argparse
import json
import os
import re
import subprocess
import sys
import tarfile
import tempfile
from pathlib import Path

EXCLUDED_FILES = {
    "test_dmp_fast.py": "private Cython module dmp_fast",
    "test_kinematics.py": "URDF kinematics (numba, URDF files)",
    "test_simulation.py": "PyBullet simulation",
    "test_dmp_to_state_space_distribution.py": "downloads the LASA data set (load_lasa)",
}
EXCLUDED_TESTS = {
    "test_dataset.py::test_lasa": "downloads the LASA data set",
}
# tests outside test_dmp_fast.py that import the private Cython module are excluded too;
# they are found by scanning the test's source for ``dmp_fast`` (see _cython_tests)

ALIAS = '''"""Import alias: movement_primitives -> {target} (written by run_peer_suite.py)."""
import importlib
import importlib.abc
import importlib.util
import sys

_TARGET = {target!r}
_FLAT = {flat!r}


class _Alias(importlib.abc.MetaPathFinder, importlib.abc.Loader):
    def find_spec(self, name, path=None, target=None):
        if name.startswith("movement_primitives."):
            return importlib.util.spec_from_loader(name, self, is_package=True)
        return None

    def create_module(self, spec):
        rest = spec.name[len("movement_primitives"):]
        module = importlib.import_module(_TARGET if _FLAT else _TARGET + rest)
        return module

    def exec_module(self, module):
        pass


sys.meta_path.insert(0, _Alias())
_top = importlib.import_module(_TARGET)
for _name in dir(_top):
    if not _name.startswith("__"):
        globals()[_name] = getattr(_top, _name)
'''


def _cython_tests(test_dir: Path) -> list[str]:
    """Node ids of tests (outside the excluded files) whose body imports dmp_fast."""
    ids = []
    for path in sorted(test_dir.glob("test_*.py")):
        if path.name in EXCLUDED_FILES:
            continue
        source = path.read_text()
        for match in re.finditer(r"^def (test_\w+)\(.*?(?=^def |\Z)", source, re.S | re.M):
            if "dmp_fast" in match.group(0):
                ids.append(f"{path.name}::{match.group(1)}")
    return ids


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--snapshot", required=True, help="git dir of movement_primitives")
    parser.add_argument("--tag", default="0.9.1")
    parser.add_argument("--target", choices=["compat", "policies", "peer"], default="compat")
    parser.add_argument("--workdir", default=None, help="scratch folder (default: a temp dir)")
    parser.add_argument("--json", default=None, help="write the summary here")
    args = parser.parse_args(argv)

    work = Path(args.workdir or tempfile.mkdtemp(prefix="peer_suite_"))
    if str(work.resolve()).startswith(str(Path(__file__).resolve().parents[1])):
        parser.error("--workdir must be outside the repository")
    work.mkdir(parents=True, exist_ok=True)
    archive = subprocess.run(["git", "--git-dir", args.snapshot, "archive", args.tag, "test"],
                             check=True, capture_output=True).stdout
    tar_path = work / "test.tar"
    tar_path.write_bytes(archive)
    with tarfile.open(tar_path) as tar:
        tar.extractall(work, filter="data")
    test_dir = work / "test"

    env = dict(os.environ, MPLBACKEND="Agg")
    if args.target != "peer":
        shim = work / "alias" / "movement_primitives"
        shim.mkdir(parents=True, exist_ok=True)
        target = ("mp_gym.compat.movement_primitives" if args.target == "compat"
                  else "mp_gym.policies")
        (shim / "__init__.py").write_text(
            ALIAS.format(target=target, flat=args.target == "policies"))
        env["PYTHONPATH"] = str(work / "alias")

    deselect = [*EXCLUDED_TESTS, *_cython_tests(test_dir)]
    cmd = [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "-rfE",
           "--continue-on-collection-errors",
           "--rootdir", str(work), str(test_dir)]
    cmd += [f"--ignore={test_dir / name}" for name in EXCLUDED_FILES]
    cmd += [f"--deselect=test/{node}" for node in deselect]
    result = subprocess.run(cmd, cwd=work, env=env, capture_output=True, text=True)
    print(result.stdout[-20000:])
    print(result.stderr[-3000:], file=sys.stderr)
    last = result.stdout.strip().splitlines()[-1] if result.stdout.strip() else ""
    counts = {k: int(v) for v, k in re.findall(r"(\d+) (passed|failed|error|errors)", last)}
    summary = {"target": args.target, "tag": args.tag, "summary": last, "counts": counts,
               "excluded_files": EXCLUDED_FILES, "deselected": deselect}
    if args.json:
        Path(args.json).write_text(json.dumps(summary, indent=2))
    print(json.dumps(summary, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
