"""The record of one sweep run: its fields, its statuses, and how it is made from a lift result.

A record is a flat dict with exactly the keys ``FIELDS``: the run's parameters (``PARAM_FIELDS``),
its deterministic outcome (``METRIC_FIELDS``: equal for equal tasks on any machine, up to float
printing), the outcome of executing the planned lift in MuJoCo (``EXEC_FIELDS``, a sweep with
``execute = true``: ``torso_planner.sweep.execute``; missing otherwise, and in records written before
these fields existed, which read back with them missing) and its timings (``TIMING_FIELDS``:
differ between repeats). Missing numbers are NaN.
``status`` is a ``torso_planner.status.Status`` value, or one of ``RUN_STATUSES`` for a run that never
produced a result (the worker died, ``solve_lift`` raised, the per-run timeout killed it).
These records are the rows of ``runs.jsonl`` / ``runs.csv`` and the runs of the OMPL logs.
"""
from __future__ import annotations

import json
import math
import os
import socket

import numpy as np

from torso_planner.errors import InvalidInputError
from torso_planner.sweep.scenes import FAMILY_PARAMETERS, scene_fields
from torso_planner.workspace import cache as models
from torso_planner.workspace.paths import min_clearance_along
from torso_planner.status import Status

STATUS_CRASHED = "crashed"          # the worker process died during the run (segfault, killed, OOM)
STATUS_ERROR = "error"              # solve_lift raised (a bug: expected failures are statuses)
STATUS_RUN_TIMEOUT = "run_timeout"  # the run exceeded the sweep's per-run timeout and was killed
RUN_STATUSES = (STATUS_CRASHED, STATUS_ERROR, STATUS_RUN_TIMEOUT)

PARAM_FIELDS = ("run_id", "index", "draw", "repetition", "payload_kg", "object_distance_m", "object_azimuth_deg",
                "planner", "objective", "margins", "tau_limit_nm", "seed", "time_limit_s", "gridpoints")
"""Sweep parameters of a run (the task fields that a sweep varies, and the run's labels). ``objective``
is the OMPL optimization objective of the run's phases (spec key ``objectives``; "" for none, and
missing in records written before the field existed, which ``planner_label`` reads as none)."""

METRIC_FIELDS = ("success", "status", "reason", "failed_phase",
                 "grasp_x_m", "grasp_z_m", "grasp_clearance_m", "path_min_clearance_m", "min_clearance_m",
                 "tcp_path_length_m", "duration_s", "peak_tau2_ratio", "peak_tau3_ratio",
                 "n_validity_checks", "n_direct_phases")
"""Deterministic outcome of a run: equal for equal tasks on any machine (up to float printing)."""

SCENE_FIELDS = (("scene", "scene_name", "scene_family", "scene_seed", "place")
                + tuple(f"scene_{p}" for p in FAMILY_PARAMETERS) + ("scene_params", "scene_sha", "scene_file"))
"""The scene of a run in a sweep with scenes (``torso_planner.sweep.scenes.scene_fields``): the label the
figures group by (family or scene name), the scene's name, family, seed, place target ("" for a
lift), one column per family parameter (``scene_<parameter>``, NaN where the family has none), all
parameters as JSON, the content hash and the scene file inside the output directory. Empty / NaN
for a run without a scene."""

SCENE_METRIC_FIELDS = ("n_motion_phases", "n_straight_invalid")
"""In a scene: the planned motion phases (OMPL phases of the scene plan; the certified vertical edges
are not counted) and how many of them had an invalid straight edge (the planner decided them)."""

EXEC_FIELDS = ("payload_actual_kg", "payload_error", "payload_error_inside", "executed_ok", "exec_status",
               "exec_reason", "exec_max_tcp_error_m", "exec_saturation_s", "exec_peak_command_ratio",
               "exec_table1_excursion_rad")
"""The planned lift executed in MuJoCo (see ``torso_planner.sweep.execute``); deterministic like ``METRIC_FIELDS``."""

