"""Exceptions of the planner package (expected failures are a ``Status``, not an exception)."""
from __future__ import annotations

from feasibility.errors import BackendError, InvalidInputError, TorsoError, UnknownNameError


class PlannerError(TorsoError):
    """Root of errors raised on purpose by ``planner`` (itself under ``feasibility.TorsoError``)."""


class TrajectoryFileError(PlannerError, ValueError):
    """A trajectory file cannot be read: missing columns, NaN, non-monotonic time, ...

    Attributes:
        path: the file.
        detail: what is wrong, with the data.
    """

    def __init__(self, path, detail: str):
        self.path = str(path)
        self.detail = detail
        super().__init__(f"{self.path}: {detail}")


class TaskFileError(PlannerError, ValueError):
    """A task file (JSON/TOML of LiftTask fields) cannot be read or is not a table.

    Attributes:
        path: the file.
        detail: what is wrong.
    """

    def __init__(self, path, detail: str):
        self.path = str(path)
        self.detail = detail
        super().__init__(f"{self.path}: {detail}")


__all__ = ["PlannerError", "TrajectoryFileError", "TaskFileError", "BackendError", "InvalidInputError", "UnknownNameError"]
