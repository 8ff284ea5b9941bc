"""File helpers shared by every package: writes that never leave a half-written file.

This module imports only the standard library, so every sub-package may use it.
"""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path
from typing import Any

__all__ = ["atomic_write_bytes", "atomic_write_json"]


def _umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def atomic_write_bytes(path: str | os.PathLike[str], data: bytes, *,
                       make_parents: bool = False) -> None:
    """Write ``data`` to ``path`` so that a reader sees the old or the new file, never half.

    The bytes go to a temporary file in the same folder, are flushed to disk and then
    renamed over ``path`` with :func:`os.replace` (atomic on POSIX and Windows); on any
    error the temporary file is removed and the old file is left as it was.

    Parameters
    ----------
    path : path-like
        Target file.
    data : bytes
        Complete new content.
    make_parents : bool, optional
        Create missing parent folders (otherwise a missing folder is an error).
    """
    path = Path(path)
    if make_parents:
        path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        os.fchmod(fd, 0o666 & ~_umask())  # mkstemp makes 0600; results are ordinary files
        with os.fdopen(fd, "wb") as file:
            file.write(data)
            file.flush()
            os.fsync(file.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def atomic_write_json(path: str | os.PathLike[str], document: Any, *, indent: int = 1,
                      make_parents: bool = True) -> None:
    """Write a JSON document atomically (floats keep their exact ``repr``)."""
    atomic_write_bytes(path, (json.dumps(document, indent=indent) + "\n").encode(),
                       make_parents=make_parents)
