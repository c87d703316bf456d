"""The file-level checks of ``torso check`` beyond the dense verification of the samples.

Each returns the ``Violation`` list of one aspect of a trajectory table: its tau columns against
the limits and the recomputed torques, the torque rate, sampling density, rest at both ends, TCP
columns, payload per phase, the phase sequence, the sidecar's record and the scene clearance.
"""
from __future__ import annotations

import numpy as np

from torso_planner.model.torso import Torso
from torso_planner.verify.report import Violation
from torso_planner.verify.scene_verify import verify_collisions
from torso_planner.verify.phase_loads import row_expectation
from torso_planner.verify.sidecar import LIFT_PHASES, Sidecar
from torso_planner.verify.table import TrajectoryTable

TAU_COLUMN_TOL_NM = 0.05
"""Allowed difference between a file's tau column and the recomputed torque [N m] (CSV rounding)."""
REST_TOL_RAD_S = 1e-3
"""Joint speed allowed at the first and last sample (a trajectory starts and ends at rest) [rad/s]."""
DURATION_TOL_S = 1e-3
"""Allowed difference between the file's duration and its sidecar's (which rounds to 0.1 ms) [s]."""
TCP_TOL_M = 1e-6
"""Allowed difference between the x_m, z_m columns and FK(q2, q3) [m]."""
COLLISION_FAMILY = "collision"
"""The check family of the scene clearance (tasks in a scene)."""
TORQUE_RATE_TOL = 1e-3
"""Relative tolerance of the torque-rate check (finite differences of rounded columns)."""
PAYLOAD_TOL_KG = 1e-9
"""Allowed rounding of the payload column [kg]."""


def torque_column_violations(table: TrajectoryTable, limits, tau_re: np.ndarray) -> list[Violation]:
    """The file's tau columns must be inside ``limits`` and agree with the recomputed torques ``tau_re`` (K, 2)."""
    out: list[Violation] = []
    t = table.t_s
    for i, name in enumerate(("tau2", "tau3")):
        lo, hi = limits[i]
        col = table.tau[:, i]
        for k in np.flatnonzero((col < lo - 0.01) | (col > hi + 0.01))[:5]:
            side, lim = ("below", lo) if col[k] < lo else ("above", hi)
            out.append(Violation(float(t[k]), f"{name} column", float(abs(col[k] - lim)),
                                 f"t = {t[k]:.3f} s: file's {name}_nm = {col[k]:.2f} N m {side} the limit {lim:g} N m", family="torque_columns"))
        diff = np.abs(col - tau_re[:, i])
        for k in np.flatnonzero(~(diff <= TAU_COLUMN_TOL_NM))[:5]:
            out.append(Violation(float(t[k]), f"{name} column", float(diff[k]),
                                 f"t = {t[k]:.3f} s: file's {name}_nm = {col[k]:.2f} N m but the dynamics give "
                                 f"{tau_re[k, i]:.2f} N m (difference {diff[k]:.2f} N m)", family="torque_columns"))
    return out


def collision_violations(table: TrajectoryTable, contexts, required_m: float, anchors) -> list[Violation]:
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


def file_level_violations(table: TrajectoryTable, torso: Torso, phase_loads, min_rate_hz: float) -> list[Violation]:
    """Sampling density, rest at both ends, TCP columns vs FK, payload per phase (``phase_loads``:
    the task's ``PhaseLoad`` s, or None when no task is known)."""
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
    if phase_loads is not None:
        out += payload_violations(table, phase_loads)
    return out


def payload_violations(table: TrajectoryTable, phase_loads) -> list[Violation]:
    """The payload column against the task's ``PhaseLoad`` s: the phase's payload in a motion, and in
    a load transfer a monotone ramp between the payloads before and after it."""
    t, p = table.t_s, table.payload_kg
    known, lo, hi, sign, _ = row_expectation(table.phase, phase_loads)
    off = np.maximum(p - hi, lo - p)
    ramp = lo != hi
    out = [Violation(float(t[k]), "payload column", float(off[k]),
                     f"t = {t[k]:.3f} s: payload_kg = {p[k]:g} in phase {table.phase[k]}, the task carries "
                     + (f"{lo[k]:g} to {hi[k]:g} kg there (the load transfer)" if ramp[k] else f"{lo[k]:g} kg there"),
                     family="payload")
           for k in np.flatnonzero(known & (off > PAYLOAD_TOL_KG))[:5]]
    same = ramp[1:] & (table.phase[1:] == table.phase[:-1])
    back = np.flatnonzero(same & (sign[1:] * np.diff(p) < -PAYLOAD_TOL_KG))
    for k in back[:5]:
        out.append(Violation(float(t[k + 1]), "payload column", float(abs(p[k + 1] - p[k])),
                             f"t = {t[k + 1]:.3f} s: payload_kg goes from {p[k]:g} to {p[k + 1]:g} kg in the "
                             f"{table.phase[k + 1]}: the load transfer must be monotone", family="payload"))
    return out


def torque_rate_violations(table: TrajectoryTable, tau: np.ndarray, payload: np.ndarray,
                           limit: float) -> list[Violation]:
    """|d tau / dt| between every two neighbouring samples must stay below ``limit`` [N m/s], where the
    payload changes too (a load transfer is the motors' torque rate as any other: a load step in one
    sample is a torque step). Between samples the torques follow the samples' interpolation: at rest
    with a load ramp they are linear in the payload, so the finite difference is the rate there; in
    motion ``verify_between_samples`` bounds them."""
    t = table.t_s
    rate = np.abs(np.diff(tau, axis=0)) / np.diff(t)[:, None]
    bad = np.argwhere(~(rate <= limit * (1.0 + TORQUE_RATE_TOL) + 1e-6))
    out = []
    for k, j in bad[:5]:
        out.append(Violation(float(t[k + 1]), f"tau{j + 2} rate", float(rate[k, j] - limit),
                             f"t = {t[k + 1]:.3f} s: tau{j + 2} changes at {rate[k, j]:.0f} N m/s, above the "
                             f"torque-rate limit {limit:g} N m/s", family="torque_rate"))
    return out


def phase_sequence_violations(table: TrajectoryTable, phases=LIFT_PHASES) -> list[Violation]:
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


def sidecar_violations(table: TrajectoryTable, side: Sidecar) -> list[Violation]:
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
