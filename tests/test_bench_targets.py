"""benchmarks.targets is the one home of the performance targets: complete, well-formed, and the
reports (planner, throughput, summary) take their limits and comparisons from it."""
from __future__ import annotations

import json
import math

import pytest

from benchmarks import summary, targets
from benchmarks.targets import COMPARISONS, TARGETS, Baseline, Target, lookup, target, targets_of, verdicts

BENCHMARKS = {"commits", "feasibility", "planner", "throughput", "execution", "capability", "robust", "sweep", "collision", "scene_lift",
              "scene_plan", "rate_optimal", "startup"}


def test_every_target_is_complete():
    assert len({t.name for t in TARGETS}) == len(TARGETS)
    for t in TARGETS:
        assert t.benchmark in BENCHMARKS and t.key and t.unit and t.description
        assert t.comparison in COMPARISONS and math.isfinite(t.limit) and t.limit > 0
        assert t.source == "project goal"
        assert t.baseline is None or (t.baseline.key and t.baseline.name)
    assert {t.benchmark for t in TARGETS} == BENCHMARKS
    with pytest.raises(ValueError, match="comparison"):
        Target("x", "planner", "a", 1.0, "ms", "=~", "x")
    with pytest.raises(KeyError, match="no target 'nope'"):
        target("nope")


def test_passes_lookup_and_verdict():
    lo = Target("t", "planner", "a.b", 5.0, "ms", "<=", "d", cpu_key="a.cpu",
                baseline=Baseline("a.base", "the baseline"))
    hi = Target("u", "throughput", "x_{jobs}.v", 40.0, "plans/s", ">=", "d")
    assert lo.passes(5.0) is True and lo.passes(5.0001) is False and lo.passes(-1.0) is True
    assert hi.passes(40.0) is True and hi.passes(39.9) is False
    for t in (lo, hi):
        assert t.passes(math.nan) is None and t.passes(None) is None
        assert t.passes(math.inf) is False and t.passes(-math.inf) is False
    res = {"jobs": 2, "a": {"b": 4, "cpu": math.nan, "base": 8.0}, "x_2": {"v": 41.0}}
    assert lookup(res, "a.b") == 4.0 and math.isnan(lookup(res, "a.missing")) and math.isnan(lookup(res, "a"))
    assert hi.value(res) == 41.0 and math.isnan(hi.value({"x_2": {"v": 1.0}}))   # no {jobs} to fill in
    assert lo.baseline_value(res) == 8.0 and math.isnan(hi.baseline_value(res))
    v = lo.verdict(res)
    assert list(v) == ["value", "limit", "unit", "description", "pass", "cpu_value", "cpu_pass"]
    assert v["value"] == 4.0 and v["pass"] is True and math.isnan(v["cpu_value"]) and v["cpu_pass"] is None
    assert lo.verdict({})["pass"] is False                          # a missing figure is not a pass
    assert lo.statement() == "<= 5 ms"


def test_planner_verdicts_keep_their_format():
    names = [t.name for t in targets_of("planner")]
    assert names == ["plan_lift_median", "plan_ompl_median", "plan_ompl_solve_median", "retime_200",
                     "retime_phase_median", "end_to_end_median", "interactive_lift_median",
                     "interactive_retime_phase_median", "duration_vs_fine_median", "duration_vs_fine_max"]
    res = {"lift": {"total_ms": {"median": 60.0}, "cpu_ms": {"median": 40.0}}}
    v = verdicts("planner", res)["end_to_end_median"]
    assert (v["value"], v["limit"], v["pass"], v["cpu_value"], v["cpu_pass"]) == (60.0, 50.0, False, 40.0, True)
    res = {"lift": {"total_ms": {"median": 30.0}, "cpu_ms": {"median": 11.0}}}
    both = verdicts("planner", res)
    assert both["end_to_end_median"]["pass"] and not both["interactive_lift_median"]["pass"]   # the same figure
    assert both["interactive_lift_median"]["cpu_pass"] is True                                     # 11 <= 12 ms


def test_throughput_uses_the_target():
    from benchmarks import bench_throughput
    assert bench_throughput.TARGET is target("sweep_plans_per_s")
    res = {"jobs": 2, "n_runs": 10, "n_ok": 5, "cpu_count": 2, "loadavg_start": (0.0, 0.0, 0.0),
           "serial_in_process": {"wall_s": 1.0, "plans_per_s": 10.0, "n_ok": 5, "ok_plans_per_s": 5.0},
           "executor_1_worker": {"wall_s": 1.0, "plans_per_s": 10.0, "n_ok": 5, "ok_plans_per_s": 5.0},
           "executor_2_workers": {"wall_s": 0.5, "plans_per_s": 20.0, "n_ok": 5, "ok_plans_per_s": 10.0},
           "speedup_all_cores_vs_1_worker": 2.0, "target_plans_per_s": 40.0, "pass": False}
    assert bench_throughput.table(res).endswith("target >= 40 plans/s: MISS")


def test_summary_rows_take_limits_and_baselines_from_targets(tmp_path):
    for row in summary.ROWS:
        if row.target is not None:
            assert target(row.target).benchmark == row.benchmark
    (tmp_path / "planner.json").write_text(json.dumps({
        "lift": {"total_ms": {"median": 30.0, "p95": 45.0}},
        "toppra": {"by_gridpoints": {"200": {"median_ms": 4.0}, "800": {"median_ms": 12.0}}},
    }))
    res = summary.collect(tmp_path)
    assert res["missing"] == ["feasibility", "throughput"]
    rows = {r["figure"]: r for r in res["rows"]}
    e2e = rows["lift end to end, median"]
    assert (e2e["value"], e2e["target"], e2e["pass"]) == (30.0, target("end_to_end_median").limit, True)
    rt = rows["retime at 200 gridpoints (reference phase)"]
    assert (rt["baseline"], rt["baseline_name"], rt["ratio"]) == (12.0, "800 gridpoints", 3.0)
    p95 = rows["lift end to end, p95"]
    assert p95["target"] is None and p95["pass"] is None
    assert rows["plan per phase, OMPL RRTConnect forced, median"]["pass"] is None   # not measured: no verdict
    md = summary.markdown(res)
    assert "Not run: feasibility, throughput" in md and md.count("PASS") == 2      # end to end, retime


STILL_STATING_A_TARGET: dict = {}
"""Modules that still hold their own copy of a target, to be switched to benchmarks.targets."""


def test_no_other_module_states_a_target():
    """The numbers of the targets appear in benchmarks/ only in targets.py (bench_feasibility is not
    judged by a target of its own)."""
    import re
    from pathlib import Path
    root = Path(targets.__file__).parent
    found = set()
    for f in sorted(root.rglob("*.py")):
        if f.name == "targets.py":
            continue
        if re.search(r"TARGET\w*\s*=\s*(?:[-0-9.(]|[{\[]\s*[-0-9.])|\btarget\s*=\s*[-0-9.]", f.read_text()):
            found.add(f.name)
    assert not found, found
    assert target("execution_wall_4s").limit == 2.0
    assert [target(f"{n}_static").limit for n in ("fixed_cost_us", "first_call_ns_from_1000", "first_call_ns_1e6")] \
        == [5.0, 30.0, 10.0]
