"""Re-verify a trajectory file independently of how it was made (``torso check``).

The torques are recomputed from q, dq, ddq and the payload column with the Pinocchio model and
checked against the limits; the file's own tau columns must be inside the limits and agree with
the recomputation; joint limits (Table I), the coupling q4 = -(q2 + q3), speed limits, and the
consistency of q, dq, ddq (trapezoidal integration between samples) are checked too.
"""
from __future__ import annotations

import functools
import time
from dataclasses import dataclass, replace
from pathlib import Path
from xml.sax.saxutils import escape, quoteattr

import numpy as np

from feasibility import Torso
from feasibility.dynamics import TorsoDynamics

from .errors import TrajectoryFileError
from .table import TrajectoryTable
from .verify import VerifyReport, Violation, verify

TAU_COLUMN_TOL_NM = 0.05
"""Allowed difference between a file's tau column and the recomputed torque [N m] (CSV rounding)."""
MIN_RATE_HZ = 100.0
"""A file sampled more coarsely than this somewhere cannot be verified between its samples."""
REST_TOL_RAD_S = 1e-3
"""Joint speed allowed at the first and last sample (a trajectory starts and ends at rest) [rad/s]."""
DENSE_STEP_S = 2e-3
"""Steps up to this are dense enough (>= 500 Hz) for a tight q/dq/ddq consistency check [s]."""
TCP_TOL_M = 1e-6
"""Allowed difference between the x_m, z_m columns and FK(q2, q3) [m]."""


@dataclass(frozen=True)
class CheckResult:
    """Outcome of checking one trajectory table.

    Attributes:
        ok: no violation of any kind.
        report: the dense verification (recomputed torques, limits, speeds, coupling).
        violations: all violations (verification plus file-level checks), sorted by time.
        checks: per check family, the number of violations (for the JUnit report).
        elapsed_s: time taken [s].
        notes: limits of what could be verified (e.g. a file too coarse for a tight ddq check).
    """

    ok: bool
    report: VerifyReport
    violations: tuple[Violation, ...]
    checks: dict
    n_samples: int
    elapsed_s: float
    notes: tuple[str, ...] = ()


@functools.lru_cache(maxsize=16)
def _dynamics(torso: Torso, payload_kg: float) -> TorsoDynamics:
    return TorsoDynamics(torso, payload_kg=payload_kg)


def _family(constraint: str) -> str:
    c = constraint.lower()
    if c.startswith("tau") and "column" in c:
        return "torque_columns"
    if c.startswith("tau"):
        return "torque_recomputed"
    if "coupling" in c or c.startswith("q4"):
        return "coupling"
    if c.startswith(("qdd", "ddq")):
        return "acceleration_limits"
    if c.startswith(("qd", "dq")) or "speed" in c or c.startswith("rest"):
        return "speed_limits"
    if "consisten" in c or c.startswith("sampling") or c.startswith("tcp"):
        return "kinematic_consistency"
    if c.startswith("payload"):
        return "payload"
    return "joint_limits"


def check_table(table: TrajectoryTable, torso: Torso, *, payload_kg: float | None = None,
                tau_limits_nm=None, task_payload_kg: float | None = None,
                min_rate_hz: float = MIN_RATE_HZ, accel_limit_rad_s2: float | None = None) -> CheckResult:
    """Check a table.

    Args:
        table: the trajectory.
        torso: the robot model (its torque limits unless ``tau_limits_nm`` is given).
        payload_kg: override the file's payload column for every row [kg].
        tau_limits_nm: ((tau2_lo, tau2_hi), (tau3_lo, tau3_hi)) [N m], overriding the torso's.
        task_payload_kg: the payload the task was planned for (e.g. from the JSON sidecar); the
            payload column must then be 0 in the ``approach`` phase and this value in ``grasp``/``lift``.
        min_rate_hz: the largest allowed time step is 1 / min_rate_hz (coarser files cannot be verified).
        accel_limit_rad_s2: optional symmetric joint acceleration limit (q1..q3) [rad/s^2].
    """
    t0 = time.perf_counter()
    if tau_limits_nm is not None:
        torso = torso.with_tau_limits(tau_limits_nm)
    limits = torso.tau_limits_nm
    payload = table.payload_kg if payload_kg is None else np.full(len(table), float(payload_kg))
    tau_re = np.empty((len(table), 2))
    reports = []
    for m in np.unique(payload):
        sel = payload == m
        dyn = _dynamics(torso, float(m))
        q3 = table.q[sel, :3]
        tau3 = dyn.inverse_dynamics(q3, table.dq[sel, :3], table.ddq[sel, :3])
        reports.append(verify(table.t_s[sel], q3, table.dq[sel, :3], table.ddq[sel, :3], torso, dyn, limits,
                              coupling_q4=table.q[sel, 3], tau_nm=tau3,
                              accel_limits_rad_s2=None if accel_limit_rad_s2 is None else (accel_limit_rad_s2,) * 3))
        tau_re[sel] = tau3[:, 1:]
    extra: list[Violation] = []
    t = table.t_s
    for i, name in enumerate(("tau2", "tau3")):
        lo, hi = limits[i]
        col = table.tau[:, i]
        for k in np.flatnonzero((col < lo - 0.01) | (col > hi + 0.01))[:5]:
            side, lim = ("below", lo) if col[k] < lo else ("above", hi)
            extra.append(Violation(float(t[k]), f"{name} column", float(abs(col[k] - lim)),
                                   f"t = {t[k]:.3f} s: file's {name}_nm = {col[k]:.2f} N m {side} the limit {lim:g} N m"))
        diff = np.abs(col - tau_re[:, i])
        for k in np.flatnonzero(diff > TAU_COLUMN_TOL_NM)[:5]:
            extra.append(Violation(float(t[k]), f"{name} column", float(diff[k]),
                                   f"t = {t[k]:.3f} s: file's {name}_nm = {col[k]:.2f} N m but the dynamics give "
                                   f"{tau_re[k, i]:.2f} N m (difference {diff[k]:.2f} N m)"))
    extra += _consistency(table)
    extra += _file_level(table, torso, task_payload_kg, min_rate_hz)
    merged = list(v for r in reports for v in r.violations) + extra
    merged.sort(key=lambda v: v.time_s)
    report = _merge_reports(reports)
    checks = {f: 0 for f in ("joint_limits", "coupling", "speed_limits", "torque_recomputed", "torque_columns",
                             "kinematic_consistency", "payload", "acceleration_limits")}
    for v in merged:
        checks[_family(v.constraint)] += 1
    notes = []
    dt_max = float(np.diff(table.t_s).max())
    if dt_max > DENSE_STEP_S:
        notes.append(f"sampled at {1.0 / dt_max:.0f} Hz in places: the ddq columns are checked only loosely and "
                     f"nothing between samples is seen; export at >= {1.0 / DENSE_STEP_S:.0f} Hz for a dense check")
    return CheckResult(ok=not merged, report=report, violations=tuple(merged), checks=checks,
                       n_samples=len(table), elapsed_s=time.perf_counter() - t0, notes=tuple(notes))


