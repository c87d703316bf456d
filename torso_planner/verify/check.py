"""Re-verify a trajectory file independently of how it was made (``torso check``).

The torques are recomputed from q, dq, ddq and the payload column with the Pinocchio model and
checked against the limits; the file's own tau columns must be inside the limits and agree with
the recomputation; joint limits (Table I), the coupling q4 = -(q2 + q3), speed limits, and the
consistency of q, dq, ddq (trapezoidal integration between samples) are checked too. The
file-level checks are in ``torso_planner.verify.file_checks``, the q/dq/ddq consistency in
``torso_planner.verify.consistency``, the JUnit report in ``torso_planner.verify.junit``.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, replace

import numpy as np

from torso_planner.errors import TorsoError, TrajectoryFileError
from torso_planner.model.margins import Margins
from torso_planner.model.torso import Torso
from torso_planner.workspace import cache as models
from torso_planner.world.robot_model import RobotCollisionModel
from torso_planner.world.clearance import DEFAULT_MARGIN_M
from torso_planner.retime.robust import Robustness
from torso_planner.verify.check_basis import CheckBasis, resolve_basis
from torso_planner.verify.consistency import CHUNK_ROWS, DENSE_STEP_S, consistency_violations
from torso_planner.verify.file_checks import (COLLISION_FAMILY, collision_violations, file_level_violations,
                                              phase_sequence_violations, sidecar_violations,
                                              torque_column_violations, torque_rate_violations)
from torso_planner.verify.phase_context import move_contexts, phase_contexts
from torso_planner.verify.phase_loads import lift_phase_loads, row_expectation
from torso_planner.verify.report import FAMILIES, VerifyReport, Violation
from torso_planner.verify.sidecar import LIFT_PHASES, Sidecar, read_sidecar
from torso_planner.verify.table import TrajectoryTable
from torso_planner.verify.verify import verify

MIN_RATE_HZ = 100.0
"""A file sampled more coarsely than this somewhere cannot be verified between its samples."""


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
                phases: tuple[str, ...] | None = None, collision=None, phase_loads=None) -> CheckResult:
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
            torques between every two neighbouring samples, the load transfers at the dwells included.
        phases: the task's phase names in order (with ``task_payload_kg``; default: approach, grasp,
            lift). ``approach`` and ``return`` carry no payload, every other phase the task's.
        phase_loads: the payload of every phase of a general task (``torso_planner.verify.phase_loads.PhaseLoad``
            s, in order; instead of ``task_payload_kg`` and ``phases``): the file must hold these phases
            in this order, each row the payload of its phase (a ramp in a load transfer), and the torques
            are recomputed with the payloads and held for each phase's payload tolerance.
        collision: optional (contexts, required_m, anchors) of a task in a scene
            (``torso_planner.verify.scene_verify``): every sample must keep the clearance to the scene.
    """
    t0 = time.perf_counter()
    if tau_limits_nm is not None:
        torso = torso.with_tau_limits(tau_limits_nm)
    if phase_loads is None and task_payload_kg is not None:
        phase_loads = lift_phase_loads(phases or LIFT_PHASES, float(task_payload_kg), payload_tolerance_kg)
    payload, tol = _row_payloads(table, payload_kg, phase_loads, payload_tolerance_kg)
    reports, tau_re = _verify_rows(table, torso, payload, accel_limit_rad_s2, (tol, force_margin_n, headroom_nm))
    extra: list[Violation] = torque_column_violations(table, torso.tau_limits_nm, tau_re)
    if torque_rate_limit_nm_s is not None:
        extra += torque_rate_violations(table, tau_re, payload, float(torque_rate_limit_nm_s))
    extra += consistency_violations(table)
    extra += file_level_violations(table, torso, phase_loads, min_rate_hz)
    if phase_loads is not None:
        extra += phase_sequence_violations(table, tuple(p.name for p in phase_loads))
    if collision is not None:
        extra += collision_violations(table, *collision)
    if sidecar is not None:
        extra += sidecar_violations(table, sidecar)
    merged = list(v for r in reports for v in r.violations) + extra
    merged.sort(key=lambda v: v.time_s)
    report = _merge_reports(reports)
    checks = {f: 0 for f in FAMILIES + ((COLLISION_FAMILY,) if collision is not None else ())}
    for v in merged:
        checks[v.family] += 1
    return CheckResult(ok=not merged, report=report, violations=tuple(merged), checks=checks,
                       n_samples=len(table), elapsed_s=time.perf_counter() - t0, notes=_notes(table))


