"""Lift tasks: ``solve_lift`` on the benchmark's tasks, timed per task and per phase.

Per phase (approach, lift): the plan, retime and verify times from the ``PhaseResult``; per task
the ``LiftResult.timings`` (grasp, plan, retime, verify, total) and the wall and CPU time around
the call. The first call (the reference task) is a warm-up, reported apart and not in the statistics.
"""
from __future__ import annotations

import math

import numpy as np

from torso_planner.tasks.lift import LiftTask, solve_lift
from torso_planner.status import Status
from torso_planner.plan.tcp_plan import TIMING_KEYS

from benchmarks.bench_tasks import reference_task
from benchmarks.clock import timed
from benchmarks.stats import summary, summary_ms

MOTION_PHASES = ("approach", "lift")
"""The phases that are planned and retimed (the grasp is a dwell)."""
RETIME_TIMING_KEYS = ("setup_s", "solve_s", "total_s")
"""Keys of a phase's ``retime_timings`` that are summarized."""


def _phase_row(p) -> dict:
    return {"plan_s": p.plan_timings.get("total_s"), "retime_s": p.retime_s,
            "verify_s": None if p.verify is None else p.verify.elapsed_s,
            "direct": p.planner_direct, "n_validity_checks": p.n_validity_checks,
            "plan_timings": dict(p.plan_timings), "retime_timings": dict(p.retime_timings)}


def measure_lifts(tasks: list[LiftTask]) -> tuple[dict, list, object]:
    """Solve every task once (after one warm-up call of the reference task).

    Returns:
        ``(figures, results, warm-up result)``: the figures (statistics over the successful tasks
        and one row per task under ``"tasks"``), the ``LiftResult`` of every task in order, and
        the ``LiftResult`` of the warm-up call (the reference task, used by the TOPP-RA measurement).
    """
    warm, w_wall, w_cpu = timed(lambda: solve_lift(reference_task()))
    rows, results = [], []
    for task in tasks:
        res, wall, cpu = timed(lambda: solve_lift(task))
        results.append(res)
        ph = {p.name: p for p in res.phases}
        row = {"seed": task.seed, "payload_kg": task.payload_kg, "margins": task.margins,
               "object_distance_m": task.object_distance_m, "status": str(res.status), "wall_s": wall, "cpu_s": cpu,
               "timings": dict(res.timings), "duration_s": res.duration_s}
        for name in MOTION_PHASES:
            if ph.get(name) is not None:
                row[name] = _phase_row(ph[name])
        rows.append(row)
    ok = [r for r in rows if r["status"] == str(Status.OK)]
    phase = {n: [r[n] for r in ok if n in r] for n in MOTION_PHASES}
    all_phases = phase["approach"] + phase["lift"]
    statuses: dict[str, int] = {}
    for r in rows:
        statuses[r["status"]] = statuses.get(r["status"], 0) + 1
    out = {
        "n_tasks": len(rows), "n_ok": len(ok), "statuses": statuses,
        "payload_counts": {str(p): sum(1 for t in tasks if t.payload_kg == p) for p in sorted({t.payload_kg for t in tasks})},
        "warmup_ms": {"wall": w_wall * 1e3, "cpu": w_cpu * 1e3, "status": str(warm.status)},
        "total_ms": summary_ms([r["timings"]["total_s"] for r in ok]),
        "wall_ms": summary_ms([r["wall_s"] for r in ok]),
        "cpu_ms": summary_ms([r["cpu_s"] for r in ok]),
        "grasp_ms": summary_ms([r["timings"].get("grasp_s") for r in ok]),
        "plan_ms": summary_ms([r["timings"].get("plan_s") for r in ok]),
        "retime_ms": summary_ms([r["timings"].get("retime_s") for r in ok]),
        "verify_ms": summary_ms([r["timings"].get("verify_s") for r in ok]),
        "retime_phase_ms": summary_ms([p["retime_s"] for p in all_phases]),
        "verify_phase_ms": summary_ms([p["verify_s"] for p in all_phases]),
        "phases": {n: {"plan_ms": summary_ms([p["plan_s"] for p in v]),
                       "retime_ms": summary_ms([p["retime_s"] for p in v]),
                       "verify_ms": summary_ms([p["verify_s"] for p in v]),
                       "direct_fraction": float(np.mean([p["direct"] for p in v])) if v else math.nan,
                       "validity_checks": summary([p["n_validity_checks"] for p in v])}
                   for n, v in phase.items()},
        "plan_breakdown_ms": {k: summary_ms([p["plan_timings"].get(k, 0.0) for p in all_phases]) for k in TIMING_KEYS},
        "retime_breakdown_ms": {k: summary_ms([p["retime_timings"].get(k, 0.0) for p in all_phases])
                                for k in RETIME_TIMING_KEYS},
        "duration_s": summary([r["duration_s"] for r in ok]),
        "tasks": rows,
    }
    return out, results, warm


def lift_phase_plan_ms(lift: dict) -> dict:
    """``summary_ms`` of the plan time of every motion phase of the successful tasks (``measure_lifts``' rows)."""
    return summary_ms([p["plan_s"] for r in lift["tasks"] if r["status"] == str(Status.OK)
                       for p in (r.get("approach"), r.get("lift")) if p])
