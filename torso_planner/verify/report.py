"""Results of the dense verification: one violation, the per-sample report, the between-samples report.

``verify`` (``torso_planner.verify.verify``) checks the samples of a trajectory and returns a
``VerifyReport``; ``verify_between_samples`` (``torso_planner.verify.between``) bounds the torques
between them and returns a ``BetweenReport``; ``with_between`` joins the two.
"""
from __future__ import annotations

from dataclasses import dataclass, field, replace

FAMILIES = ("joint_limits", "coupling", "speed_limits", "torque_recomputed", "torque_columns",
            "kinematic_consistency", "payload", "task_match", "acceleration_limits", "torque_rate")
"""The check families of ``verify`` and ``torso check`` (one JUnit test case each)."""


@dataclass(frozen=True)
class Violation:
    """One sample that breaks one constraint.

    Attributes:
        time_s: sample time [s].
        constraint: constraint name (see ``torso_planner.verify.verify``).
        amount: how far past the limit (always > 0), in the constraint's unit.
        message: e.g. ``"tau2 = -231.20 N m below the limit -230.00 N m by 1.2 N m at t = 0.5120 s"``.
        family: the check family it belongs to (``FAMILIES``), e.g. ``"torque_recomputed"``.
    """

    time_s: float
    constraint: str
    amount: float
    message: str
    family: str = ""


@dataclass(frozen=True)
class VerifyReport:
    """Result of ``verify``.

    Attributes:
        ok: no violation at all.
        n_samples: samples checked.
        violations: the first ``max_per_constraint`` violations of each constraint, sorted by time.
        total_violations: number of (sample, constraint) pairs that violate.
        by_constraint: {name: (count, worst amount)} for each violated constraint.
        max_tau_ratio: peak |tau| / |limit| over tau2 and tau3 (limit on the side of the torque's sign).
        tau_ratios: (tau2, tau3) peak ratios separately.
        max_speed_ratio: peak |qd_j| / speed limit_j over the three joints.
        elapsed_s: wall-clock time of the check [s].
    """

    ok: bool
    n_samples: int
    violations: tuple
    total_violations: int
    by_constraint: dict = field(default_factory=dict)
    max_tau_ratio: float = 0.0
    tau_ratios: tuple = (0.0, 0.0)
    max_speed_ratio: float = 0.0
    elapsed_s: float = 0.0
    between: "BetweenReport | None" = None

    def summary(self, limit: int = 5) -> str:
        """A few lines for humans: verdict, peaks and the first violations."""
        head = (f"{'OK' if self.ok else 'FAILED'}: {self.n_samples} samples, {self.total_violations} violations, "
                f"peak tau ratio {self.max_tau_ratio:.3f}, peak speed ratio {self.max_speed_ratio:.3f}")
        lines = [head] + [f"  {v.message}" for v in self.violations[:limit]]
        if len(self.violations) > limit:
            lines.append(f"  ... ({self.total_violations - limit} more)")
        return "\n".join(lines)


@dataclass(frozen=True)
class BetweenReport:
    """Result of ``verify_between_samples``: bounds that hold at every instant, not only at samples.

    Attributes:
        ok: every bound inside its limit.
        n_pieces: smooth pieces the trajectory was cut into (between samples and breakpoints).
        violations: ``Violation`` per (piece, constraint) whose bound leaves the limit, first few
            per constraint (constraints ``tau2_between``, ``tau3_between``: family ``torque_recomputed``;
            ``rate2``, ``rate3``: family ``torque_rate``).
        tau_over_nm: (2,) largest amount by which the bound on tau2, tau3 (every payload of the
            interval, every disturbance in the bound) crosses the shrunk limits [N m] (<= 0: inside).
        peak_rate_bound_nm_s: (2,) bound on sup |d tau2/dt|, sup |d tau3/dt| [N m/s].
        third_derivative_nm_s3: the bound used for |d^3 tau/dt^3| per kg of lumped mass [N m/(kg s^3)].
        elapsed_s: wall-clock time [s].
    """

    ok: bool
    n_pieces: int
    violations: tuple
    tau_over_nm: tuple
    peak_rate_bound_nm_s: tuple
    third_derivative_nm_s3: float
    elapsed_s: float


def with_between(report: VerifyReport, between: BetweenReport) -> VerifyReport:
    """``report`` (samples) joined with ``between`` (between samples): ok only if both are."""
    by = dict(report.by_constraint)
    for v in between.violations:
        n, worst = by.get(v.constraint, (0, 0.0))
        by[v.constraint] = (n + 1, max(worst, v.amount))
    viol = tuple(sorted(report.violations + between.violations, key=lambda v: (v.time_s, v.constraint)))
    return replace(report, ok=report.ok and between.ok, violations=viol,
                   total_violations=report.total_violations + len(between.violations), by_constraint=by,
                   between=between)


__all__ = ["BetweenReport", "FAMILIES", "VerifyReport", "Violation", "with_between"]
