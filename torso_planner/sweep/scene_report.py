"""The numbers of a sweep with scenes: success per scene and planner, planner differences, straight edges.

``scene_report(records)`` reads the records of a sweep with scenes (``torso_planner.sweep.records``:
the ``scene`` label is the family, or the listed scene's name) and returns plain JSON types:

* ``success``: {scene: {planner: {ok, n, rate, lo, hi}}}: task success with the 95 % Wilson score
  interval (``sweep_plots.wilson_interval``), and ``"all"`` over every scene;
* ``duration_s``: {scene: {planner: {n, mean, lo, hi, median}}}: retimed duration of the successful
  tasks [s]; lo, hi: the mean +- 1.96 standard errors (a normal 95 % interval of the mean; None
  with fewer than 2 successes);
* ``differences``: every pair of planners (per scene and over all) whose success intervals, or
  duration intervals, do not overlap: they differ beyond their 95 % intervals;
* ``paired``: every pair of planners compared on the same tasks (same scene case, payload and OMPL
  seed: the sweep's common random numbers): how many tasks only one of them solved, and the mean
  paired difference of the retimed durations with its 95 % interval (``differs``: it excludes 0;
  marked ``*`` in the text). Far tighter than the unpaired intervals when scenes vary a lot;
* ``straight_invalid``: {scene: {invalid, phases, fraction, lo, hi}}: of the planned motion phases
  (the OMPL phases of every scene plan that got as far as planning; the certified vertical edges
  are not counted), how many had an invalid straight edge, with a Wilson interval; ``"all"`` too;
* ``phase_plan_ms``: {scene: {planner: {n, median, p95}}}: time per planned motion phase [ms]: OMPL
  planning with the certified edge checks plus the certificate of the phase's joint spline
  (``torso_planner.tasks.scene_task``'s phase time; wall clock, noisy on a loaded machine; a worker's first
  run may include the collision kernels' start-up).

A "planner" here is the record's ``sweep_records.planner_label``: the planner, plus ``/objective`` for
a run with an optimization objective (spec key ``objectives``: "BITstar/duration" and "BITstar/length"
are two planners of the report, paired on the same tasks like any other two).

``format_report`` turns it into the lines the CLI prints.
"""
from __future__ import annotations

import json
import math
from collections import defaultdict
from itertools import combinations

import numpy as np

from torso_planner.sweep.stats import Z95, tally, wilson_interval
from torso_planner.sweep.records import planner_label

ALL = "all"
"""The key of the totals over every scene."""


def has_scene(r: dict) -> bool:
    """The record is a run in a scene (its ``scene`` label is a non-empty string)."""
    return isinstance(r.get("scene"), str) and bool(r["scene"])


def scene_key(r: dict) -> str:
    """The scene a record is reported under: its label, plus ``->place`` for a pick and place."""
    place = r.get("place")
    return r["scene"] + (f"->{place}" if isinstance(place, str) and place else "")


def _ordered(keys) -> list:
    return sorted(keys, key=lambda k: (k == ALL, k))


def _success(records) -> dict:
    acc: dict = defaultdict(lambda: defaultdict(lambda: [0, 0]))
    for r in records:
        for s in (scene_key(r), ALL):
            tally(acc[s][planner_label(r)], r["success"])
    out = {}
    for s in _ordered(acc):
        out[s] = {}
        for p, (ok, n) in acc[s].items():
            lo, hi = wilson_interval(ok, n)
            out[s][p] = {"ok": ok, "n": n, "rate": ok / n, "lo": round(lo, 4), "hi": round(hi, 4)}
    return out


def _durations(records) -> dict:
    acc: dict = defaultdict(lambda: defaultdict(list))
    for r in records:
        d = r.get("duration_s")
        if r["success"] and isinstance(d, (int, float)) and math.isfinite(d):
            for s in (scene_key(r), ALL):
                acc[s][planner_label(r)].append(float(d))
    out = {}
    for s in _ordered(acc):
        out[s] = {}
        for p, v in acc[s].items():
            a = np.asarray(v)
            mean, lo, hi = _mean_interval(a)
            out[s][p] = {"n": int(a.size), "mean": mean, "median": round(float(np.median(a)), 4), "lo": lo, "hi": hi}
    return out


