"""Regenerate the recorded demonstration sets in ``assets/demos/`` (deterministic).

``python -m mp_gym.envs.make_demos`` writes one ``<name>.npz`` per entry of :data:`DEMO_SETS`;
``--only NAME`` limits the run, ``--out DIR`` writes elsewhere, ``--check`` compares with the
shipped files instead of writing (exit code 1 on a difference). Re-running gives byte-identical
files: the task's generator is seeded and the archive is written with fixed metadata.

Adding a task's set is one entry: ``"name": "module:function"``, where ``function()`` returns a
dict of numpy arrays (at least ``T`` and ``Y``; see each task's docstring for its layout).
"""

from __future__ import annotations

import argparse
import importlib
import io
import zipfile
from collections.abc import Callable
from pathlib import Path

import numpy as np

from mp_gym.assets import ASSETS_DIR

__all__ = ["DEMO_SETS", "demo_bytes", "generate", "main"]

DEMO_SETS: dict[str, str] = {
    "panda_reach": "mp_gym.envs.panda_reach:make_demo_set",
    "panda_box_push": "mp_gym.envs.panda_box_push:make_demo_set",
    "dual_panda_panel_rotate": "mp_gym.envs.dual_panda_panel_rotate:make_demo_set",
    "panda_pick_place": "mp_gym.envs.panda_pick_place:make_demo_set",
    "panda_door_open": "mp_gym.envs.panda_door_open:make_demo_set",
}
"""Demonstration set name -> ``"module:function"`` returning a dict of arrays."""


def _resolve(target: str) -> Callable[[], dict[str, np.ndarray]]:
    module, name = target.split(":")
    return getattr(importlib.import_module(module), name)


def demo_bytes(arrays: dict[str, np.ndarray]) -> bytes:
    """An ``.npz`` archive of ``arrays`` with fixed timestamps (same arrays ⇒ same bytes)."""
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w", compression=zipfile.ZIP_DEFLATED) as archive:
        for key in sorted(arrays):
            info = zipfile.ZipInfo(f"{key}.npy", date_time=(1980, 1, 1, 0, 0, 0))
            info.compress_type = zipfile.ZIP_DEFLATED
            info.external_attr = 0o644 << 16
            member = io.BytesIO()
            np.lib.format.write_array(member, np.asarray(arrays[key]), allow_pickle=False)
            archive.writestr(info, member.getvalue())
    return buffer.getvalue()


def generate(name: str) -> bytes:
    """Run the generator of one set and return the archive bytes."""
    if name not in DEMO_SETS:
        raise ValueError(f"unknown demonstration set {name!r}; sets: {sorted(DEMO_SETS)}")
    return demo_bytes(_resolve(DEMO_SETS[name])())


def main(argv: list[str] | None = None) -> int:
    """Command-line entry point; returns the exit code."""
    parser = argparse.ArgumentParser(prog="python -m mp_gym.envs.make_demos", description=__doc__)
    parser.add_argument("--only", nargs="*", default=None, help="set names (default all)")
    parser.add_argument("--out", type=Path, default=ASSETS_DIR / "demos", help="output folder")
    parser.add_argument("--check", action="store_true", help="compare, do not write")
    args = parser.parse_args(argv)
    status = 0
    for name in args.only or sorted(DEMO_SETS):
        data = generate(name)
        path = args.out / f"{name}.npz"
        if args.check:
            same = path.is_file() and path.read_bytes() == data
            print(f"{name}: {'identical' if same else 'DIFFERENT'} ({path})")
            status |= 0 if same else 1
        else:
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_bytes(data)
            print(f"{name}: wrote {path} ({len(data)} bytes)")
    return status


if __name__ == "__main__":
    raise SystemExit(main())
