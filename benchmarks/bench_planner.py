"""Planner performance benchmark: lift task timings, validity checks, motion validator, TOPP-RA.

What it measures:

* **lift tasks**: ``solve_lift`` on ``n_tasks`` seeded tasks (seed k = 0 .. n_tasks - 1, also the
  OMPL seed). Task k: payload 20 kg with ``margins="none"`` at a distance uniform in
  [0.35, 0.45] m when ``k % 10 == 2``; otherwise 0 kg (k even) or 10 kg (k odd) with the default
  margins at a distance uniform in the feasible range of that payload (found once by bisecting
  the grasp search ``choose_grasp`` on both sides of 0.5 m, shrunk by ``RANGE_INSET_M``). The
  distance comes from ``numpy.random.default_rng([base_seed, k])``. Per phase (approach, lift):
  the plan, retime and verify times; per task the ``LiftResult.timings`` (grasp, plan, retime,
  verify, total) and the wall and CPU time around the call. The first call is a warm-up (reported
  apart, not in the statistics).
* **OMPL on the same phase problems**: ``plan_tcp_path(..., allow_direct=False)`` with RRTConnect
  (the lift takes the exact straight segment when it is valid and skips OMPL, so the lift's plan
  time is mostly the direct check); one ``Workspace`` per load case is reused across tasks.
* **validity checks per second** on ``n_states`` random states uniform in the reach box, lift load
  case (10 kg, default margins): ``si.isValid(state)`` through OMPL's ``SpaceInformation`` with the
  project's ``WorkspaceValidityChecker``; ``Workspace.valid_xz`` in a plain loop; batch
  ``Workspace.valid`` on the (N, 2) array.
* **motion validator segments per second**: ``SegmentChecker.valid_xz_segment`` (pure Python),
  ``si.checkMotion`` through OMPL with ``ExactMotionValidator``, and batch
  ``SegmentChecker.valid_batch``, on segments from a random valid point to a random point within
  ``SEGMENT_REACH_M`` (the RRTConnect range is about 0.34 m here).
* **TOPP-RA**: retime time vs gridpoints on the lift phase of the reference task (10 kg at 0.5 m),
  median of ``retime_repeats``; the duration at the tasks' 200 gridpoints vs a 4x finer grid
  (800) on every phase of the successful tasks, as a % difference (median, max).
* **targets** of the issue, PASS/MISS each; **profile**: cProfile of ``profile_calls``
  ``solve_lift`` calls of the reference task, top 15 by cumulative time.

    python -m benchmarks planner [--out DIR] [--tasks N] [--seed S] [--no-profile]

Writes ``planner.json`` and ``planner.md`` to DIR (default ``out/bench``). Wall time is
``time.perf_counter``, CPU time ``time.process_time`` (all threads of the process); the load
average (``os.getloadavg``) is recorded at the start and the end. The machine may be shared:
when CPU time is well below wall time, the process was waiting for a core.
"""
from __future__ import annotations

import argparse
import cProfile
import io
import json
import math
import os
import platform
import pstats
import time
from pathlib import Path

import numpy as np

from feasibility import Load, Margins, Torso, Workspace
from feasibility.dynamics import TorsoDynamics
from planner.grasp import ReachModel, choose_grasp
from planner.lift import LiftTask, solve_lift
from planner.retime import retime
from planner.status import Status
from planner.tcp_plan import TIMING_KEYS, plan_tcp_path, segment_checker

GRIDPOINTS = (50, 100, 200, 400, 800)
FINE_FACTOR = 4
RANGE_INSET_M = 0.01
HEAVY_RANGE_M = (0.35, 0.45)
SEGMENT_REACH_M = 0.35
REFERENCE_TASK = dict(object_distance_m=0.5, payload_kg=10.0)
CPU_FIGURES = {   # target name -> the same figure in CPU time (process_time), where one is measured
    "plan_ompl_median": "ompl.ompl_cpu_ms.median",
    "retime_200": "toppra.by_gridpoints.200.cpu_median_ms",
    "end_to_end_median": "lift.cpu_ms.median",
}
TARGETS = {   # name: (figure key path, limit, unit, description)
    "plan_lift_median": ("plan.lift_phase_plan_ms.median", 1.0, "ms", "2-D plan median (lift phases, direct shortcut)"),
    "plan_ompl_median": ("plan.ompl_total_ms.median", 1.0, "ms", "2-D plan median (OMPL RRTConnect, allow_direct=False)"),
    "plan_ompl_solve_median": ("plan.ompl_setup_solve_ms.median", 1.0, "ms",
                               "2-D plan median, OMPL setup + solve only (no re-checks, simplify, metrics)"),
    "retime_200": ("toppra.by_gridpoints.200.median_ms", 5.0, "ms", "retime at 200 gridpoints (reference phase)"),
    "retime_phase_median": ("lift.retime_phase_ms.median", 5.0, "ms", "retime per phase median (lift tasks, 200 gridpoints)"),
    "end_to_end_median": ("lift.total_ms.median", 50.0, "ms", "end to end median (solve_lift)"),
    "duration_vs_fine_median": ("toppra.duration_diff_pct.median", 1.0, "%", "duration at 200 vs 800 gridpoints, median"),
    "duration_vs_fine_max": ("toppra.duration_diff_pct.max", 1.0, "%", "duration at 200 vs 800 gridpoints, max"),
}