def _mean_interval(a: np.ndarray) -> tuple:
    """(mean, lo, hi) of ``a`` (N,), rounded to 1e-4: the mean -+ 1.96 standard errors (None, None for N < 2)."""
    if a.size < 2:
        return round(float(a.mean()), 4), None, None
    half = Z95 * a.std(ddof=1) / math.sqrt(a.size)
    return round(float(a.mean()), 4), round(float(a.mean() - half), 4), round(float(a.mean() + half), 4)


def _apart(a: dict, b: dict) -> bool:
    """Two 95 % intervals that do not overlap."""
    if a.get("lo") is None or b.get("lo") is None:
        return False
    return a["hi"] < b["lo"] or b["hi"] < a["lo"]


def _differences(success: dict, durations: dict) -> list[dict]:
    out = []
    for metric, table in (("success", success), ("duration_s", durations)):
        for s, by_p in table.items():
            for p, q in combinations(sorted(by_p), 2):
                if _apart(by_p[p], by_p[q]):
                    value = "rate" if metric == "success" else "mean"
                    out.append({"scene": s, "metric": metric, "planners": [p, q],
                                p: [by_p[p][value], by_p[p]["lo"], by_p[p]["hi"]],
                                q: [by_p[q][value], by_p[q]["lo"], by_p[q]["hi"]]})
    return out


def _task_key(r: dict) -> tuple:
    """What a run is apart from its planner: scene case, place, payload, margins, torque limit, repetition."""
    return (r.get("scene_sha"), r.get("place"), float(r["payload_kg"]), r["margins"], float(r["tau_limit_nm"]),
            int(r["repetition"]))


def _paired(records) -> list[dict]:
    """Every pair of planners on the same tasks (common random numbers: same scene case, payload, OMPL
    seed): the success discordances and the mean paired difference of the retimed durations with its
    95 % interval (mean +- 1.96 standard errors of the differences); ``differs``: the interval excludes 0."""
    by_task: dict = defaultdict(dict)
    for r in records:
        by_task[(scene_key(r), _task_key(r))][planner_label(r)] = r
    planners = sorted({planner_label(r) for r in records})
    out = []
    for s in _ordered({scene_key(r) for r in records} | {ALL}):
        for p, q in combinations(planners, 2):
            pairs = [(t[p], t[q]) for (sk, _), t in by_task.items() if (s == ALL or sk == s) and p in t and q in t]
            if not pairs:
                continue
            only_p = sum(a["success"] and not b["success"] for a, b in pairs)
            only_q = sum(b["success"] and not a["success"] for a, b in pairs)
            d = np.array([a["duration_s"] - b["duration_s"] for a, b in pairs if a["success"] and b["success"]])
            row = {"scene": s, "planners": [p, q], "tasks": len(pairs), f"only_{p}_ok": int(only_p),
                   f"only_{q}_ok": int(only_q), "both_ok": int(d.size), "duration_diff_s": None, "lo": None,
                   "hi": None, "differs": False}
            if d.size >= 2:
                row["duration_diff_s"], row["lo"], row["hi"] = _mean_interval(d)
                row["differs"] = bool(row["lo"] > 0 or row["hi"] < 0)
            out.append(row)
    return out


def _straight(records) -> dict:
    acc: dict = defaultdict(lambda: [0, 0])
    for r in records:
        n, k = r.get("n_motion_phases"), r.get("n_straight_invalid")
        if not (isinstance(n, (int, float)) and math.isfinite(n) and n > 0):
            continue
        for s in (scene_key(r), ALL):
            acc[s][0] += int(k)
            acc[s][1] += int(n)
    out = {}
    for s in _ordered(acc):
        k, n = acc[s]
        lo, hi = wilson_interval(k, n)
        out[s] = {"invalid": k, "phases": n, "fraction": round(k / n, 4), "lo": round(lo, 4), "hi": round(hi, 4)}
    return out


