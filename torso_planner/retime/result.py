"""The outcome of ``retime``: status, reason, trajectory, timings."""
from __future__ import annotations

from dataclasses import dataclass

from torso_planner.status import Status
from torso_planner.retime.trajectory import Trajectory


@dataclass(frozen=True, eq=False)
class RetimeResult:
    """Outcome of ``retime``.

    Attributes:
        status: ``Status.OK`` or ``Status.RETIME_INFEASIBLE``.
        reason: human-readable explanation ("" when ok).
        trajectory: the ``Trajectory`` when ok, else None.
        gridpoints: number of grid intervals N used (N+1 gridpoints).
        timings: {"setup_s", "solve_s", "total_s"} wall-clock seconds.
        return_code: TOPP-RA's return code name ("Ok", "FailUncontrollable", ...) or
            "static_precheck" when the static torque check failed before TOPP-RA ran.
        failing_s: the path position where it failed (None when ok).
    """

    status: Status
    reason: str
    trajectory: Trajectory | None
    gridpoints: int
    timings: dict
    return_code: str = ""
    failing_s: float | None = None

    @property
    def ok(self) -> bool:
        return self.status is Status.OK

    @property
    def duration_s(self) -> float | None:
        return None if self.trajectory is None else self.trajectory.duration_s
