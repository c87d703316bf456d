"""Was a lift executed within tolerance? The statuses and the tolerances that decide them.

An execution is ``ok`` when the TCP tracking error stays within ``tcp_error_m`` (default 5 mm),
the motors saturate for at most ``saturation_s`` (default 0: never), and the joints stay within
Table I up to ``table1_rad`` (default 0), and, for a task planned in a scene, no robot geom
penetrates a scene geom (``torso_planner.execute.contacts``: no tolerance, a contact is a failure).
Otherwise the status names the first failure in the order diverged > collision > saturated >
joint_limits > tracking_error (a numerical failure first; then a collision, the failure a scene
task is checked for, whose contact forces distort everything after it; then the cause before its
consequences: a saturated motor lets the joints fall behind, out of Table I and off the path), and
the reason lists every failure with its numbers. Expected failures are statuses, not exceptions.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum

from torso_planner.execute.contacts import ContactReport
from torso_planner.execute.metrics import ExecutionMetrics
from torso_planner.validate import bounded_scalar


class ExecStatus(str, Enum):
    """Outcome of an execution; the value is what the JSON carries."""

    OK = "ok"
    DIVERGED = "diverged"                # the simulation became non-finite or MuJoCo reported a bad state
    COLLISION = "collision"              # a robot geom penetrated a scene geom
    SATURATED = "saturated"              # a motor's command exceeded its limit for longer than allowed
    JOINT_LIMITS = "joint_limits"        # the joints left Table I
    TRACKING_ERROR = "tracking_error"    # the TCP left the planned path by more than the tolerance

    def __str__(self) -> str:
        return self.value


@dataclass(frozen=True)
class Tolerances:
    """Acceptance thresholds of an execution.

    Attributes:
        tcp_error_m: largest TCP tracking error accepted [m] (5 mm).
        saturation_s: longest total time any motor may saturate [s] (0).
        table1_rad: largest Table I excursion accepted [rad] (0).
    """

    tcp_error_m: float = 0.005
    saturation_s: float = 0.0
    table1_rad: float = 0.0

    def __post_init__(self):
        for name, hi in (("tcp_error_m", 10.0), ("saturation_s", 3600.0), ("table1_rad", math.pi)):
            object.__setattr__(self, name, bounded_scalar(getattr(self, name), name, hi))

    def to_dict(self) -> dict:
        return {"tcp_error_m": self.tcp_error_m, "saturation_s": self.saturation_s, "table1_rad": self.table1_rad}


def judge(metrics: ExecutionMetrics, tol: Tolerances, *, diverged: str = "", stopped: str = "",
          contacts: ContactReport | None = None) -> tuple[ExecStatus, str]:
    """(status, reason) of an execution.

    ``diverged``: the simulation's numerical-failure message; ``stopped``: why it stopped early
    (the end stops); "" each when it ran through. A stopped run always fails (its Table I
    excursion is beyond any tolerance the end stops allow). ``contacts``: the contact check of a
    task in a scene (None: no scene); any penetration fails.
    """
    fails: list[tuple[ExecStatus, str]] = []
    if diverged:
        fails.append((ExecStatus.DIVERGED, diverged))
    if contacts is not None and not contacts.ok:
        fails.append((ExecStatus.COLLISION, contacts.describe()))
    m = metrics
    if m.saturation_time_any_s > tol.saturation_s:
        per = ", ".join(f"tau{i + 1} {t * 1000:.0f} ms" for i, t in enumerate(m.saturation_time_s) if t > 0)
        fails.append((ExecStatus.SATURATED,
                      f"motors saturated for {m.saturation_time_any_s * 1000:.0f} ms ({per}; allowed "
                      f"{tol.saturation_s * 1000:g} ms), peak command "
                      + ", ".join(f"{r:.3f}" for r in m.peak_commanded_ratio) + " x limit (tau1..tau3)"))
    if m.table1_excursion_rad > tol.table1_rad or stopped:
        fails.append((ExecStatus.JOINT_LIMITS,
                      f"joints left Table I by up to {math.degrees(m.table1_excursion_rad):.3f} deg for "
                      f"{m.table1_time_s * 1000:.0f} ms" + (f" ({stopped})" if stopped else "")))
    if m.max_tcp_error_m > tol.tcp_error_m:
        fails.append((ExecStatus.TRACKING_ERROR,
                      f"TCP tracking error {m.max_tcp_error_m * 1000:.2f} mm above {tol.tcp_error_m * 1000:g} mm"))
    if not fails:
        return ExecStatus.OK, ""
    order = list(ExecStatus)
    fails.sort(key=lambda f: order.index(f[0]))
    return fails[0][0], "; ".join(r for _, r in fails)


__all__ = ["ExecStatus", "Tolerances", "judge"]