def _row_payloads(table: TrajectoryTable, payload_kg, phase_loads, tolerance_kg: float):
    """((K,) payload [kg] the torques of each row are recomputed with, (K,) payload tolerance [kg] of
    each row) from ``check_table``'s arguments: the override, else the task's phase loads (a load
    transfer's rows as the file has them, clipped to its ramp, which is checked on its own), else the
    file's column."""
    k = len(table)
    if payload_kg is not None:
        return np.full(k, float(payload_kg)), np.full(k, float(tolerance_kg))
    if phase_loads is None:
        return table.payload_kg, np.full(k, float(tolerance_kg))
    known, lo, hi, _, tol = row_expectation(table.phase, phase_loads)
    expect = np.where(lo == hi, lo, np.clip(table.payload_kg, lo, hi))
    return np.where(known, expect, table.payload_kg), np.where(known, tol, float(tolerance_kg))


def _verify_rows(table: TrajectoryTable, torso: Torso, payload: np.ndarray, accel_limit_rad_s2, robust):
    """(reports, recomputed tau2, tau3 (K, 2) [N m]): ``verify`` of the rows of each payload, in blocks.

    ``robust``: ((K,) payload tolerance of each row [kg], force_margin_n, headroom_nm)."""
    tol_rows, force_margin_n, headroom_nm = robust
    limits = torso.tau_limits_nm
    tau_re = np.empty((len(table), 2))
    reports = []
    amax = None if accel_limit_rad_s2 is None else (accel_limit_rad_s2,) * 3
    margins = Margins(force_margin_n=force_margin_n, tau_margin_nm=headroom_nm)
    values, counts = np.unique(payload, return_counts=True)
    few = values[counts >= MIN_ROWS_PER_MODEL] if values.size > MAX_PAYLOAD_MODELS else values
    blend = _PayloadBlend.of(torso, float(values.max())) if few.size < values.size else None
    tol_all = np.where(payload > 0, tol_rows, 0.0)
    for m, tv in [*_blocks(payload, tol_all, few), (None, None)] if blend is not None else _blocks(payload, tol_all, few):
        rows = np.flatnonzero(~np.isin(payload, few) if m is None else (payload == m) & (tol_all == tv))
        for c in range(0, rows.size, CHUNK_ROWS):
            sel = rows[c:c + CHUNK_ROWS]
            p = payload[sel] if m is None else np.full(sel.size, float(m))
            tol = tol_all[sel]
            rob = Robustness.of(float(p[0]), float(tol[0]), margins)
            if m is None:       # rows of many payloads (a load transfer): the exact affine blend of two models
                ends = (blend.at(p), blend.at(np.maximum(p - tol, 0.0)), blend.at(p + tol))
            else:
                dyn = models.dynamics(torso, float(m))
                ends = (dyn,) + tuple(models.dynamics(torso, e) for e in rob.payload_ends_kg if e != m)
            q3 = table.q[sel, :3]
            tau3 = ends[0].inverse_dynamics(q3, table.dq[sel, :3], table.ddq[sel, :3])
            shift = None if rob.shift_fn(torso) is None else rob.shift_nm(torso, q3[:, 1:3])
            reports.append(verify(table.t_s[sel], q3, table.dq[sel, :3], table.ddq[sel, :3], torso, ends, limits,
                                  coupling_q4=table.q[sel, 3], tau_nm=tau3, accel_limits_rad_s2=amax,
                                  tau_shift_nm=shift))
            tau_re[sel] = tau3[:, 1:]
    return reports, tau_re