# ------------------------------------------------------------------------------ helpers
def _stats_ms(values_s) -> dict:
    """median / p95 / min / max / n of durations given in seconds, reported in ms."""
    v = np.asarray([x for x in values_s if x is not None and math.isfinite(x)], dtype=float) * 1e3
    if v.size == 0:
        return {"n": 0, "median": math.nan, "p95": math.nan, "min": math.nan, "max": math.nan}
    return {"n": int(v.size), "median": float(np.median(v)), "p95": float(np.percentile(v, 95)),
            "min": float(v.min()), "max": float(v.max())}


def _stats(values) -> dict:
    v = np.asarray(values, dtype=float)
    if v.size == 0:
        return {"n": 0, "median": math.nan, "p95": math.nan, "min": math.nan, "max": math.nan}
    return {"n": int(v.size), "median": float(np.median(v)), "p95": float(np.percentile(v, 95)),
            "min": float(v.min()), "max": float(v.max())}


def _timed(fn):
    """(result, wall_s, cpu_s) of one call."""
    c0, w0 = time.process_time(), time.perf_counter()
    out = fn()
    w1, c1 = time.perf_counter(), time.process_time()
    return out, w1 - w0, c1 - c0


def _lookup(d: dict, path: str):
    for key in path.split("."):
        d = d[key]
    return d


def _workspaces(task: LiftTask) -> tuple[Torso, Workspace, Workspace]:
    torso = task.torso_model()
    margins = task.margins_obj()
    tau = torso.tau_limits_nm
    return (torso, Workspace(torso, Load.carried(torso), tau, margins),
            Workspace(torso, Load.carried(torso, task.payload_kg), tau, margins))


# ------------------------------------------------------------------------------ tasks
def feasible_range_m(payload_kg: float, margins: str = "default", *, inside_m: float = 0.5,
                     tol_m: float = 0.005) -> tuple[float, float]:
    """Object distances [m] with a grasp pose valid for both load cases, by bisection about ``inside_m``.

    Assumes the feasible set is an interval containing ``inside_m`` (true for the Justin preset
    at 0 and 10 kg with default margins); the returned ends are feasible, within ``tol_m``.
    """
    task = LiftTask(payload_kg=payload_kg, margins=margins)
    _, ws_a, ws_l = _workspaces(task)
    reach = ReachModel()

    def ok(d: float) -> bool:
        return choose_grasp(reach, d, ws_a, ws_l).feasible

    if not ok(inside_m):
        raise ValueError(f"no grasp at {inside_m} m for {payload_kg} kg, margins {margins!r}")

    def edge(good: float, bad: float) -> float:
        while abs(bad - good) > tol_m:
            mid = 0.5 * (good + bad)
            good, bad = (mid, bad) if ok(mid) else (good, mid)
        return good

    return edge(inside_m, 0.0), edge(inside_m, 1.2)


def make_tasks(n_tasks: int, base_seed: int = 0, ranges: dict | None = None) -> list[LiftTask]:
    """The benchmark's lift tasks (see the module docstring); ``ranges`` maps payload -> (lo, hi) [m]."""
    if ranges is None:
        ranges = {p: feasible_range_m(p) for p in (0.0, 10.0)}
    tasks = []
    for k in range(n_tasks):
        rng = np.random.default_rng([base_seed, k])
        if k % 10 == 2:
            payload, margins, (lo, hi) = 20.0, "none", HEAVY_RANGE_M
        else:
            payload, margins = (0.0 if k % 2 == 0 else 10.0), "default"
            lo, hi = ranges[payload]
            lo, hi = lo + RANGE_INSET_M, hi - RANGE_INSET_M
        d = float(rng.uniform(lo, hi))
        tasks.append(LiftTask(object_distance_m=round(d, 6), payload_kg=payload, margins=margins, seed=k))
    return tasks