def _merge_reports(reports: list[VerifyReport]) -> VerifyReport:
    if len(reports) == 1:
        return reports[0]
    first = reports[0]
    return replace(first, ok=all(r.ok for r in reports), n_samples=sum(r.n_samples for r in reports),
                   violations=tuple(sorted((v for r in reports for v in r.violations), key=lambda v: v.time_s)),
                   total_violations=sum(r.total_violations for r in reports),
                   tau_ratios=tuple(max(r.tau_ratios[i] for r in reports) for i in range(2)),
                   max_tau_ratio=max(r.max_tau_ratio for r in reports),
                   max_speed_ratio=max(r.max_speed_ratio for r in reports),
                   elapsed_s=sum(r.elapsed_s for r in reports))


def _consistency(table: TrajectoryTable) -> list[Violation]:
    """q, dq, ddq must fit together: trapezoidal integration between neighbouring samples.

    The trapezoidal rule is exact for constant or linear acceleration, so the tolerance only
    allows for acceleration *jumps* inside a step (TOPP-RA's piecewise-constant path
    acceleration), plus small floors. It does not grow with |ddq| itself, so scaling the ddq
    columns down (which would hide torque) is caught.
    """
    h = np.diff(table.t_s)[:, None]
    q, dq, ddq = table.q, table.dq, table.ddq
    jump = np.abs(np.diff(ddq, axis=0))
    # a step can hold several acceleration jumps: take the largest jump of the step and its two
    # neighbours, and allow twice the single-jump error
    jn = jump.copy()
    jn[1:] = np.maximum(jn[1:], jump[:-1])
    jn[:-1] = np.maximum(jn[:-1], jump[1:])
    err_q = np.abs(np.diff(q, axis=0) - h * 0.5 * (dq[1:] + dq[:-1]))
    err_v = np.abs(np.diff(dq, axis=0) - h * 0.5 * (ddq[1:] + ddq[:-1]))
    tol_q = 1e-5 + 0.5 * h ** 2 * jn
    tol_v = 1e-5 + h * jn
    # Coarser than DENSE_STEP_S, a step can hide whole TOPP-RA grid intervals (short bursts of
    # acceleration that no sample sees), so there the tolerance also admits accelerations of the
    # size seen around the step. Such a file cannot prove its ddq columns (see ``CheckResult.notes``).
    coarse = h > DENSE_STEP_S
    if coarse.any():
        a = np.abs(ddq)
        an = np.maximum(a[1:], a[:-1])
        an[1:] = np.maximum(an[1:], an[:-1])
        an[:-1] = np.maximum(an[:-1], an[1:])
        tol_q = np.where(coarse, tol_q + 0.5 * h ** 2 * an, tol_q)
        tol_v = np.where(coarse, tol_v + 3e-3 + h * an, tol_v)
    out = []
    for err, tol, what in ((err_q, tol_q, "q vs dq"), (err_v, tol_v, "dq vs ddq")):
        bad = np.argwhere(err > tol)
        for k, j in bad[:5]:
            out.append(Violation(float(table.t_s[k + 1]), f"consistency {what} q{j + 1}", float(err[k, j]),
                                 f"t = {table.t_s[k + 1]:.3f} s: q{j + 1} samples are inconsistent ({what}: "
                                 f"step error {err[k, j]:.2e} above tolerance {tol[k, j]:.2e})"))
    return out


