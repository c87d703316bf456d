"""``report.html`` of a sweep (``torso bench``): one self-contained page of the results.

The page holds (plotly.js inlined deflated, as the trajectory view's: ``torso_planner.view.bundle``):

* success rate vs payload per setting (planner, margins, torque limit) with its 95 % Wilson interval;
* the planners compared: runs, success rate with its interval, median duration of the successful
  lifts [s], median wall time of a run [s];
* a sample of runs, the failed ones first: status, reason, task, and for each sampled run its files
  solved again at 1 kHz in ``runs/<run_id>/`` (``trajectory.json``, and for a success the
  ``trajectory.csv`` and its ``view.html``, linked from the table), so that a failure can be read
  and re-run (``torso lift --task runs/<run_id>/trajectory.json``) and a success inspected.
"""
from __future__ import annotations

import json
import statistics
from html import escape
from pathlib import Path

import numpy as np

from torso_planner.files import write_text_atomic
from torso_planner.sweep.plots import success_table
from torso_planner.sweep.records import planner_label
from torso_planner.sweep.stats import wilson_interval
from torso_planner.tasks.export import export_result
from torso_planner.tasks.lift import solve_lift
from torso_planner.view.bundle import deflated_bundle
from torso_planner.view.page import write_view
from torso_planner.view.script import LOADER

REPORT_NAME = "report.html"
STYLE = ("body { font: 13px system-ui, sans-serif; margin: 10px; } table { border-collapse: collapse; } "
         "td, th { padding: 2px 10px 2px 0; text-align: left; vertical-align: top; } #curves { height: 420px; }")
SAMPLE_RUNS = 6
"""Runs re-solved and linked from the report (failed ones first, then successes, in the sweep's order)."""


def _curves(records) -> list[dict]:
    """plotly traces: success rate vs payload per setting, with asymmetric 95 % Wilson error bars."""
    out = []
    for setting, (p, k, n) in sorted(success_table(records).items(), key=lambda kv: str(kv[0])):
        lo, hi = wilson_interval(k, n)
        rate = k / n
        out.append({"type": "scatter", "mode": "lines+markers", "name": " / ".join(map(str, setting)),
                    "x": p.tolist(), "y": rate.tolist(),
                    "error_y": {"type": "data", "symmetric": False, "array": (hi - rate).tolist(),
                                "arrayminus": (rate - lo).tolist()},
                    "text": [f"{int(a)}/{int(b)}" for a, b in zip(k, n)]})
    return out


def _median(values) -> str:
    vals = [v for v in values if isinstance(v, (int, float)) and np.isfinite(v)]
    return f"{statistics.median(vals):.3f}" if vals else "-"


def planner_rows(records) -> list[tuple[str, ...]]:
    """(planner, runs, success rate [95 % interval], median duration [s], median wall time [s]) per planner."""
    rows = []
    for name in sorted({planner_label(r) for r in records}):
        rs = [r for r in records if planner_label(r) == name]
        k = sum(bool(r["success"]) for r in rs)
        lo, hi = wilson_interval(k, len(rs))
        rows.append((name, str(len(rs)), f"{k / len(rs):.3f} [{lo:.3f}, {hi:.3f}]",
                     _median(r.get("duration_s") for r in rs if r["success"]), _median(r.get("wall_s") for r in rs)))
    return rows


def _table(head, rows) -> str:
    th = "".join(f"<th>{escape(h)}</th>" for h in head)
    body = "".join("<tr>" + "".join(f"<td>{c}</td>" for c in row) + "</tr>" for row in rows)
    return f"<table><tr>{th}</tr>{body}</table>"


def sample_runs(runs, records, n: int = SAMPLE_RUNS) -> list[tuple[object, dict]]:
    """Up to ``n`` (run, record) pairs, the failed runs first: at most half of them failed (more when
    too few succeeded), then the successful ones, each group in sweep order."""
    by_id = {r["run_id"]: r for r in records}
    pairs = [(run, by_id[run.run_id]) for run in runs if run.run_id in by_id]
    failed = [p for p in pairs if not p[1]["success"]]
    ok = [p for p in pairs if p[1]["success"]]
    k = max(n - len(ok), (n + 1) // 2)
    return (failed[:k] + ok)[:n]


def _sample_row(run, rec: dict, out_dir: Path) -> tuple[str, ...]:
    """Solve ``run`` again at 1 kHz into ``runs/<run_id>/`` and its table row with the links."""
    d = out_dir / "runs" / run.run_id
    res = solve_lift(run.lift_task())
    export_result(res, d, figures_too=False)
    links = [f'<a href="runs/{run.run_id}/trajectory.json">trajectory.json</a>']
    if res.table is not None:
        write_view(d / "trajectory.csv", d / "view.html")
        links.insert(0, f'<a href="runs/{run.run_id}/view.html">view</a>')
    task = f"{rec['payload_kg']:g} kg at {rec['object_distance_m']:g} m" + \
        (f", scene {escape(str(rec.get('scene_name')))}" if rec.get("scene_name") else "")
    return (run.run_id, escape(str(rec["status"])), escape(str(rec.get("reason", ""))[:300]), task,
            escape(planner_label(rec)), " ".join(links))


def write_report(spec_name: str, runs, records, out_dir, *, sample: int = SAMPLE_RUNS) -> Path:
    """Write ``report.html`` (and the sampled runs' files) into ``out_dir``; returns its path."""
    out_dir = Path(out_dir)
    records = [r for r in records if "success" in r]
    samples = [_sample_row(run, rec, out_dir) for run, rec in sample_runs(runs, records, sample)]
    traces = json.dumps(_curves(records), allow_nan=False).replace("</", "<\\/")
    n_ok = sum(bool(r["success"]) for r in records)
    html = (
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
        f"<title>torso bench: {escape(spec_name)}</title><style>{STYLE}</style></head><body>"
        f"<h2>torso bench {escape(spec_name)}: {n_ok} of {len(records)} runs succeeded</h2>"
        '<div id="curves"></div><h3>Planners</h3>'
        + _table(("planner", "runs", "success [95 % interval]", "median duration [s]", "median wall time [s]"),
                 [tuple(escape(c) for c in row) for row in planner_rows(records)])
        + "<h3>A sample of runs (failed first), solved again at 1 kHz</h3>"
        + _table(("run", "status", "reason", "task", "planner", "files"), samples)
        + f'<script id="plotly-deflate" type="application/octet-stream">{deflated_bundle()}</script>'
        f"<script>{LOADER}\nloadPlotly().then(() => Plotly.newPlot('curves', {traces}, "
        "{xaxis: {title: {text: 'payload [kg]'}}, yaxis: {title: {text: 'success rate'}, range: [-0.05, 1.05]}, "
        "margin: {t: 20}}));</script></body></html>\n")
    return write_text_atomic(out_dir / REPORT_NAME, html)