def _bench_lifts(tasks: list[LiftTask]) -> tuple[dict, list, object]:
    warm, w_wall, w_cpu = _timed(lambda: solve_lift(LiftTask(**REFERENCE_TASK)))
    rows, results = [], []
    for task in tasks:
        res, wall, cpu = _timed(lambda: solve_lift(task))
        results.append(res)
        ph = {p.name: p for p in res.phases}
        row = {"seed": task.seed, "payload_kg": task.payload_kg, "margins": task.margins,
               "object_distance_m": task.object_distance_m, "status": str(res.status), "wall_s": wall, "cpu_s": cpu,
               "timings": dict(res.timings), "duration_s": res.duration_s}
        for name in ("approach", "lift"):
            p = ph.get(name)
            if p is not None:
                row[name] = {"plan_s": p.plan_timings.get("total_s"), "retime_s": p.retime_timings.get("total_s"),
                             "verify_s": None if p.verify is None else p.verify.elapsed_s,
                             "direct": p.planner_direct, "n_validity_checks": p.n_validity_checks,
                             "plan_timings": dict(p.plan_timings), "retime_timings": dict(p.retime_timings)}
        rows.append(row)
    ok = [r for r in rows if r["status"] == str(Status.OK)]
    phase = {n: [r[n] for r in ok if n in r] for n in ("approach", "lift")}
    all_phases = phase["approach"] + phase["lift"]
    statuses: dict[str, int] = {}
    for r in rows:
        statuses[r["status"]] = statuses.get(r["status"], 0) + 1
    out = {
        "n_tasks": len(rows), "n_ok": len(ok), "statuses": statuses,
        "payload_counts": {str(p): sum(1 for t in tasks if t.payload_kg == p) for p in sorted({t.payload_kg for t in tasks})},
        "warmup_ms": {"wall": w_wall * 1e3, "cpu": w_cpu * 1e3, "status": str(warm.status)},
        "total_ms": _stats_ms([r["timings"]["total_s"] for r in ok]),
        "wall_ms": _stats_ms([r["wall_s"] for r in ok]),
        "cpu_ms": _stats_ms([r["cpu_s"] for r in ok]),
        "grasp_ms": _stats_ms([r["timings"].get("grasp_s") for r in ok]),
        "plan_ms": _stats_ms([r["timings"].get("plan_s") for r in ok]),
        "retime_ms": _stats_ms([r["timings"].get("retime_s") for r in ok]),
        "verify_ms": _stats_ms([r["timings"].get("verify_s") for r in ok]),
        "retime_phase_ms": _stats_ms([p["retime_s"] for p in all_phases]),
        "verify_phase_ms": _stats_ms([p["verify_s"] for p in all_phases]),
        "phases": {n: {"plan_ms": _stats_ms([p["plan_s"] for p in v]),
                       "retime_ms": _stats_ms([p["retime_s"] for p in v]),
                       "verify_ms": _stats_ms([p["verify_s"] for p in v]),
                       "direct_fraction": float(np.mean([p["direct"] for p in v])) if v else math.nan,
                       "validity_checks": _stats([p["n_validity_checks"] for p in v])}
                   for n, v in phase.items()},
        "plan_breakdown_ms": {k: _stats_ms([p["plan_timings"].get(k, 0.0) for p in all_phases]) for k in TIMING_KEYS},
        "retime_breakdown_ms": {k: _stats_ms([p["retime_timings"].get(k, 0.0) for p in all_phases])
                                for k in ("setup_s", "solve_s", "total_s")},
        "duration_s": _stats([r["duration_s"] for r in ok]),
        "tasks": rows,
    }
    return out, results, warm


def _bench_ompl(results: list) -> dict:
    """RRTConnect with allow_direct=False on each task's approach and lift problems."""
    cache: dict = {}
    rows = []
    for res in results:
        task = res.task
        if res.grasp is None or not res.grasp.feasible:
            continue
        key = (task.payload_kg, str(task.margins))
        if key not in cache:
            cache[key] = _workspaces(task)
        torso, ws_a, ws_l = cache[key]
        stand = torso.fk(np.radians(task.stand_q_deg))
        for name, ws, a, b in (("approach", ws_a, stand, res.grasp.tcp), ("lift", ws_l, res.grasp.tcp, stand)):
            plan, wall, cpu = _timed(lambda: plan_tcp_path(ws, a, b, planner="RRTConnect", seed=task.seed,
                                                           time_limit_s=task.time_limit_s, allow_direct=False,
                                                           measure_clearance=False))   # as the lift calls it
            rows.append({"seed": task.seed, "phase": name, "status": str(plan.status), "direct": plan.direct,
                         "wall_s": wall, "cpu_s": cpu,
                         "timings": dict(plan.timings), "n_validity_checks": plan.n_validity_checks,
                         "n_motion_checks": plan.n_motion_checks, "states": None if plan.path is None else int(plan.path.shape[0]),
                         "post": plan.post})
    ok = [r for r in rows if r["status"] == str(Status.OK)]

    def col(k):
        return [r["timings"][k] for r in ok]
    rate = [r["n_validity_checks"] / r["timings"]["solve_s"] for r in ok if r["timings"]["solve_s"] > 0]
    return {
        "n_problems": len(rows), "n_ok": len(ok),
        "ompl_total_ms": _stats_ms(col("total_s")), "ompl_solve_ms": _stats_ms(col("solve_s")),
        "ompl_setup_ms": _stats_ms(col("setup_s")), "ompl_simplify_ms": _stats_ms(col("simplify_s")),
        "ompl_smooth_ms": _stats_ms(col("smooth_s")), "ompl_recheck_ms": _stats_ms(col("recheck_s")),
        "ompl_metrics_ms": _stats_ms(col("metrics_s")),
        "ompl_cpu_ms": _stats_ms([r["cpu_s"] for r in ok]),
        "validity_checks": _stats([r["n_validity_checks"] for r in ok]),
        "motion_checks": _stats([r["n_motion_checks"] for r in ok]),
        "checks_per_s_in_solve": _stats(rate),
        "by_phase": {n: _stats_ms([r["timings"]["total_s"] for r in ok if r["phase"] == n]) for n in ("approach", "lift")},
        "problems": rows,
    }


