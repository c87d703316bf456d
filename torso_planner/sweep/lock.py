"""One sweep at a time writes to an output directory: the project's directory lock, and who holds it.

The lock is ``torso_planner.files.locked_directory`` (the same as ``torso lift --out``): an
exclusive, non-blocking ``fcntl.flock`` on the file ``LOCK_NAME`` in the directory, holding the
text ``"pid N: OWNER"``; it goes with the process, so a killed sweep leaves no stale lock (the file
stays; it is not the lock). A sweep's owner is ``"sweep NAME"``.

``hold(out_dir, name)`` takes it for a sweep (creating the directory) and raises
``SweepLockedError`` at once (no waiting) when another process holds it; ``holder(out_dir)``
says who holds it without creating, taking or changing anything (``--dry-run``, and a
``SweepStore`` that must not repair or append while another process writes).
"""
from __future__ import annotations

import contextlib
import fcntl
import os
import re
from dataclasses import dataclass
from pathlib import Path

from torso_planner.files import LOCK_NAME, OutputBusyError, locked_directory, output_directory
SWEEP_OWNER = "sweep"
"""First word of a sweep's owner text in the lock file (``"sweep NAME"``)."""
_HOLDER_TEXT = re.compile(r"pid (\d+): (.*)", re.S)
MAX_HOLDER_BYTES = 200
"""Bytes of the lock file that are read (``locked_directory`` writes one short line)."""


@dataclass(frozen=True)
class LockHolder:
    """Who holds a directory's lock, from the lock file's text ``"pid N: OWNER"``.

    Attributes:
        pid: the holder's process id (0: unknown, e.g. it has not written the file yet).
        owner: what it is (``"sweep small"``, ``"torso lift"``; "" if unknown).
    """

    pid: int
    owner: str

    @classmethod
    def parse(cls, text: str) -> "LockHolder":
        m = _HOLDER_TEXT.fullmatch(text.strip())
        return cls(int(m.group(1)), m.group(2).strip()) if m else cls(0, "")

    @property
    def is_sweep(self) -> bool:
        return self.owner == SWEEP_OWNER or self.owner.startswith(SWEEP_OWNER + " ")

    @property
    def is_this_process(self) -> bool:
        return self.pid == os.getpid()

    def describe(self, out_dir) -> str:
        """E.g. ``"another sweep is writing to out/s (pid 12)"``, ``"another process is writing to out/s (pid 7: torso lift)"``."""
        who = f"pid {self.pid}" if self.pid else "pid unknown"
        if self.is_sweep or not self.owner:
            return f"another sweep is writing to {out_dir} ({who})"
        return f"another process is writing to {out_dir} ({who}: {self.owner})"


class SweepLockedError(OutputBusyError):
    """Another process is writing to this sweep output directory (it holds its lock).

    Attributes:
        out_dir: the directory.
        pid: the process id of the holder (0 if unknown).
        owner: what the holder is (``"sweep NAME"``, ``"torso lift"``, or "").
    """

    def __init__(self, out_dir, holder: LockHolder):
        super().__init__(out_dir, f"pid {holder.pid}: {holder.owner}")
        self.out_dir = Path(out_dir)
        self.pid = holder.pid
        self.owner = holder.owner
        self.args = (f"{holder.describe(self.out_dir)}; wait for it to finish or choose another --out",)


def holder(out_dir) -> LockHolder | None:
    """Who holds ``out_dir``'s lock, or None (creates, takes and changes nothing); the calling process
    counts as a holder if it holds the lock (``LockHolder.is_this_process``)."""
    try:
        fd = os.open(Path(out_dir) / LOCK_NAME, os.O_RDONLY)
    except (FileNotFoundError, NotADirectoryError):
        return None
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_SH | fcntl.LOCK_NB)
        except BlockingIOError:
            try:
                text = os.pread(fd, MAX_HOLDER_BYTES, 0).decode("utf-8", "replace")
            except OSError:
                text = ""
            return LockHolder.parse(text)
        fcntl.flock(fd, fcntl.LOCK_UN)
        return None
    finally:
        os.close(fd)


def other_writer(out_dir) -> LockHolder | None:
    """The holder of ``out_dir``'s lock if it is another process, else None."""
    h = holder(out_dir)
    return None if h is None or h.is_this_process else h


@contextlib.contextmanager
def hold(out_dir, name: str):
    """Hold ``out_dir``'s lock for the sweep ``name`` (the directory is created; yielded as a Path);
    SweepLockedError if taken, InvalidInputError (``--out``) if ``out_dir`` is an existing file."""
    out = output_directory(out_dir, "--out")
    stack = contextlib.ExitStack()
    try:
        stack.enter_context(locked_directory(out, f"{SWEEP_OWNER} {name}"))
    except OutputBusyError as exc:
        raise SweepLockedError(out, LockHolder.parse(exc.holder)) from None
    with stack:
        yield out