def _file_level(table: TrajectoryTable, torso: Torso, task_payload_kg, min_rate_hz: float) -> list[Violation]:
    """Sampling density, rest at both ends, TCP columns vs FK, payload per phase."""
    out = []
    t = table.t_s
    dt = np.diff(t)
    k = int(np.argmax(dt))
    if dt[k] > 1.0 / min_rate_hz + 1e-9:
        out.append(Violation(float(t[k + 1]), "sampling", float(dt[k]),
                             f"t = {t[k]:.3f}..{t[k + 1]:.3f} s: a step of {dt[k] * 1000:.1f} ms "
                             f"({1.0 / dt[k]:.1f} Hz); at least {min_rate_hz:g} Hz is needed to verify between samples"))
    for k, where in ((0, "start"), (len(table) - 1, "end")):
        v = float(np.abs(table.dq[k, :3]).max())
        if v > REST_TOL_RAD_S:
            out.append(Violation(float(t[k]), f"rest at the {where}", v,
                                 f"t = {t[k]:.3f} s: the trajectory does not {where} at rest (|dq| = {v:.3g} rad/s)"))
    err = np.hypot(*(torso.fk(table.q[:, 1:3]) - table.tcp).T)
    for k in np.flatnonzero(err > TCP_TOL_M)[:5]:
        out.append(Violation(float(t[k]), "tcp columns", float(err[k]),
                             f"t = {t[k]:.3f} s: x_m, z_m are {err[k] * 1000:.3g} mm from FK(q2, q3)"))
    if task_payload_kg is not None:
        expect = np.where(table.phase == "approach", 0.0, float(task_payload_kg))
        known = np.isin(table.phase, ("approach", "grasp", "lift"))
        bad = np.flatnonzero(known & (np.abs(table.payload_kg - expect) > 1e-9))
        for k in bad[:5]:
            out.append(Violation(float(t[k]), "payload column", float(abs(table.payload_kg[k] - expect[k])),
                                 f"t = {t[k]:.3f} s: payload_kg = {table.payload_kg[k]:g} in phase {table.phase[k]}, "
                                 f"the task carries {expect[k]:g} kg there"))
    return out


def read_sidecar(csv_path) -> dict | None:
    """The JSON sidecar written next to a trajectory CSV (same name, .json), or None."""
    import json
    side = Path(csv_path).with_suffix(".json")
    if not side.is_file():
        return None
    try:
        d = json.loads(side.read_text())
    except (OSError, ValueError) as exc:
        raise TrajectoryFileError(side, f"sidecar is not readable JSON: {exc}") from exc
    return d if isinstance(d, dict) else None


def check_file(path, torso: Torso | None = None, *, use_sidecar: bool = True, **kw) -> CheckResult:
    """Read (TrajectoryFileError on malformed input) and check a trajectory CSV.

    With ``use_sidecar`` and a ``.json`` sidecar next to the file, its torque limits (unless
    ``tau_limits_nm`` is given) and its task payload (the payload column must match it per phase)
    are used.
    """
    table = TrajectoryTable.read_csv(path)
    side = read_sidecar(path) if use_sidecar else None
    if side is not None:
        lims = side.get("tau_limits_nm")
        if kw.get("tau_limits_nm") is None and lims is not None:
            kw["tau_limits_nm"] = tuple(tuple(float(v) for v in pair) for pair in lims)
        acc = (side.get("task") or {}).get("accel_limit_rad_s2")
        if acc is not None and kw.get("accel_limit_rad_s2") is None:
            kw["accel_limit_rad_s2"] = float(acc)
        pay = (side.get("task") or {}).get("payload_kg")
        if pay is not None and kw.get("payload_kg") is None:
            kw.setdefault("task_payload_kg", float(pay))
    return check_table(table, torso or Torso.justin(), **kw)


def write_junit(result: CheckResult, path, name: str) -> Path:
    """A JUnit XML report: one test case per check family, failures carrying the first violations."""
    path = Path(path)
    cases = []
    for family, count in result.checks.items():
        if count:
            msgs = [v.message for v in result.violations if _family(v.constraint) == family][:10]
            body = escape("\n".join(msgs))
            cases.append(f'    <testcase classname="torso.check" name={quoteattr(family)}>\n'
                         f'      <failure message={quoteattr(msgs[0])}>{body}</failure>\n    </testcase>')
        else:
            cases.append(f'    <testcase classname="torso.check" name={quoteattr(family)}/>')
    failures = sum(1 for c in result.checks.values() if c)
    xml = (f'<?xml version="1.0" encoding="UTF-8"?>\n<testsuites>\n'
           f'  <testsuite name={quoteattr("torso check " + name)} tests="{len(result.checks)}" failures="{failures}" '
           f'errors="0" time="{result.elapsed_s:.4f}">\n' + "\n".join(cases) + "\n  </testsuite>\n</testsuites>\n")
    path.write_text(xml)
    return path