def _bench_validity(n_states: int, seed: int) -> dict:
    from ompl import base as ob

    from planner.ompl_adapter import WorkspaceValidityChecker, make_space, reach_bounds

    torso = Torso.justin()
    ws = Workspace(torso, Load.lift(10.0), torso.tau_limits_nm, Margins())
    lo, hi = reach_bounds(ws)
    rng = np.random.default_rng([seed, 1])
    pts = rng.uniform(lo, hi, size=(n_states, 2))
    space = make_space(ws)
    si = ob.SpaceInformation(space)
    checker = WorkspaceValidityChecker(si, ws)
    si.setStateValidityChecker(checker)
    si.setup()
    states = []
    for x, z in pts.tolist():
        st = si.allocState()
        st[0:2] = [x, z]
        states.append(st)
    is_valid = si.isValid
    xs, zs = pts[:, 0].tolist(), pts[:, 1].tolist()
    vxz = ws.valid_xz
    ws.valid(pts[:10])                                                  # warm-up
    r_ompl, w_ompl, c_ompl = _timed(lambda: [is_valid(st) for st in states])
    r_xz, w_xz, c_xz = _timed(lambda: [vxz(x, z) for x, z in zip(xs, zs)])
    ws.valid(pts)                                                       # warm (cell table for big batches)
    r_b, w_b, c_b = _timed(lambda: ws.valid(pts))
    batch = np.asarray(r_b, dtype=bool)
    out = {
        "n_states": n_states, "load": ws.load.describe(), "margins": "default",
        "valid_fraction": float(batch.mean()),
        "mismatches_ompl_vs_batch": int(np.count_nonzero(np.asarray(r_ompl) != batch)),
        "mismatches_xz_vs_batch": int(np.count_nonzero(np.asarray(r_xz) != batch)),
        "checker_calls_counted": checker.n_checks,
    }
    for name, w, c in (("ompl_isValid", w_ompl, c_ompl), ("valid_xz_loop", w_xz, c_xz), ("batch_valid", w_b, c_b)):
        out[name] = {"per_s": n_states / w, "us_per_state": w / n_states * 1e6, "wall_s": w, "cpu_s": c}
    return out


def _bench_segments(n_segments: int, seed: int) -> dict:
    from ompl import base as ob

    from planner.motion_validator import ExactMotionValidator
    from planner.ompl_adapter import WorkspaceValidityChecker, make_space

    torso = Torso.justin()
    ws = Workspace(torso, Load.lift(10.0), torso.tau_limits_nm, Margins())
    sc = segment_checker(ws)
    rng = np.random.default_rng([seed, 2])
    reach = torso.l2_m + torso.l3_m
    cand = rng.uniform(-reach, reach, size=(20 * n_segments + 1000, 2))
    starts = cand[np.asarray(ws.valid(cand), dtype=bool)][:n_segments]
    if starts.shape[0] < n_segments:
        raise RuntimeError(f"only {starts.shape[0]} valid start points for {n_segments} segments")
    ang = rng.uniform(-math.pi, math.pi, n_segments)
    ln = SEGMENT_REACH_M * np.sqrt(rng.random(n_segments))
    ends = starts + ln[:, None] * np.column_stack([np.sin(ang), np.cos(ang)])
    space = make_space(ws)
    si = ob.SpaceInformation(space)
    si.setStateValidityChecker(WorkspaceValidityChecker(si, ws))
    mv = ExactMotionValidator(si, sc)
    si.setMotionValidator(mv)
    si.setup()
    s1, s2 = [], []
    for a, b in zip(starts.tolist(), ends.tolist()):
        x, y = si.allocState(), si.allocState()
        x[0:2] = a
        y[0:2] = b
        s1.append(x)
        s2.append(y)
    seg = [(a[0], a[1], b[0], b[1]) for a, b in zip(starts.tolist(), ends.tolist())]
    f = sc.valid_xz_segment
    check = si.checkMotion
    sc.valid_batch(starts[:4], ends[:4])                                # warm-up
    r_py, w_py, c_py = _timed(lambda: [f(*s) for s in seg])
    r_om, w_om, c_om = _timed(lambda: [check(a, b) for a, b in zip(s1, s2)])
    r_b, w_b, c_b = _timed(lambda: sc.valid_batch(starts, ends))
    batch = np.asarray(r_b, dtype=bool)
    out = {"n_segments": n_segments, "max_length_m": SEGMENT_REACH_M, "valid_fraction": float(batch.mean()),
           "mismatches_py_vs_batch": int(np.count_nonzero(np.asarray(r_py) != batch)),
           "mismatches_ompl_vs_batch": int(np.count_nonzero(np.asarray(r_om) != batch)),
           "motion_validator_calls_counted": mv.n_checks}
    for name, w, c in (("valid_xz_segment", w_py, c_py), ("ompl_checkMotion", w_om, c_om), ("valid_batch", w_b, c_b)):
        out[name] = {"per_s": n_segments / w, "us_per_segment": w / n_segments * 1e6, "wall_s": w, "cpu_s": c}
    return out