TIMING_FIELDS = ("grasp_s", "plan_s", "retime_s", "verify_s", "total_s", "execute_s", "wall_s", "phase_plan_s",
                 "worker")
"""Wall-clock timings [s] (``total_s``: solve_lift's own; ``execute_s``: the MuJoCo execution;
``wall_s``: around both in the worker; ``phase_plan_s``: in a scene, the time of each planned
motion phase, OMPL planning plus the certificate of its joint spline, a JSON object {phase: seconds}) and the worker that ran it; they differ between repeats."""

FIELDS = PARAM_FIELDS + SCENE_FIELDS + METRIC_FIELDS + SCENE_METRIC_FIELDS + EXEC_FIELDS + TIMING_FIELDS
"""Columns of the tidy table, in order."""

LIFT_TIMING_KEYS = ("grasp_s", "plan_s", "retime_s", "verify_s", "total_s")
"""The ``LiftResult.timings`` a record keeps [s]."""
CLEARANCE_SPACING_M = 0.01
"""Sample spacing for the path clearance [m] (the same as ``torso_planner.plan.tcp_plan``'s metric)."""


_WORKER_NAME: dict[int, str] = {}


def worker_name() -> str:
    """``host:pid`` of this process (the ``worker`` field)."""
    pid = os.getpid()
    name = _WORKER_NAME.get(pid)
    if name is None:
        name = _WORKER_NAME[pid] = f"{socket.gethostname()}:{pid}"
    return name


def params_of(run) -> dict:
    """The ``PARAM_FIELDS`` of a ``torso_planner.sweep.engine.Run``."""
    t = run.task
    out = {"run_id": run.run_id, "index": run.index, "draw": run.draw, "repetition": run.repetition}
    out.update((k, t.get(k)) for k in PARAM_FIELDS[4:])      # the task's fields of the same name
    out.update(objective=t.get("objective") or "", margins=t["margins"] if isinstance(t["margins"], str) else "custom")
    return out


def planner_label(record: dict) -> str:
    """What the reports, figures and OMPL logs group a record by: its planner, plus ``/objective`` when
    the run had one ("BITstar/duration"; a feasibility planner or a run without an objective: "RRTConnect")."""
    obj = record.get("objective")
    return record["planner"] + (f"/{obj}" if isinstance(obj, str) and obj else "")


def run_params_of(run) -> dict:
    """``params_of`` plus the run's ``SCENE_FIELDS`` (none for a run without a scene)."""
    return dict(params_of(run), **scene_fields(getattr(run, "scene", None)))


def empty_record(run) -> dict:
    """A record with the run's parameters and every metric missing (NaN / empty)."""
    rec = dict.fromkeys(FIELDS, math.nan)
    rec.update(run_params_of(run))
    rec.update(success=False, status="", reason="", failed_phase="", n_validity_checks=0, n_direct_phases=0,
               worker="")
    if getattr(run, "scene", None):
        rec.update(n_motion_phases=0, n_straight_invalid=0)
    draw = run.execution_draw() if getattr(run, "execution", None) is not None else None
    if draw is not None:            # the draw is known before the run; its outcome is not
        rec.update(payload_actual_kg=draw.payload_actual_kg, payload_error=draw.payload_error,
                   payload_error_inside=draw.inside, executed_ok=False, exec_reason="")
    return rec


def failure_record(run, status: str, reason: str, *, wall_s: float = math.nan, worker: str = "") -> dict:
    """The record of a run that crashed, raised or timed out (``RUN_STATUSES``; its execution, if any, is that status too)."""
    if status not in RUN_STATUSES:
        raise InvalidInputError("status", f"expected one of {', '.join(RUN_STATUSES)}, got {status!r}")
    rec = empty_record(run)
    rec.update(status=status, reason=reason, wall_s=wall_s, worker=worker)
    if getattr(run, "execution", None) is not None:
        rec["exec_status"] = status
    return rec


