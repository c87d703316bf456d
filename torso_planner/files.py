"""Writing output files safely: atomically, and one writer per output directory.

``atomic_output(path)`` yields a temporary path in the same directory and renames it over
``path`` only when the block succeeds, so a reader (or a crash, or a full disk) never leaves a
truncated file behind: there is either the old file or the complete new one.
``locked_directory(path)`` takes an exclusive, non-blocking lock on a directory for one writer
(``fcntl.flock`` on a lock file, released when the process exits even if it is killed).
"""
from __future__ import annotations

import contextlib
import os
import tempfile
from pathlib import Path

from torso_planner.errors import InvalidInputError, TorsoError


LOCK_NAME = ".lock"
"""The lock file ``locked_directory`` holds inside an output directory."""


class OutputBusyError(TorsoError):
    """Another process is writing to the same output directory.

    Attributes:
        path: the directory.
        holder: what the lock file says about its holder (e.g. "pid 1234: torso lift").
    """

    def __init__(self, path, holder: str):
        self.path = str(path)
        self.holder = holder
        super().__init__(f"{self.path}: another process is writing to this directory ({holder}); "
                         f"wait for it or choose another output directory")


@contextlib.contextmanager
def atomic_output(path):
    """Yield a temporary path next to ``path``; on success it replaces ``path`` (fsynced)."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp" + path.suffix, dir=path.parent)
    os.close(fd)
    try:
        yield Path(tmp)
        with open(tmp, "rb+") as fh:
            os.fsync(fh.fileno())
        os.chmod(tmp, 0o666 & ~_umask())        # mkstemp makes 0600; an output file gets the usual mode
        os.replace(tmp, path)
    finally:
        Path(tmp).unlink(missing_ok=True)


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def write_text_atomic(path, text: str) -> Path:
    """Write ``text`` (UTF-8) to ``path`` atomically; returns the path."""
    with atomic_output(path) as tmp:
        tmp.write_text(text, encoding="utf-8")
    return Path(path)


def output_directory(value, argument: str = "--out") -> Path:
    """A usable output directory path: not empty, not an existing file; created if missing."""
    if value is None or str(value).strip() == "":
        raise InvalidInputError(argument, "must name a directory, got an empty string")
    p = Path(value)
    if p.exists() and not p.is_dir():
        raise InvalidInputError(argument, f"{str(p)!r} exists and is not a directory")
    p.mkdir(parents=True, exist_ok=True)
    return p


@contextlib.contextmanager
def locked_directory(path, owner: str):
    """Hold an exclusive lock on directory ``path`` (``LOCK_NAME`` inside it) or raise OutputBusyError."""
    import fcntl
    lock = Path(path) / LOCK_NAME
    fh = open(lock, "a+")
    try:
        try:
            fcntl.flock(fh.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            fh.seek(0)
            holder = fh.read().strip()[:200] or "unknown holder"
            raise OutputBusyError(path, holder) from None
        fh.seek(0)
        fh.truncate()
        fh.write(f"pid {os.getpid()}: {owner}\n")
        fh.flush()
        yield Path(path)
    finally:
        fh.close()