def _bench_toppra(results: list, ref, gridpoints, repeats: int) -> dict:
    """Retime time vs gridpoints on ``ref``'s lift phase; duration vs the 4x finer grid on ``results``."""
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
            rt, w, c = _timed(lambda: retime(jp.q, dyn, torso.tau_limits_nm, torso.speed_limits_rad_s, s=jp.s, gridpoints=n))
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
            rt = retime(jp_.q, dyn_for(t, p.payload_kg), t.tau_limits_nm, t.speed_limits_rad_s, s=jp_.s, gridpoints=fine_n)
            if not rt.ok:
                rows.append({"seed": res.task.seed, "phase": p.name, "status": str(rt.status)})
                continue
            d = 100.0 * (p.duration_s - rt.duration_s) / rt.duration_s
            diffs.append(d)
            rows.append({"seed": res.task.seed, "phase": p.name, "payload_kg": p.payload_kg,
                         "task_payload_kg": res.task.payload_kg, "duration_s": p.duration_s,
                         "duration_fine_s": rt.duration_s, "diff_pct": d})
    return {"reference": {"task": ref.task.to_dict(), "phase": "lift", "waypoints": int(jp.q.shape[0])},
            "repeats": repeats, "by_gridpoints": by_n, "gridpoints": ref.task.gridpoints, "fine_gridpoints": fine_n,
            "duration_diff_pct": _stats(diffs),
            "duration_diff_pct_by_task_payload": {
                str(pl): _stats([r["diff_pct"] for r in rows if r.get("task_payload_kg") == pl and "diff_pct" in r])
                for pl in sorted({r["task_payload_kg"] for r in rows if "task_payload_kg" in r})},
            "phases_over_1pct": sum(1 for d in diffs if d > 1.0), "duration_diff_abs_pct_max": float(np.max(np.abs(diffs))) if diffs else math.nan,
            "phases": rows}


def _short(fname: str) -> str:
    """A profile file name relative to site-packages or the repository."""
    for marker in ("/site-packages/", str(Path(__file__).resolve().parents[1]) + "/"):
        if marker in fname:
            return fname.split(marker, 1)[1]
    return fname


def _profile(calls: int, top: int = 15) -> dict:
    task = LiftTask(**REFERENCE_TASK)
    solve_lift(task)                                    # warm-up
    prof = cProfile.Profile()
    prof.enable()
    for _ in range(calls):
        solve_lift(task)
    prof.disable()
    st = pstats.Stats(prof)
    total = max(st.total_tt, 1e-12)
    rows = []
    for (fname, line, func), (cc, nc, tt, ct, _) in sorted(st.stats.items(), key=lambda kv: -kv[1][3]):
        short = _short(fname)
        rows.append({"function": f"{short}:{line}({func})", "ncalls": nc, "tottime_ms": tt * 1e3,
                     "cumtime_ms": ct * 1e3, "cum_per_call_ms": ct / calls * 1e3, "cum_pct": 100.0 * ct / total})
        if len(rows) >= top:
            break
    by_tot = []
    for (fname, line, func), (cc, nc, tt, ct, _) in sorted(st.stats.items(), key=lambda kv: -kv[1][2])[:top]:
        short = _short(fname)
        by_tot.append({"function": f"{short}:{line}({func})", "ncalls": nc, "tottime_ms": tt * 1e3})
    buf = io.StringIO()
    pstats.Stats(prof, stream=buf).sort_stats("cumulative").print_stats(top)
    return {"calls": calls, "task": task.to_dict(), "total_s": st.total_tt, "top_cumulative": rows,
            "top_tottime": by_tot, "text": buf.getvalue()}


