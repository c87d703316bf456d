"""One table of the headline figures: ``python -m benchmarks summary [--out DIR]``.

Reads the JSON files that the feasibility, planner and throughput benchmarks wrote into DIR
(run them first, or ``python -m benchmarks all``) and writes ``summary.json`` and ``summary.md``:
each figure with its baseline from the same run, the ratio, the issue's target and PASS/MISS.
A benchmark that has not been run is listed as missing, never filled in.
"""
from __future__ import annotations

import argparse
import json
import math
from pathlib import Path


def _get(d, dotted, default=math.nan):
    for k in dotted.split("."):
        if not isinstance(d, dict) or k not in d:
            return default
        d = d[k]
    return d


def collect(out: Path) -> dict:
    rows = []
    missing = []

    def row(name, value, unit, baseline=math.nan, baseline_name="", target=None, better="lower"):
        ratio = baseline / value if better == "lower" and value else value / baseline if baseline else math.nan
        ok = None
        if target is not None and value == value:
            ok = value <= target if better == "lower" else value >= target
        rows.append({"figure": name, "value": value, "unit": unit, "baseline": baseline, "baseline_name": baseline_name,
                     "ratio": ratio, "target": target, "pass": ok})

    f = out / "feasibility.json"
    if f.exists():
        d = json.loads(f.read_text())
        for case in ("static", "margins"):
            v = _get(d, f"cases.{case}.valid_ns_per_point")
            b = _get(d, f"cases.{case}.truth_ns_per_point")
            row(f"Workspace.valid, 1e6 points ({case})", v, "ns/point", b, "joint-space truth (IK + Table I + eq. 5)",
                target=20.0)
            row(f"  speed-up vs truth ({case})", b / v if v else math.nan, "x", target=7.0, better="higher")
    else:
        missing.append("feasibility")
    f = out / "planner.json"
    if f.exists():
        d = json.loads(f.read_text())
        xz = _get(d, "validity.valid_xz_loop.per_s")
        row("OMPL validity checks (si.isValid)", _get(d, "validity.ompl_isValid.per_s"), "checks/s", xz,
            "Workspace.valid_xz loop", better="higher")
        row("lift end to end, median", _get(d, "lift.total_ms.median"), "ms", target=50.0)
        row("lift end to end, p95", _get(d, "lift.total_ms.p95"), "ms")
        row("plan per phase (lift, exact straight segment when valid), median", _get(d, "plan.lift_phase_plan_ms.median"),
            "ms", target=1.0)
        row("plan per phase, OMPL RRTConnect forced, median", _get(d, "plan.ompl_total_ms.median"), "ms", target=1.0)
        row("retime at 200 gridpoints (reference phase)", _get(d, "toppra.by_gridpoints.200.median_ms"), "ms",
            _get(d, "toppra.by_gridpoints.800.median_ms"), "800 gridpoints", target=5.0)
        row("duration at 200 vs 800 gridpoints, median", _get(d, "toppra.duration_diff_pct.median"), "%", target=1.0)
        row("duration at 200 vs 800 gridpoints, max", _get(d, "toppra.duration_diff_pct.max"), "%", target=1.0)
    else:
        missing.append("planner")
    f = out / "throughput.json"
    if f.exists():
        d = json.loads(f.read_text())
        j = d["jobs"]
        row(f"sweep throughput, {j} workers", _get(d, f"executor_{j}_workers.plans_per_s"), "plans/s",
            _get(d, "executor_1_worker.plans_per_s"), "1 worker", target=40.0, better="higher")
        row(f"  successful (verified) lifts/s, {j} workers", _get(d, f"executor_{j}_workers.ok_plans_per_s"), "lifts/s")
        row("  serial in-process loop", _get(d, "serial_in_process.plans_per_s"), "plans/s")
    else:
        missing.append("throughput")
    return {"rows": rows, "missing": missing}


def _fmt(v) -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return ""
    if isinstance(v, float):
        return f"{v:.3g}" if abs(v) < 1e4 else f"{v:.3e}"
    return str(v)


def markdown(res: dict) -> str:
    lines = ["# Benchmark summary", "", "| figure | value | unit | baseline | ratio | target | |",
             "| --- | ---: | --- | --- | ---: | ---: | --- |"]
    for r in res["rows"]:
        base = f"{_fmt(r['baseline'])} ({r['baseline_name']})" if r["baseline_name"] else ""
        verdict = "" if r["pass"] is None else ("PASS" if r["pass"] else "MISS")
        lines.append(f"| {r['figure']} | {_fmt(r['value'])} | {r['unit']} | {base} | {_fmt(r['ratio'])} | "
                     f"{_fmt(r['target'])} | {verdict} |")
    if res["missing"]:
        lines += ["", "Not run: " + ", ".join(res["missing"])]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m benchmarks summary", description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path("out/bench"))
    args = ap.parse_args(argv)
    res = collect(args.out)
    (args.out / "summary.json").write_text(json.dumps(res, indent=2))
    md = markdown(res)
    (args.out / "summary.md").write_text(md + "\n")
    print(md)
    return 0
