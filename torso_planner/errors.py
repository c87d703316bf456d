"""The exception root of the project and its subclasses.

Every error the library raises on purpose derives from :class:`TorsoError`, so a caller can
catch one type. Subclasses carry the offending data as fields, not only in the message.
Expected failures of planning (infeasible start, timeout, ...) are *statuses*, not exceptions.
"""
from __future__ import annotations


class TorsoError(Exception):
    """Root of every error raised on purpose by ``torso_planner``."""


class InvalidInputError(TorsoError, ValueError):
    """A public function got an argument it cannot use (shape, NaN, range, unknown name).

    Attributes:
        argument: name of the offending argument.
        detail: what is wrong, with the data (e.g. ``"got shape (3,)"``).
    """

    def __init__(self, argument: str, detail: str):
        self.argument = argument
        self.detail = detail
        super().__init__(f"{argument}: {detail}")


class UnknownNameError(InvalidInputError, KeyError):
    """A name (preset, planner, ...) that is not registered; the message lists the choices."""

    def __init__(self, kind: str, name: str, choices):
        self.kind = kind
        self.name = name
        self.choices = tuple(sorted(choices))
        super().__init__(kind, f"unknown {kind} {name!r}; choose one of {', '.join(self.choices)}")

    def __str__(self) -> str:  # KeyError would otherwise repr() the message
        return f"{self.argument}: {self.detail}"


class BackendError(TorsoError, RuntimeError):
    """A dependency (OMPL, TOPP-RA, Pinocchio) failed in a way we did not expect; wraps its error."""

    def __init__(self, backend: str, detail: str):
        self.backend = backend
        self.detail = detail
        super().__init__(f"{backend}: {detail}")


class PlannerError(TorsoError):
    """Errors of planning, trajectory and task files (a ``TorsoError``)."""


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