# ------------------------------------------------------------------------------ run
def run(n_tasks: int = 100, *, seed: int = 0, n_states: int = 100_000, n_segments: int = 20_000,
        gridpoints=GRIDPOINTS, retime_repeats: int = 10, profile_calls: int = 20) -> dict:
    """Run every part of the benchmark; returns a JSON-ready dict (times in ms unless named _s).

    ``profile_calls = 0`` skips the profile. Raises ValueError for sizes < 1.
    """
    for name, v in (("n_tasks", n_tasks), ("n_states", n_states), ("n_segments", n_segments),
                    ("retime_repeats", retime_repeats)):
        if int(v) != v or v < 1:
            raise ValueError(f"{name} must be an integer >= 1, got {v!r}")
    gridpoints = tuple(int(n) for n in gridpoints)
    c0, w0 = time.process_time(), time.perf_counter()
    load_start = list(os.getloadavg())
    ranges = {p: feasible_range_m(p) for p in (0.0, 10.0)}
    tasks = make_tasks(n_tasks, seed, ranges)
    lift, results, ref = _bench_lifts(tasks)
    ompl = _bench_ompl(results)
    plan = {"lift_phase_plan_ms": _stats_ms([p["plan_s"] for r in lift["tasks"] if r["status"] == str(Status.OK)
                                             for p in (r.get("approach"), r.get("lift")) if p]),
            "ompl_total_ms": ompl["ompl_total_ms"], "ompl_solve_ms": ompl["ompl_solve_ms"],
            "ompl_setup_solve_ms": _stats_ms([r["timings"]["setup_s"] + r["timings"]["solve_s"]
                                              for r in ompl["problems"] if r["status"] == str(Status.OK)])}
    validity = _bench_validity(n_states, seed)
    segments = _bench_segments(n_segments, seed)
    toppra = _bench_toppra(results, ref, gridpoints, retime_repeats)
    result = {
        "benchmark": "planner", "n_tasks": n_tasks, "seed": seed,
        "feasible_ranges_m": {str(k): list(v) for k, v in ranges.items()}, "heavy_range_m": list(HEAVY_RANGE_M),
        "lift": lift, "ompl": ompl, "plan": plan, "validity": validity, "segments": segments, "toppra": toppra,
    }
    result["targets"] = evaluate_targets(result)
    if profile_calls > 0:
        result["profile"] = _profile(int(profile_calls))
    result.update({
        "elapsed_wall_s": time.perf_counter() - w0, "elapsed_cpu_s": time.process_time() - c0,
        "loadavg_start": load_start, "loadavg_end": list(os.getloadavg()), "cpu_count": os.cpu_count(),
        "python": platform.python_version(), "numpy": np.__version__, "versions": _versions(), "git": _git(),
    })
    return result


def _git() -> dict:
    """Commit and locally modified files of the repository the benchmark ran in (figures depend on them)."""
    import subprocess
    root = Path(__file__).resolve().parents[1]
    try:
        head = subprocess.run(["git", "rev-parse", "HEAD"], cwd=root, capture_output=True, text=True, timeout=10).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=root, capture_output=True,
                               text=True, timeout=10).stdout.split("\n")
    except (OSError, subprocess.SubprocessError):
        return {"commit": "?", "modified": []}
    return {"commit": head, "modified": sorted(line[3:] for line in dirty if line.strip())}


def _versions() -> dict:
    out = {}
    for mod in ("ompl", "toppra", "pinocchio"):
        try:
            from importlib.metadata import version
            out[mod] = version({"pinocchio": "pin"}.get(mod, mod))
        except Exception:   # noqa: BLE001 (metadata only)
            out[mod] = "?"
    return out


def evaluate_targets(result: dict) -> dict:
    """PASS/MISS of each issue target: {name: {value, limit, unit, pass, description}}."""
    out = {}
    for name, (path, limit, unit, desc) in TARGETS.items():
        try:
            value = float(_lookup(result, path))
        except (KeyError, TypeError):
            value = math.nan
        cpu = math.nan
        if name in CPU_FIGURES:
            try:
                cpu = float(_lookup(result, CPU_FIGURES[name]))
            except (KeyError, TypeError):
                pass
        out[name] = {"value": value, "limit": limit, "unit": unit, "description": desc,
                     "pass": bool(math.isfinite(value) and value <= limit), "cpu_value": cpu,
                     "cpu_pass": bool(math.isfinite(cpu) and cpu <= limit) if math.isfinite(cpu) else None}
    return out


# ------------------------------------------------------------------------------ report
def _fmt(s: dict) -> str:
    return f"{s['median']:.3f} | {s['p95']:.3f}"


