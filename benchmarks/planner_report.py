"""Markdown report of the planner benchmark (``bench_planner.run``'s result -> ``planner.md``).

Sections: lift tasks, OMPL forced, validity checks, motion validator, TOPP-RA, targets (wall and
CPU figure, limit, PASS/MISS), and the profile when it was run. Times in ms unless marked.
"""
from __future__ import annotations

import math


def _fmt(s: dict) -> str:
    return f"{s['median']:.3f} | {s['p95']:.3f}"


def table(result: dict) -> str:
    """Markdown report of ``bench_planner.run``'s result (a JSON-ready dict)."""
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