def record_of(run, result, wall_s: float) -> dict:
    """The record of a finished ``solve_lift`` (``result``, a ``LiftResult``) that took ``wall_s`` [s].

    Clearances [m] are in the workspace each phase was planned in (``LiftTask.phase_load``: the
    upper body for the approach, the top of the payload interval for the lift; in a scene, the
    payload interval's top for the phases that hold the payload, the upper body for the others: the
    cached ``torso_planner.workspace.cache.workspace``), sampled every ``CLEARANCE_SPACING_M`` along the planned TCP path; the
    record's ``min_clearance_m`` is the smaller of the path's and the grasp pose's.
    """
    rec = empty_record(run)
    task, plan = result.task, getattr(result, "scene_plan", None)
    ok = result.status is Status.OK
    rec.update(success=ok, status=str(result.status), reason=result.reason, wall_s=wall_s, worker=worker_name())
    for k in LIFT_TIMING_KEYS:
        rec[k] = float(result.timings.get(k, math.nan))
    if not ok:
        if not result.phases and plan is not None and not plan.ok and plan.phases:
            rec["failed_phase"] = plan.phases[-1].name     # a scene plan ends at its first failed phase
        elif not result.phases:
            rec["failed_phase"] = "grasp_search" if result.grasp is not None else "start"
        else:
            rec["failed_phase"] = result.phases[-1].name
    if result.grasp is not None:
        rec.update(grasp_x_m=float(result.grasp.tcp[0]), grasp_z_m=float(result.grasp.tcp[1]),
                   grasp_clearance_m=float(result.grasp.clearance_m))
    rec["n_validity_checks"] = int(sum(p.n_validity_checks for p in result.phases))
    rec["n_direct_phases"] = int(sum(bool(p.planner_direct) for p in result.phases if p.tcp_path is not None))
    ratios = [p.verify.tau_ratios for p in result.phases if p.verify is not None]
    if result.peak_tau_ratio is not None:
        rec["peak_tau2_ratio"], rec["peak_tau3_ratio"] = (float(v) for v in result.peak_tau_ratio)
    elif ratios:
        rec["peak_tau2_ratio"] = float(max(r[0] for r in ratios))
        rec["peak_tau3_ratio"] = float(max(r[1] for r in ratios))
    # clearance along the planned TCP paths, in the workspace of each phase's load case
    torso, margins = task.torso_model(), task.margins_obj()
    held = {ph.name: ph.held for ph in plan.phases} if plan is not None else {}
    approach_load, lift_load = task.load_cases()
    clr = []
    for p in result.phases:
        if p.tcp_path is None:
            continue
        load = (lift_load if held[p.name] else approach_load) if p.name in held else task.phase_load(p.name)
        ws = models.workspace(torso, load, torso.tau_limits_nm, margins)    # cached: equal parameters, equal workspace
        path = np.asarray(p.tcp_path, float)
        if path.ndim == 2 and path.shape[1] == 3:           # a scene phase: (q1, x, z) -> the sagittal (x, z)
            path = path[:, 1:]
        clr.append(min_clearance_along(ws, path, CLEARANCE_SPACING_M))
    if clr:
        rec["path_min_clearance_m"] = min(clr)
    cands = [v for v in (rec["path_min_clearance_m"], rec["grasp_clearance_m"]) if math.isfinite(v)]
    if cands:
        rec["min_clearance_m"] = min(cands)
    if ok:
        rec["tcp_path_length_m"] = float(sum(p.joint_path.length_m for p in result.phases if p.joint_path is not None))
        rec["duration_s"] = float(result.duration_s)
    if plan is not None:
        rec.update(scene_plan_fields(plan))
    return rec


def scene_plan_fields(plan) -> dict:
    """``SCENE_METRIC_FIELDS`` and ``phase_plan_s`` of a ``torso_planner.tasks.scene_task.SceneTaskResult``: its
    planned motion phases (those with an OMPL plan result), how many had an invalid straight edge,
    and each one's plan time [s]."""
    planned = [p for p in plan.phases if getattr(p, "plan", None) is not None]
    return {"n_motion_phases": len(planned), "n_straight_invalid": sum(not p.straight_valid for p in planned),
            "phase_plan_s": json.dumps({p.name: round(float(p.time_s), 6) for p in planned})}
