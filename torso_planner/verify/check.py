"""Re-verify a trajectory file independently of how it was made (``torso check``).

The torques are recomputed from q, dq, ddq and the payload column with the Pinocchio model and
checked against the limits; the file's own tau columns must be inside the limits and agree with
the recomputation; joint limits (Table I), the coupling q4 = -(q2 + q3), speed limits, and the
consistency of q, dq, ddq (trapezoidal integration between samples) are checked too.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, replace
from pathlib import Path
from xml.sax.saxutils import escape, quoteattr

import numpy as np

from torso_planner.model.margins import Margins
from torso_planner.model.torso import Torso

from torso_planner.workspace import cache as models
from torso_planner.verify.check_basis import CheckBasis, resolve_basis
from torso_planner.errors import TrajectoryFileError
from torso_planner.retime.robust import Robustness
from torso_planner.verify.sidecar import LIFT_PHASES, UNLOADED_PHASES, Sidecar, read_sidecar
from torso_planner.verify.table import TrajectoryTable
from torso_planner.verify.verify import FAMILIES, VerifyReport, Violation, verify
from torso_planner.verify.scene_verify import verify_collisions
from torso_planner.errors import TorsoError
from torso_planner.world.robot_model import RobotCollisionModel
from torso_planner.plan.scene_plan import DEFAULT_MARGIN_M
from torso_planner.verify.scene_verify import phase_contexts

TAU_COLUMN_TOL_NM = 0.05
"""Allowed difference between a file's tau column and the recomputed torque [N m] (CSV rounding)."""
MIN_RATE_HZ = 100.0
"""A file sampled more coarsely than this somewhere cannot be verified between its samples."""
REST_TOL_RAD_S = 1e-3
"""Joint speed allowed at the first and last sample (a trajectory starts and ends at rest) [rad/s]."""
DENSE_STEP_S = 2e-3
"""Steps up to this are dense enough (>= 500 Hz) for a tight q/dq/ddq consistency check [s]."""
CHUNK_ROWS = 1 << 17
"""Rows per block of the per-sample checks (bounds their memory on long files)."""
DURATION_TOL_S = 1e-3
"""Allowed difference between the file's duration and its sidecar's (which rounds to 0.1 ms) [s]."""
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
        basis: what the file was checked against and where each number came from (``check_file``).
    """

    ok: bool
    report: VerifyReport
    violations: tuple[Violation, ...]
    checks: dict
    n_samples: int
    elapsed_s: float
    notes: tuple[str, ...] = ()
    basis: CheckBasis | None = None


def check_table(table: TrajectoryTable, torso: Torso, *, payload_kg: float | None = None,
                tau_limits_nm=None, task_payload_kg: float | None = None,
                min_rate_hz: float = MIN_RATE_HZ, accel_limit_rad_s2: float | None = None,
                sidecar: Sidecar | None = None, payload_tolerance_kg: float = 0.0, force_margin_n: float = 0.0,
                headroom_nm: float = 0.0, torque_rate_limit_nm_s: float | None = None,
                phases: tuple[str, ...] | None = None, collision=None) -> CheckResult:
    """Check a table.

    Args:
        table: the trajectory.
        torso: the robot model (its torque limits unless ``tau_limits_nm`` is given).
        payload_kg: override the file's payload column for every row [kg].
        tau_limits_nm: ((tau2_lo, tau2_hi), (tau3_lo, tau3_hi)) [N m], overriding the torso's.
        task_payload_kg: the payload the task was planned for (e.g. from the JSON sidecar); the
            file must then hold exactly the phases approach, grasp, lift in this order, the payload
            column must be 0 in ``approach`` and this value in ``grasp``/``lift``, and the torques
            are recomputed with these payloads.
        min_rate_hz: the largest allowed time step is 1 / min_rate_hz (coarser files cannot be verified).
        accel_limit_rad_s2: optional symmetric joint acceleration limit (q1..q3) [rad/s^2].
        sidecar: the file's sidecar: the file must then have its number of rows and duration, and
            the sidecar must record a successful run.
        payload_tolerance_kg, force_margin_n, headroom_nm: robustness (``torso_planner.retime.robust``): the
            torques must stay inside the limits shrunk by ``headroom_nm + |J_i| force_margin_n`` for
            every payload within +- ``payload_tolerance_kg`` of each row's (non-zero) payload.
        torque_rate_limit_nm_s: optional bound on |d tau2/dt|, |d tau3/dt| [N m/s] of the recomputed
            torques between neighbouring samples; a step where the payload changes (the grasp's load
            switch) is not a motor's torque rate and is exempt.
        phases: the task's phase names in order (with ``task_payload_kg``; default: approach, grasp,
            lift). ``approach`` and ``return`` carry no payload, every other phase the task's.
        collision: optional (contexts, required_m, anchors) of a task in a scene
            (``torso_planner.verify.scene_verify``): every sample must keep the clearance to the scene.
    """
    t0 = time.perf_counter()
    if tau_limits_nm is not None:
        torso = torso.with_tau_limits(tau_limits_nm)
    limits = torso.tau_limits_nm
    if payload_kg is not None:
        payload = np.full(len(table), float(payload_kg))
    elif task_payload_kg is not None:
        expect = _expected_payload(table, float(task_payload_kg))
        payload = np.where(np.isin(table.phase, phases or LIFT_PHASES), expect, table.payload_kg)
    else:
        payload = table.payload_kg
    tau_re = np.empty((len(table), 2))
    reports = []
    amax = None if accel_limit_rad_s2 is None else (accel_limit_rad_s2,) * 3
    for m in np.unique(payload):
        dyn = models.dynamics(torso, float(m))
        rob = Robustness.of(float(m), payload_tolerance_kg if m > 0 else 0.0,
                            Margins(force_margin_n=force_margin_n, tau_margin_nm=headroom_nm))
        ends = (dyn,) + tuple(models.dynamics(torso, e) for e in rob.payload_ends_kg if e != m)
        rows = np.flatnonzero(payload == m)
        for c in range(0, rows.size, CHUNK_ROWS):
            sel = rows[c:c + CHUNK_ROWS]
            q3 = table.q[sel, :3]
            tau3 = dyn.inverse_dynamics(q3, table.dq[sel, :3], table.ddq[sel, :3])
            shift = None if rob.shift_fn(torso) is None else rob.shift_nm(torso, q3[:, 1:3])
            reports.append(verify(table.t_s[sel], q3, table.dq[sel, :3], table.ddq[sel, :3], torso, ends, limits,
                                  coupling_q4=table.q[sel, 3], tau_nm=tau3, accel_limits_rad_s2=amax,
                                  tau_shift_nm=shift))
            tau_re[sel] = tau3[:, 1:]
    extra: list[Violation] = []
    t = table.t_s
    for i, name in enumerate(("tau2", "tau3")):
        lo, hi = limits[i]
        col = table.tau[:, i]
        for k in np.flatnonzero((col < lo - 0.01) | (col > hi + 0.01))[:5]:
            side, lim = ("below", lo) if col[k] < lo else ("above", hi)
            extra.append(Violation(float(t[k]), f"{name} column", float(abs(col[k] - lim)),
                                   f"t = {t[k]:.3f} s: file's {name}_nm = {col[k]:.2f} N m {side} the limit {lim:g} N m", family="torque_columns"))
        diff = np.abs(col - tau_re[:, i])
        for k in np.flatnonzero(~(diff <= TAU_COLUMN_TOL_NM))[:5]:
            extra.append(Violation(float(t[k]), f"{name} column", float(diff[k]),
                                   f"t = {t[k]:.3f} s: file's {name}_nm = {col[k]:.2f} N m but the dynamics give "
                                   f"{tau_re[k, i]:.2f} N m (difference {diff[k]:.2f} N m)", family="torque_columns"))
    if torque_rate_limit_nm_s is not None:
        extra += _torque_rate(table, tau_re, payload, float(torque_rate_limit_nm_s))
    extra += _consistency(table)
    extra += _file_level(table, torso, task_payload_kg, min_rate_hz, phases or LIFT_PHASES)
    if task_payload_kg is not None:
        extra += _phase_sequence(table, phases or LIFT_PHASES)
    if collision is not None:
        extra += _collision(table, *collision)
    if sidecar is not None:
        extra += _sidecar_match(table, sidecar)
    merged = list(v for r in reports for v in r.violations) + extra
    merged.sort(key=lambda v: v.time_s)
    report = _merge_reports(reports)
    checks = {f: 0 for f in FAMILIES + ((COLLISION_FAMILY,) if collision is not None else ())}
    for v in merged:
        checks[v.family] += 1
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
    by: dict = {}
    for r in reports:
        for name, (count, worst) in r.by_constraint.items():
            c0, w0 = by.get(name, (0, 0.0))
            by[name] = (c0 + count, max(w0, worst))
    return replace(first, ok=all(r.ok for r in reports), n_samples=sum(r.n_samples for r in reports), by_constraint=by,
                   violations=tuple(sorted((v for r in reports for v in r.violations), key=lambda v: v.time_s)),
                   total_violations=sum(r.total_violations for r in reports),
                   tau_ratios=tuple(max(r.tau_ratios[i] for r in reports) for i in range(2)),
                   max_tau_ratio=max(r.max_tau_ratio for r in reports),
                   max_speed_ratio=max(r.max_speed_ratio for r in reports),
                   elapsed_s=sum(r.elapsed_s for r in reports))


def _rounding_bounds(table: TrajectoryTable):
    """Per-cell bounds on how far t, q, dq, ddq may be from the values they were written from.

    The file's own rounding (``TrajectoryTable.rounding``: half a unit of each cell's last digit)
    plus float64 representation (4 ulp); an in-memory table has only the latter.
    """
    eps = 4.0 * np.finfo(float).eps
    r = table.rounding
    out = []
    for name in ("t_s", "q", "dq", "ddq"):
        v = getattr(table, name)
        b = eps * np.abs(v)
        if r is not None:
            b = b + getattr(r, name)
        out.append(b)
    return out


def _consistency(table: TrajectoryTable) -> list[Violation]:
    """q, dq, ddq must fit together: trapezoidal integration between neighbouring samples.

    Tolerance model, per step k -> k+1 of length h and joint j (all terms are bounds):

    * trajectory model: the trapezoidal rule is exact for constant or linear acceleration, so
      only acceleration *jumps* inside a step (TOPP-RA's piecewise-constant path acceleration)
      make an error: at most 0.5 h^2 J for q and h J for dq, J the largest ddq jump of the step and
      its two neighbours, doubled for steps that hold several jumps; plus floors of 1e-5 rad,
      1e-5 rad/s for smooth curvature;
    * the file's rounding (``_rounding_bounds``: e_t, e_q, e_dq, e_ddq per cell): the step error
      of q can move by e_q[k] + e_q[k+1] + (e_t[k] + e_t[k+1]) |dq[k] + dq[k+1]| / 2
      + h (e_dq[k] + e_dq[k+1]) / 2, and likewise one derivative down for dq.

    It does not grow with |ddq| itself (only with the file's own time rounding times |ddq|), so
    scaling the ddq columns down, which would hide torque, is caught: at 1 kHz with times written
    to 1 ns, a 1 % scaling is far above the tolerance.
    """
    out: dict = {"q vs dq": [], "dq vs ddq": []}
    n = len(table)
    for a in range(0, n - 1, CHUNK_ROWS):           # chunks of steps a..b-1 with one row of context each side
        b = min(a + CHUNK_ROWS, n - 1)
        lo, hi = max(a - 1, 0), min(b + 2, n)
        sub = table.take(slice(lo, hi))
        for what, err, tol in _step_errors(sub):
            err, tol = err[a - lo:b - lo], tol[a - lo:b - lo]
            for k, j in np.argwhere(~(err <= tol))[:5 - len(out[what])]:
                t = float(table.t_s[a + k + 1])
                out[what].append(Violation(t, f"consistency {what} q{j + 1}", float(err[k, j]),
                                           f"t = {t:.3f} s: q{j + 1} samples are inconsistent ({what}: "
                                           f"step error {err[k, j]:.2e} above tolerance {tol[k, j]:.2e})", family="kinematic_consistency"))
    return out["q vs dq"] + out["dq vs ddq"]


def _step_errors(table: TrajectoryTable):
    """(what, error (K-1, 4), tolerance (K-1, 4)) of the trapezoidal steps of ``table``."""
    h = np.diff(table.t_s)[:, None]
    q, dq, ddq = table.q, table.dq, table.ddq
    e_t, e_q, e_dq, e_ddq = _rounding_bounds(table)
    e_h = (e_t[1:] + e_t[:-1])[:, None]
    jump = np.abs(np.diff(ddq, axis=0))
    # a step can hold several acceleration jumps: take the largest jump of the step and its two
    # neighbours, and allow twice the single-jump error
    jn = jump.copy()
    jn[1:] = np.maximum(jn[1:], jump[:-1])
    jn[:-1] = np.maximum(jn[:-1], jump[1:])
    err_q = np.abs(np.diff(q, axis=0) - h * 0.5 * (dq[1:] + dq[:-1]))
    err_v = np.abs(np.diff(dq, axis=0) - h * 0.5 * (ddq[1:] + ddq[:-1]))
    tol_q = (1e-5 + 0.5 * h ** 2 * jn + (e_q[1:] + e_q[:-1]) + e_h * 0.5 * np.abs(dq[1:] + dq[:-1])
             + 0.5 * h * (e_dq[1:] + e_dq[:-1]))
    tol_v = (1e-5 + h * jn + (e_dq[1:] + e_dq[:-1]) + e_h * 0.5 * np.abs(ddq[1:] + ddq[:-1])
             + 0.5 * h * (e_ddq[1:] + e_ddq[:-1]))
    # Coarser than DENSE_STEP_S, a step can hide whole TOPP-RA grid intervals (short bursts of
    # acceleration that no sample sees), so there the tolerance also admits accelerations of twice
    # the size seen within three steps. Such a file cannot prove its ddq columns (see ``CheckResult.notes``).
    coarse = h > DENSE_STEP_S
    if coarse.any():
        from scipy.ndimage import maximum_filter1d
        a = np.abs(ddq)
        an = np.maximum(a[1:], a[:-1])
        an = maximum_filter1d(an, size=7, axis=0, mode="nearest")    # the largest |ddq| within 3 steps
        tol_q = np.where(coarse, tol_q + h ** 2 * an, tol_q)
        tol_v = np.where(coarse, tol_v + 3e-3 + 2.0 * h * an, tol_v)
    return (("q vs dq", err_q, tol_q), ("dq vs ddq", err_v, tol_v))


COLLISION_FAMILY = "collision"
"""The check family of the scene clearance (tasks in a scene)."""


def _expected_payload(table: TrajectoryTable, task_payload_kg: float) -> np.ndarray:
    return np.where(np.isin(table.phase, UNLOADED_PHASES), 0.0, task_payload_kg)


def _collision(table: TrajectoryTable, contexts, required_m: float, anchors) -> list[Violation]:
    """Clearance of every sample to the scene (``torso_planner.verify.scene_verify.verify_collisions``)."""
    known = np.isin(table.phase, list(contexts))
    if not known.any():
        return []
    sel = np.flatnonzero(known)
    r = verify_collisions(table.t_s[sel], table.phase[sel], table.q[sel], contexts, required_m, anchors=anchors)
    out = []
    if not r.clearance_ok:
        out.append(Violation(r.time_s, f"clearance {r.part}", float(r.required_m - r.min_clearance_m), r.message,
                             family=COLLISION_FAMILY))
    if r.anchor is not None:
        out.append(Violation(r.anchor[0], "payload placement", r.anchor[1], r.anchor[2], family=COLLISION_FAMILY))
    return out


def _file_level(table: TrajectoryTable, torso: Torso, task_payload_kg, min_rate_hz: float,
                phases=LIFT_PHASES) -> list[Violation]:
    """Sampling density, rest at both ends, TCP columns vs FK, payload per phase."""
    out = []
    t = table.t_s
    dt = np.diff(t)
    k = int(np.argmax(dt))
    if dt[k] > 1.0 / min_rate_hz + 1e-9:
        out.append(Violation(float(t[k + 1]), "sampling", float(dt[k]),
                             f"t = {t[k]:.3f}..{t[k + 1]:.3f} s: a step of {dt[k] * 1000:.1f} ms "
                             f"({1.0 / dt[k]:.1f} Hz); at least {min_rate_hz:g} Hz is needed to verify between samples", family="kinematic_consistency"))
    for k, where in ((0, "start"), (len(table) - 1, "end")):
        v = float(np.abs(table.dq[k, :3]).max())
        if v > REST_TOL_RAD_S:
            out.append(Violation(float(t[k]), f"rest at the {where}", v,
                                 f"t = {t[k]:.3f} s: the trajectory does not {where} at rest (|dq| = {v:.3g} rad/s)", family="speed_limits"))
    err = np.hypot(*(torso.fk(table.q[:, 1:3]) - table.tcp).T)
    for k in np.flatnonzero(err > TCP_TOL_M)[:5]:
        out.append(Violation(float(t[k]), "tcp columns", float(err[k]),
                             f"t = {t[k]:.3f} s: x_m, z_m are {err[k] * 1000:.3g} mm from FK(q2, q3)", family="kinematic_consistency"))
    if task_payload_kg is not None:
        expect = _expected_payload(table, float(task_payload_kg))
        known = np.isin(table.phase, phases)
        bad = np.flatnonzero(known & (np.abs(table.payload_kg - expect) > 1e-9))
        for k in bad[:5]:
            out.append(Violation(float(t[k]), "payload column", float(abs(table.payload_kg[k] - expect[k])),
                                 f"t = {t[k]:.3f} s: payload_kg = {table.payload_kg[k]:g} in phase {table.phase[k]}, "
                                 f"the task carries {expect[k]:g} kg there", family="payload"))
    return out


TORQUE_RATE_TOL = 1e-3
"""Relative tolerance of the torque-rate check (finite differences of rounded columns)."""


def _torque_rate(table: TrajectoryTable, tau: np.ndarray, payload: np.ndarray, limit: float) -> list[Violation]:
    """|d tau / dt| between neighbouring samples of constant payload must stay below ``limit`` [N m/s]."""
    t = table.t_s
    rate = np.abs(np.diff(tau, axis=0)) / np.diff(t)[:, None]
    same = (payload[1:] == payload[:-1])[:, None]
    bad = np.argwhere(same & ~(rate <= limit * (1.0 + TORQUE_RATE_TOL) + 1e-6))
    out = []
    for k, j in bad[:5]:
        out.append(Violation(float(t[k + 1]), f"tau{j + 2} rate", float(rate[k, j] - limit),
                             f"t = {t[k + 1]:.3f} s: tau{j + 2} changes at {rate[k, j]:.0f} N m/s, above the "
                             f"torque-rate limit {limit:g} N m/s", family="torque_rate"))
    return out


def _phase_sequence(table: TrajectoryTable, phases=LIFT_PHASES) -> list[Violation]:
    """The phases must be the task's (approach, grasp, lift for a lift from the floor): each once,
    contiguous, in this order."""
    phases = tuple(phases)
    t = table.t_s
    starts = np.flatnonzero(np.r_[True, table.phase[1:] != table.phase[:-1]])
    runs = [str(table.phase[k]) for k in starts]
    out = []
    for k, name in zip(starts, runs):
        if name not in phases:
            out.append(Violation(float(t[k]), "phase name", 1.0,
                                 f"t = {t[k]:.3f} s: phase {name[:40]!r} is not one of the task's phases "
                                 f"{', '.join(phases)}", family="task_match"))
    if tuple(runs) != phases and not out:
        missing = [p for p in phases if p not in runs]
        what = (f"missing {', '.join(missing)}" if missing else "out of order or repeated")
        out.append(Violation(float(t[0]), "phase sequence", 1.0,
                             f"the file's phases are {' -> '.join(runs[:8])}{' ...' if len(runs) > 8 else ''}; "
                             f"the task's are {' -> '.join(phases)} ({what})", family="task_match"))
    return out


def _sidecar_match(table: TrajectoryTable, side: Sidecar) -> list[Violation]:
    """The sidecar must record a successful run that wrote exactly this many rows over this duration."""
    out = []
    t_end = float(table.t_s[-1])
    if side.status != "ok":
        out.append(Violation(0.0, "sidecar status", 1.0,
                             f"the sidecar {side.path.name} records a run with status {side.status[:40]!r}, "
                             f"not a verified trajectory (a file left from another run?)", family="task_match"))
    if side.rows is None:
        out.append(Violation(0.0, "sidecar rows", 1.0, f"the sidecar {side.path.name} records no trajectory rows", family="task_match"))
    elif side.rows != len(table):
        out.append(Violation(t_end, "sidecar rows", float(abs(side.rows - len(table))),
                             f"the file has {len(table)} rows, its sidecar {side.path.name} says {side.rows} "
                             f"(cut, padded or from another run)", family="task_match"))
    if side.duration_s is not None and abs(side.duration_s - table.duration_s) > DURATION_TOL_S:
        out.append(Violation(t_end, "sidecar duration", abs(side.duration_s - table.duration_s),
                             f"the file lasts {table.duration_s:.4f} s, its sidecar says {side.duration_s:.4f} s", family="task_match"))
    return out


def check_file(path, torso: str | Torso | None = None, *, use_sidecar: bool = True, payload_kg: float | None = None,
               tau_limit_nm: float | None = None, accel_limit_rad_s2: float | None = None,
               min_rate_hz: float = MIN_RATE_HZ, robust: bool | None = None, payload_tolerance_kg: float | None = None,
               force_margin_n: float | None = None, headroom_nm: float | None = None,
               torque_rate_limit_nm_s: float | None = None, scene=None) -> CheckResult:
    """Read (TrajectoryFileError on malformed input) and check a trajectory CSV.

    A task planned in a scene (its sidecar records one) is also checked for collision clearance at
    every sample, against ``scene`` (a name, file or ``Scene``) or the task's scene.

    The robot, limits and payloads come from the arguments (None: not given), then from the
    ``.json`` sidecar next to the file (with ``use_sidecar``), then from the default preset; see
    ``torso_planner.verify.check_basis`` for the precedence. The result's ``basis`` says what was applied.
    """
    table = TrajectoryTable.read_csv(path)
    side = read_sidecar(path) if use_sidecar else None
    basis = resolve_basis(side, torso=torso, tau_limit_nm=tau_limit_nm, payload_kg=payload_kg,
                          accel_limit_rad_s2=accel_limit_rad_s2, robust=robust, payload_tolerance_kg=payload_tolerance_kg,
                          force_margin_n=force_margin_n, headroom_nm=headroom_nm,
                          torque_rate_limit_nm_s=torque_rate_limit_nm_s, scene=scene)
    res = check_table(table, basis.torso, payload_kg=basis.payload_override_kg, task_payload_kg=basis.task_payload_kg,
                      min_rate_hz=min_rate_hz, accel_limit_rad_s2=basis.accel_limit_rad_s2, sidecar=side,
                      torque_rate_limit_nm_s=basis.torque_rate_limit_nm_s, phases=basis.phases,
                      collision=_collision_args(basis, side), **(basis.robust_kwargs or {}))
    return replace(res, basis=basis, notes=basis.notes + res.notes)


def _collision_args(basis: CheckBasis, side: Sidecar | None):
    """(contexts, required clearance, anchors) of a task in a scene, or None."""
    if basis.scene is None:
        return None

    sc = basis.scene
    reach = basis.torso.reach
    if side is not None and side.reach is not None:
        reach = side.reach
    model = RobotCollisionModel.default(basis.torso, reach).holding_object(sc.object)
    try:
        contexts = phase_contexts(sc, model, basis.phases, basis.holds or {}, basis.place)
    except TorsoError as exc:
        raise TrajectoryFileError(side.path, f"holds / scene: {exc}") from None
    anchors = {"grasp": tuple(sc.object.centre_m)}
    if basis.place is not None:
        anchors["release"] = tuple(sc.place(basis.place).centre_m)
    return contexts, DEFAULT_MARGIN_M, anchors


def write_junit(result: CheckResult, path, name: str) -> Path:
    """A JUnit XML report: one test case per check family, failures carrying the first violations."""
    path = Path(path)
    cases = []
    for family, count in result.checks.items():
        if count:
            msgs = [v.message for v in result.violations if v.family == family][:10]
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