def table(result: dict) -> str:
    """Markdown report of ``run``'s result."""
    L = result["lift"]
    O = result["ompl"]
    V = result["validity"]
    S = result["segments"]
    T = result["toppra"]
    la0, la1 = result["loadavg_start"], result["loadavg_end"]
    out = [f"# Planner benchmark ({result['n_tasks']} seeded lift tasks, seed {result['seed']})", "",
           f"Load average at start {la0[0]:.2f} / {la0[1]:.2f} / {la0[2]:.2f}, at end {la1[0]:.2f} / {la1[1]:.2f} / "
           f"{la1[2]:.2f} on {result['cpu_count']} cores; whole run {result['elapsed_wall_s']:.1f} s wall, "
           f"{result['elapsed_cpu_s']:.1f} s CPU. Tasks: {L['payload_counts']} (payload kg: count), feasible "
           f"distance ranges {result['feasible_ranges_m']} m (default margins), 20 kg with margins none in "
           f"{result['heavy_range_m']} m; statuses {L['statuses']}. Warm-up call {L['warmup_ms']['wall']:.1f} ms. "
           f"Commit {result['git']['commit'][:10]}" + (f" with local changes in {', '.join(result['git']['modified'])}"
                                                       if result["git"]["modified"] else "") + ".", "",
           "## Lift tasks (LiftResult timings, successful tasks) [ms]", "",
           "| figure | median | p95 |", "| --- | ---: | ---: |"]
    rows = [("end to end (total_s)", L["total_ms"]), ("end to end wall, around the call", L["wall_ms"]),
            ("end to end CPU (process_time)", L["cpu_ms"]), ("grasp search", L["grasp_ms"]),
            ("plan (both phases)", L["plan_ms"]), ("retime (both phases)", L["retime_ms"]),
            ("verify (all phases)", L["verify_ms"]), ("retime per phase", L["retime_phase_ms"]),
            ("verify per motion phase", L["verify_phase_ms"])]
    for n, ph in L["phases"].items():
        rows += [(f"{n}: plan", ph["plan_ms"]), (f"{n}: retime", ph["retime_ms"]), (f"{n}: verify", ph["verify_ms"])]
    out += [f"| {a} | {_fmt(s)} |" for a, s in rows]
    out += ["", "Plan time breakdown per motion phase (median | p95 ms): "
            + ", ".join(f"{k[:-2]} {_fmt(v)}" for k, v in L["plan_breakdown_ms"].items())
            + ". Retime: " + ", ".join(f"{k[:-2]} {_fmt(v)}" for k, v in L["retime_breakdown_ms"].items()) + ".",
            "", "Direct straight segment taken: " + ", ".join(f"{n} {ph['direct_fraction']:.0%}" for n, ph in L["phases"].items())
            + f". Trajectory duration median {L['duration_s']['median']:.3f} s.", "",
            f"## OMPL RRTConnect, allow_direct=False, same phase problems ({O['n_ok']}/{O['n_problems']} ok) [ms]", "",
            "| figure | median | p95 |", "| --- | ---: | ---: |"]
    for key in ("ompl_total_ms", "ompl_setup_ms", "ompl_solve_ms", "ompl_simplify_ms", "ompl_smooth_ms",
                "ompl_recheck_ms", "ompl_metrics_ms", "ompl_cpu_ms"):
        out.append(f"| {key[5:-3]} | {_fmt(O[key])} |")
    for n, s in O["by_phase"].items():
        out.append(f"| total, {n} | {_fmt(s)} |")
    out += ["", f"Validity checks per plan: median {O['validity_checks']['median']:.0f}, p95 "
            f"{O['validity_checks']['p95']:.0f}; motion checks median {O['motion_checks']['median']:.0f}; "
            f"checks/s inside solve median {O['checks_per_s_in_solve']['median']:.3g}.", "",
            f"## Validity checks ({V['n_states']} random states in the reach box, {V['load']}, default margins, "
            f"valid fraction {V['valid_fraction']:.3f})", "",
            "| path | checks/s | us/check | CPU/wall |", "| --- | ---: | ---: | ---: |"]
    for k in ("ompl_isValid", "valid_xz_loop", "batch_valid"):
        v = V[k]
        out.append(f"| {k} | {v['per_s']:.3g} | {v['us_per_state']:.3f} | {v['cpu_s'] / v['wall_s']:.2f} |")
    out += ["", f"Mismatches vs batch: OMPL {V['mismatches_ompl_vs_batch']}, valid_xz {V['mismatches_xz_vs_batch']}.", "",
            f"## Motion validator ({S['n_segments']} segments from a valid point, length <= {S['max_length_m']} m, "
            f"valid fraction {S['valid_fraction']:.3f})", "",
            "| path | segments/s | us/segment | CPU/wall |", "| --- | ---: | ---: | ---: |"]
    for k in ("valid_xz_segment", "ompl_checkMotion", "valid_batch"):
        v = S[k]
        out.append(f"| {k} | {v['per_s']:.3g} | {v['us_per_segment']:.2f} | {v['cpu_s'] / v['wall_s']:.2f} |")
    out += ["", f"Mismatches vs batch: Python {S['mismatches_py_vs_batch']}, OMPL {S['mismatches_ompl_vs_batch']}.", "",
            f"## TOPP-RA (reference: lift phase of 10 kg at {T['reference']['task']['object_distance_m']} m, "
            f"{T['reference']['waypoints']} waypoints, median of {T['repeats']})", "",
            "| gridpoints | retime wall median [ms] | wall min [ms] | CPU median [ms] | passes [ms] | duration [s] |",
            "| ---: | ---: | ---: | ---: | ---: | ---: |"]
    for n, v in T["by_gridpoints"].items():
        out.append(f"| {n} | {v['median_ms']:.2f} | {v['min_ms']:.2f} | {v['cpu_median_ms']:.2f} | "
                   f"{v['solve_median_ms']:.2f} | {v['duration_s']:.4f} |")
    d = T["duration_diff_pct"]
    out += ["", f"Duration at {T['gridpoints']} vs {T['fine_gridpoints']} gridpoints over {d['n']} phases: median "
            f"{d['median']:+.3f} %, max {d['max']:+.3f} %, min {d['min']:+.3f} % (positive: the coarse grid is slower); "
            f"{T['phases_over_1pct']} phases above 1 %. By task payload (kg: median / max %): "
            + ", ".join(f"{k}: {v['median']:+.2f} / {v['max']:+.2f}" for k, v in T["duration_diff_pct_by_task_payload"].items())
            + ".", "",
            "## Targets", "", "Result on wall time; the CPU column is the same figure in process time "
            "(what the process itself spent, less sensitive to the shared cores).", "",
            "| target | value (wall) | CPU | limit | result |", "| --- | ---: | ---: | ---: | --- |"]
    for t in result["targets"].values():
        cpu = f"{t['cpu_value']:.3f} {t['unit']}" if math.isfinite(t["cpu_value"]) else "-"
        out.append(f"| {t['description']} | {t['value']:.3f} {t['unit']} | {cpu} | {t['limit']:g} {t['unit']} | "
                   f"{'PASS' if t['pass'] else 'MISS'} |")
    if "profile" in result:
        P = result["profile"]
        out += ["", f"## Profile: cProfile of {P['calls']} solve_lift calls (10 kg at 0.5 m), top 15 by cumulative time", "",
                "| function | ncalls | tottime [ms] | cumtime [ms] | per call [ms] |", "| --- | ---: | ---: | ---: | ---: |"]
        for r in P["top_cumulative"]:
            out.append(f"| `{r['function']}` | {r['ncalls']} | {r['tottime_ms']:.1f} | {r['cumtime_ms']:.1f} | "
                       f"{r['cum_per_call_ms']:.2f} |")
        out += ["", "Top 15 by own time:", "", "| function | ncalls | tottime [ms] |", "| --- | ---: | ---: |"]
        for r in P["top_tottime"]:
            out.append(f"| `{r['function']}` | {r['ncalls']} | {r['tottime_ms']:.1f} |")
    return "\n".join(out)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m benchmarks planner", description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path("out/bench"), help="output directory (default out/bench)")
    ap.add_argument("--tasks", type=int, default=100, help="number of seeded lift tasks (default 100)")
    ap.add_argument("--seed", type=int, default=0, help="base seed of the task distances and random states")
    ap.add_argument("--states", type=int, default=100_000, help="random states for the validity checks")
    ap.add_argument("--segments", type=int, default=20_000, help="random segments for the motion validator")
    ap.add_argument("--repeats", type=int, default=10, help="repeats per gridpoint count for TOPP-RA")
    ap.add_argument("--profile-calls", type=int, default=20, help="solve_lift calls under cProfile (0: skip)")
    ap.add_argument("--no-profile", action="store_true", help="skip the profile")
    args = ap.parse_args(argv)
    if args.tasks < 1 or args.states < 1 or args.segments < 1 or args.repeats < 1:
        ap.error("--tasks, --states, --segments and --repeats must be >= 1")
    result = run(args.tasks, seed=args.seed, n_states=args.states, n_segments=args.segments,
                 retime_repeats=args.repeats, profile_calls=0 if args.no_profile else args.profile_calls)
    md = table(result)
    print(md)
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "planner.json").write_text(json.dumps(result, indent=2, default=str) + "\n")
    (args.out / "planner.md").write_text(md + "\n")
    print(f"wrote {args.out / 'planner.json'} and {args.out / 'planner.md'}")
    return 0


if __name__ == "__main__":
    import sys
    sys.exit(main())
