"""File helpers shared by every package: writes that never leave a half-written file.

This module imports only the standard library and :mod:`mp_gym.errors` (a leaf), so every
sub-package may use it. Also: output-path checks made before any computation, and the lock
that keeps two runs out of one folder.
"""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path
from typing import Any

from mp_gym.errors import MPGymError

__all__ = ["OutputError", "RunLock", "atomic_write_bytes", "atomic_write_json", "check_output_dir",
           "check_output_file", "clean_orphans"]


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


class OutputError(MPGymError, ValueError):
    """An output path that cannot be written (a file, read-only, missing permissions)."""


def _first_existing(path: Path) -> Path:
    path = Path(os.path.abspath(path))
    while not path.exists() and path != path.parent:
        path = path.parent
    return path


def check_output_file(path: str | os.PathLike[str], what: str = "--output") -> Path:
    """Check that ``path`` can be written as a file (creates nothing); return it.

    Raises
    ------
    OutputError
        ``path`` is a folder, a parent is a file, or the folder it would go to is read-only.
    """
    path = Path(path)
    if path.is_dir():
        raise OutputError(f"{what} {os.fspath(path)!r} is a folder; expected a file name")
    _check_writable_folder(path, path.parent, what)
    if path.exists() and not os.access(path, os.W_OK):
        raise OutputError(f"{what} {os.fspath(path)!r} is read-only")
    return path


def _check_writable_folder(path: Path, folder: Path, what: str) -> None:
    """Raise :class:`OutputError` (about ``path``) unless the nearest existing one of
    ``folder`` and its parents is a writable folder."""
    existing = _first_existing(folder)
    if not existing.is_dir():
        raise OutputError(f"{what} {os.fspath(path)!r}: {os.fspath(existing)!r} is a file, "
                          "not a folder")
    if not os.access(existing, os.W_OK | os.X_OK):
        raise OutputError(f"{what} {os.fspath(path)!r}: {os.fspath(existing)!r} is not "
                          "writable")


def check_output_dir(path: str | os.PathLike[str], *, what: str = "--output",
                     run_files: tuple[str, ...] = (), resume: bool = False,
                     overwrite: bool = False, checkpoint: str | None = None) -> Path:
    """Check an output folder before any computation (creates nothing); return it.

    Parameters
    ----------
    path : path-like
        The folder (it may not exist yet).
    run_files : tuple of str
        Files whose presence means the folder already holds a run: then ``resume`` or
        ``overwrite`` is required.
    checkpoint : str, optional
        With ``resume``: this file must exist in the folder.

    Raises
    ------
    OutputError
        ``path`` is a file or not writable; it holds a run and neither ``resume`` nor
        ``overwrite`` is given; ``resume`` without a checkpoint; both flags together.
    """
    path = Path(path)
    if resume and overwrite:
        raise OutputError("--resume and --overwrite exclude each other")
    _check_writable_folder(path, path, what)
    if path.is_dir():
        for name in (*run_files, checkpoint or ""):
            if name and (path / name).exists() and not os.access(path / name, os.W_OK):
                raise OutputError(f"{what}: {os.fspath(path / name)!r} is read-only")
    found = [name for name in run_files if (path / name).exists()]
    if found and not resume and not overwrite:
        raise OutputError(f"{what} {os.fspath(path)!r} already holds a run ({', '.join(found)});"
                          " pass --resume to continue it, --overwrite to replace it, or "
                          "choose another folder")
    if resume and checkpoint is not None and not (path / checkpoint).is_file():
        raise OutputError(f"--resume: there is no checkpoint {os.fspath(path / checkpoint)!r} "
                          "to continue from; start without --resume")
    return path


class RunLock:
    """An exclusive lock on an output folder for the lifetime of a run (``with RunLock(p):``).

    The lock is ``flock`` on ``<folder>/.<name>.lock`` (released by the kernel when the
    process dies, so a killed run leaves no stale lock). Entering creates the folder, refuses
    it when another process holds the lock, and then deletes orphan temporary files
    ``.<file>.*.tmp`` that an interrupted atomic write left behind (no other run can be
    writing them). Without ``fcntl`` (Windows) the lock is a no-op.
    """

    def __init__(self, folder: str | os.PathLike[str], name: str = "mp_gym") -> None:
        self.folder = Path(folder)
        self.path = self.folder / f".{name}.lock"
        self._file: Any = None

    def __enter__(self) -> RunLock:
        self.folder.mkdir(parents=True, exist_ok=True)
        file = open(self.path, "a+")
        try:
            import fcntl
        except ImportError:  # pragma: no cover - Windows
            fcntl = None
        if fcntl is not None:
            try:
                fcntl.flock(file.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError:
                file.seek(0)
                owner = file.read().strip() or "?"
                file.close()
                raise OutputError(f"{os.fspath(self.folder)!r} is in use by another mp_gym run "
                                  f"(pid {owner}); wait for it or choose another folder"
                                  ) from None
        file.seek(0)
        file.truncate()
        file.write(str(os.getpid()))
        file.flush()
        self._file = file
        clean_orphans(self.folder)
        return self

    def __exit__(self, *exc: object) -> None:
        if self._file is not None:
            self._file.close()  # releases the flock
            self._file = None


def clean_orphans(folder: str | os.PathLike[str]) -> list[Path]:
    """Delete the temporary files of interrupted atomic writes (``.*.tmp``) in ``folder`` and
    its sub-folders; returns them. Call only while holding the folder's :class:`RunLock`."""
    removed = []
    for tmp in Path(folder).rglob(".*.tmp"):
        if tmp.is_file():
            tmp.unlink(missing_ok=True)
            removed.append(tmp)
    return removed