def _blocks(payload: np.ndarray, tol: np.ndarray, few: np.ndarray) -> list[tuple[float, float]]:
    """The (payload, tolerance) pairs [kg] of the rows whose payload is one of ``few``, sorted."""
    return [(float(m), float(tv)) for m in np.sort(few) for tv in np.unique(tol[payload == m])]


MAX_PAYLOAD_MODELS = 8
"""Payload values of a file checked with a Pinocchio model each; beyond, the values carried by fewer
than ``MIN_ROWS_PER_MODEL`` rows (a load transfer's ramp) are checked by ``_PayloadBlend``."""
MIN_ROWS_PER_MODEL = 50


class _PayloadBlend:
    """Motor torques for a payload per row from two Pinocchio models: RNEA is linear in the inertial
    parameters and the payload adds a point mass to the chest, so tau(m) = tau(0) + (m / M) (tau(M) -
    tau(0)) exactly (M > 0); tested against one model per mass."""

    def __init__(self, dyn0, dyn_m, mass_kg: float, per_row=None):
        self.dyn0, self.dyn_m, self.mass_kg, self.per_row = dyn0, dyn_m, mass_kg, per_row

    @classmethod
    def of(cls, torso: Torso, mass_kg: float) -> "_PayloadBlend":
        return cls(models.dynamics(torso, 0.0), models.dynamics(torso, mass_kg), mass_kg)

    def at(self, payload_kg: np.ndarray) -> "_PayloadBlend":
        """The model of the payloads (K,) [kg] of the rows it will be asked for."""
        return _PayloadBlend(self.dyn0, self.dyn_m, self.mass_kg, np.asarray(payload_kg, dtype=float))

    def inverse_dynamics(self, q, qd, qdd) -> np.ndarray:
        t0 = self.dyn0.inverse_dynamics(q, qd, qdd)
        t1 = self.dyn_m.inverse_dynamics(q, qd, qdd)
        return t0 + (self.per_row / self.mass_kg)[:, None] * (t1 - t0)


def _notes(table: TrajectoryTable) -> tuple[str, ...]:
    """What could not be verified tightly (a file sampled coarser than ``DENSE_STEP_S``)."""
    notes = []
    dt_max = float(np.diff(table.t_s).max())
    if dt_max > DENSE_STEP_S:
        notes.append(f"sampled at {1.0 / dt_max:.0f} Hz in places: the ddq columns are checked only loosely and "
                     f"nothing between samples is seen; export at >= {1.0 / DENSE_STEP_S:.0f} Hz for a dense check")
    return tuple(notes)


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
                      collision=_collision_args(basis, side), phase_loads=basis.phase_loads,
                      **(basis.robust_kwargs or {}))
    return replace(res, basis=basis, notes=basis.notes + res.notes)


def _collision_args(basis: CheckBasis, side: Sidecar | None):
    """(contexts, required clearance, anchors) of a task in a scene, or None."""
    if basis.scene is None:
        return None

    sc = basis.scene
    reach = basis.torso.reach
    if side is not None and side.reach is not None:
        reach = side.reach
    model = RobotCollisionModel.default(basis.torso, reach)
    if side is not None and side.moves:
        return move_contexts(sc, model, basis.phase_loads), DEFAULT_MARGIN_M, {}
    model = model.holding_object(sc.object)
    try:
        contexts = phase_contexts(sc, model, basis.phases, basis.holds or {}, basis.place)
    except TorsoError as exc:
        raise TrajectoryFileError(side.path, f"holds / scene: {exc}") from None
    anchors = {"grasp": tuple(sc.object.centre_m)}
    if basis.place is not None:
        anchors["release"] = tuple(sc.place(basis.place).centre_m)
    return contexts, DEFAULT_MARGIN_M, anchors

