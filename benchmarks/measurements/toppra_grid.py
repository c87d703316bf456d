"""TOPP-RA: retime time vs gridpoints, and the duration at the tasks' grid vs a finer one.

Retime time: the lift phase of the reference task (10 kg at 0.5 m), every gridpoint count of
``gridpoints`` once as a warm-up, then ``repeats`` rounds over all counts (round robin, so load
from other processes hits every grid size alike); median and min wall, median CPU, median solver
passes, and the duration at each count. Convergence: every phase of the successful tasks retimed
with TOPP-RA again, with the same constraints (its task's robustness and its TOPP-RA stage's backoffs),
at the tasks' gridpoints and at ``FINE_FACTOR`` times as many; the difference of the two durations in
% of the fine one (positive: the coarse grid is slower), overall and by task payload.
"""
from __future__ import annotations

import math

import numpy as np

from torso_planner.model.dynamics import TorsoDynamics
from torso_planner.retime import retime

from benchmarks.bench_tasks import REFERENCE_TASK
from benchmarks.clock import timed
from benchmarks.stats import summary

GRIDPOINTS = (50, 100, 200, 400, 800)
"""Gridpoint counts of the retime-time measurement."""
FINE_FACTOR = 4
"""The fine grid of the convergence measurement: this many times the tasks' gridpoints."""
SLOW_PCT = 1.0
"""A phase whose coarse duration is more than this many % above the fine one is counted."""


def measure_toppra(results: list, ref, gridpoints=GRIDPOINTS, repeats: int = 10) -> dict:
    """Retime times on ``ref``'s lift phase and durations vs the finer grid on ``results``.

    Args:
        results: ``LiftResult`` of every task (only the successful ones are retimed again).
        ref: ``LiftResult`` of the reference task (must be ok; else RuntimeError).
        gridpoints: gridpoint counts to time.
        repeats: rounds over the counts.
    """
    if not ref.ok:
        raise RuntimeError(f"the reference lift {REFERENCE_TASK} failed: {ref.status}: {ref.reason}")
    dyns: dict = {}

    def dyn_for(torso, payload):
        key = (torso.name, payload)
        if key not in dyns:
            dyns[key] = TorsoDynamics(torso, payload_kg=payload)
        return dyns[key]

    torso = ref.task.torso_model()
    lift_phase = next(p for p in ref.phases if p.name == "lift")
    jp = lift_phase.joint_path
    dyn = dyn_for(torso, lift_phase.payload_kg)
    by_n = {}
    meas = {n: {"wall": [], "cpu": [], "solve": [], "dur": math.nan} for n in gridpoints}
    for n in gridpoints:
        retime(jp.q, dyn, torso.tau_limits_nm, torso.speed_limits_rad_s, s=jp.s, gridpoints=n)   # warm-up
    for _ in range(repeats):            # round robin: load from other processes hits every grid size alike
        for n in gridpoints:
            rt, w, c = timed(lambda: retime(jp.q, dyn, torso.tau_limits_nm, torso.speed_limits_rad_s, s=jp.s,
                                            gridpoints=n))
            m = meas[n]
            m["wall"].append(w)
            m["cpu"].append(c)
            m["solve"].append(rt.timings["solve_s"])
            m["dur"] = rt.duration_s if rt.ok else math.nan
    for n, m in meas.items():
        by_n[str(n)] = {"median_ms": float(np.median(m["wall"])) * 1e3, "min_ms": float(np.min(m["wall"])) * 1e3,
                        "cpu_median_ms": float(np.median(m["cpu"])) * 1e3,
                        "solve_median_ms": float(np.median(m["solve"])) * 1e3, "duration_s": m["dur"]}
    fine_n = ref.task.gridpoints * FINE_FACTOR
    diffs, rows = [], []
    for res in results:
        if not res.ok:
            continue
        t = res.task.torso_model()
        for p in res.phases:
            if p.trajectory is None:
                continue
            jp_ = p.joint_path
            rob = res.task.robustness(p.payload_kg)        # the phase's own constraints (robust or nominal)
            models = tuple(dyn_for(t, m) for m in rob.payload_ends_kg)
            rtt = p.retime_timings                          # a rate-limited phase: its TOPP-RA stage and settings
            args = (jp_.q, models, t.tau_limits_nm, t.speed_limits_rad_s)
            kw = dict(s=jp_.s, tau_shift_nm=rob.shift_fn(t), tau_backoff_nm=rtt.get("tau_backoff_nm", 0.2),
                      speed_backoff=rtt.get("speed_backoff", 0.995))
            # both TOPP-RA runs with the phase's constraints: a rate-limited phase's own law (the averaged
            # one, or the linear programs' base law) is longer than TOPP-RA's by the rate limit's cost
            rc = retime(*args, gridpoints=res.task.gridpoints, **kw)
            rt = retime(*args, gridpoints=fine_n, **kw)
            if not (rt.ok and rc.ok):
                rows.append({"seed": res.task.seed, "phase": p.name, "status": str(rt.status if not rt.ok else rc.status)})
                continue
            coarse = rc.duration_s
            d = 100.0 * (coarse - rt.duration_s) / rt.duration_s
            diffs.append(d)
            rows.append({"seed": res.task.seed, "phase": p.name, "payload_kg": p.payload_kg,
                         "task_payload_kg": res.task.payload_kg, "duration_s": coarse,
                         "duration_fine_s": rt.duration_s, "diff_pct": d})
    return {"reference": {"task": ref.task.to_dict(), "phase": "lift", "waypoints": int(jp.q.shape[0])},
            "repeats": repeats, "by_gridpoints": by_n, "gridpoints": ref.task.gridpoints, "fine_gridpoints": fine_n,
            "duration_diff_pct": summary(diffs),
            "duration_diff_pct_by_task_payload": {
                str(pl): summary([r["diff_pct"] for r in rows if r.get("task_payload_kg") == pl and "diff_pct" in r])
                for pl in sorted({r["task_payload_kg"] for r in rows if "task_payload_kg" in r})},
            "phases_over_1pct": sum(1 for d in diffs if d > SLOW_PCT),
            "duration_diff_abs_pct_max": float(np.max(np.abs(diffs))) if diffs else math.nan,
            "phases": rows}