def phase_times(records) -> dict:
    """{scene: {planner: [plan time of each planned motion phase [s]]}} (``ALL`` too)."""
    acc: dict = defaultdict(lambda: defaultdict(list))
    for r in records:
        text = r.get("phase_plan_s")
        if not isinstance(text, str) or not text:
            continue
        try:
            times = list(json.loads(text).values())
        except (ValueError, AttributeError):
            continue
        for s in (scene_key(r), ALL):
            acc[s][planner_label(r)].extend(float(t) for t in times)
    return acc


def _phase_ms(records) -> dict:
    acc = phase_times(records)
    out = {}
    for s in _ordered(acc):
        out[s] = {p: {"n": len(v), "median": round(float(np.median(v)) * 1e3, 3),
                      "p95": round(float(np.percentile(v, 95)) * 1e3, 3)} for p, v in acc[s].items() if v}
    return out


def scene_report(records) -> dict:
    """The report of the scene runs among ``records`` (see the module docstring); {} without any."""
    records = [r for r in records if has_scene(r)]
    if not records:
        return {}
    success, durations = _success(records), _durations(records)
    return {"n_runs": len(records), "success": success, "duration_s": durations,
            "differences": _differences(success, durations), "paired": _paired(records),
            "straight_invalid": _straight(records), "phase_plan_ms": _phase_ms(records)}


def format_report(rep: dict) -> str:
    """The report as text lines (what ``torso bench`` prints for a sweep with scenes)."""
    if not rep:
        return "scenes: no scene runs on disk"
    lines = ["success by scene and planner (95 % Wilson interval):"]
    for s, by_p in rep["success"].items():
        cells = [f"{p} {v['ok']}/{v['n']} [{v['lo']:.2f}, {v['hi']:.2f}]" for p, v in by_p.items()]
        lines.append(f"  {s}: " + "; ".join(cells))
    lines.append("retimed duration of the successful tasks [s], mean [95 % interval]:")
    for s, by_p in rep["duration_s"].items():
        cells = [f"{p} {v['mean']:.3f}" + (f" [{v['lo']:.3f}, {v['hi']:.3f}]" if v["lo"] is not None else "")
                 + f" (n={v['n']})" for p, v in by_p.items()]
        lines.append(f"  {s}: " + "; ".join(cells))
    diffs = rep["differences"]
    if diffs:
        lines.append("planners that differ beyond their 95 % intervals:")
        for d in diffs:
            p, q = d["planners"]
            lines.append(f"  {d['scene']} {d['metric']}: {p} {d[p][0]:.3f} [{d[p][1]:.3f}, {d[p][2]:.3f}] vs "
                         f"{q} {d[q][0]:.3f} [{d[q][1]:.3f}, {d[q][2]:.3f}]")
    else:
        lines.append("no two planners differ beyond their 95 % intervals")
    lines.append("paired by task (same scene case, payload and OMPL seed): success only by one planner, and the "
                 "mean duration difference of the tasks both solved [s] with its 95 % interval:")
    for d in rep["paired"]:
        p, q = d["planners"]
        diff = ("-" if d["duration_diff_s"] is None else
                f"{d['duration_diff_s']:+.3f} [{d['lo']:+.3f}, {d['hi']:+.3f}]" + (" *" if d["differs"] else ""))
        lines.append(f"  {d['scene']}: {p} - {q}: only {p} {d[f'only_{p}_ok']}, only {q} {d[f'only_{q}_ok']} of "
                     f"{d['tasks']}; duration {diff} (n={d['both_ok']})")
    lines.append("motion phases with an invalid straight edge:")
    for s, v in rep["straight_invalid"].items():
        lines.append(f"  {s}: {v['invalid']}/{v['phases']} = {v['fraction']:.2f} [{v['lo']:.2f}, {v['hi']:.2f}]")
    lines.append("plan time per motion phase [ms] (median / p95):")
    for s, by_p in rep["phase_plan_ms"].items():
        lines.append(f"  {s}: " + "; ".join(f"{p} {v['median']:.1f} / {v['p95']:.1f} (n={v['n']})"
                                            for p, v in by_p.items()))
    return "\n".join(lines)


__all__ = ["scene_report", "format_report", "phase_times", "scene_key", "has_scene", "ALL"]
