"""One table of the headline figures: ``python -m benchmarks summary [--out DIR]``.

Reads the JSON files that the feasibility, planner and throughput benchmarks wrote into DIR
(run them first, or ``python -m benchmarks all``) and writes ``summary.json`` and ``summary.md``:
each figure with its baseline from the same run, the ratio, its target (``benchmarks.targets``)
and PASS/MISS. A benchmark that has not been run is listed as missing, never filled in.
"""
from __future__ import annotations

import argparse
import json
import math
from dataclasses import dataclass
from pathlib import Path

from torso_planner.files import write_text_atomic

from benchmarks.targets import Baseline, lookup, target

BENCHMARKS = ("feasibility", "planner", "throughput")
"""The benchmarks summarized, in table order; each wrote ``<name>.json``."""


@dataclass(frozen=True)
class Row:
    """One figure of the summary table.

    A row with ``target`` takes its key, unit, baseline and comparison from that target
    (``benchmarks.targets``); the other fields are for rows without a target.

    Attributes:
        label: the figure's name in the table (``{name}`` fields filled from the benchmark's JSON).
        benchmark: the benchmark whose JSON holds it.
        target: name of its target, or None.
        key, unit, baseline: dotted key, unit and baseline of a row without a target.
        higher_is_better: direction of the ratio for a row without a target.
    """

    label: str
    benchmark: str
    target: str | None = None
    key: str = ""
    unit: str = ""
    baseline: Baseline | None = None
    higher_is_better: bool = False


ROWS: tuple[Row, ...] = tuple(
    r for case in ("static", "margins") for r in (
        Row(f"Workspace.valid, 1e6 points ({case})", "feasibility", f"valid_ns_{case}"),
        Row(f"  speed-up vs truth ({case})", "feasibility", f"speedup_vs_truth_{case}"))
) + (
    Row("OMPL validity checks (si.isValid)", "planner", key="validity.ompl_isValid.per_s", unit="checks/s",
        baseline=Baseline("validity.valid_xz_loop.per_s", "Workspace.valid_xz loop"), higher_is_better=True),
    Row("lift end to end, median", "planner", "end_to_end_median"),
    Row("lift end to end, p95", "planner", key="lift.total_ms.p95", unit="ms"),
    Row("plan per phase (lift, exact straight segment when valid), median", "planner", "plan_lift_median"),
    Row("plan per phase, OMPL RRTConnect forced, median", "planner", "plan_ompl_median"),
    Row("retime at 200 gridpoints (reference phase)", "planner", "retime_200"),
    Row("duration at 200 vs 800 gridpoints, median", "planner", "duration_vs_fine_median"),
    Row("duration at 200 vs 800 gridpoints, max", "planner", "duration_vs_fine_max"),
    Row("sweep throughput, {jobs} workers", "throughput", "sweep_plans_per_s"),
    Row("  successful (verified) lifts/s, {jobs} workers", "throughput", key="executor_{jobs}_workers.ok_plans_per_s",
        unit="lifts/s"),
    Row("  serial in-process loop", "throughput", key="serial_in_process.plans_per_s", unit="plans/s"),
)
"""The table, in order."""


def _ratio(value: float, baseline: float, higher_is_better: bool) -> float:
    """How many times better than the baseline the figure is (NaN without a baseline)."""
    if not higher_is_better and value:
        return baseline / value
    return value / baseline if baseline else math.nan


def row_of(row: Row, result: dict) -> dict:
    """The summary record of ``row`` on its benchmark's ``result``."""
    label = row.label.format_map(result) if "{" in row.label else row.label
    if row.target is not None:
        t = target(row.target)
        value, unit, baseline, higher = t.value(result), t.unit, t.baseline, t.higher_is_better
        limit, ok = t.limit, t.passes(value)
    else:
        value, unit, baseline, higher = lookup(result, row.key), row.unit, row.baseline, row.higher_is_better
        limit, ok = None, None
    base = math.nan if baseline is None else lookup(result, baseline.key)
    return {"figure": label, "value": value, "unit": unit, "baseline": base,
            "baseline_name": "" if baseline is None else baseline.name,
            "ratio": _ratio(value, base, higher), "target": limit, "pass": ok}


def collect(out: Path) -> dict:
    """``{"rows": [...], "missing": [benchmarks without a JSON in out]}``."""
    rows, missing = [], []
    for name in BENCHMARKS:
        f = out / f"{name}.json"
        if not f.exists():
            missing.append(name)
            continue
        d = json.loads(f.read_text())
        rows += [row_of(r, d) for r in ROWS if r.benchmark == name]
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
    write_text_atomic(args.out / "summary.json", json.dumps(res, indent=2))
    md = markdown(res)
    write_text_atomic(args.out / "summary.md", md + "\n")
    print(md)
    return 0
