"""benchmarks.bench_scene_plan: the sweep's scene cases, every planned motion phase timed once (wall
and CPU, inside the phase's own time), the breakdown adding up, and the targets judged on the worst planner."""
from __future__ import annotations

import math

import pytest

from benchmarks import bench_scene_plan as bench
from benchmarks.targets import targets_of


def test_cases_are_the_sweeps_family_grid():
    cases, limit = bench.scene_cases(bench.DEFAULT_SPEC, ("in-bin", "under-table"))
    labels = [c.label for c in cases]
    assert labels.count("in-bin") == 2 * 2 * 4 and labels.count("under-table") == 2 * 4   # grid x seeds
    assert limit == 1.0 and all(c.place == "" for c in cases)
    with pytest.raises(SystemExit, match="not in"):
        bench.scene_cases(bench.DEFAULT_SPEC, ("no-such-family",))


def test_phase_clock_times_each_motion_phase_inside_its_own_time():
    cases, limit = bench.scene_cases(bench.DEFAULT_SPEC, ("under-table",))
    with bench.PhaseClock() as clock:
        res = bench.plan_task(cases[0], 5.0, "RRTConnect", 0, limit)
        timed = clock.take()
    import torso_planner.tasks.scene_task as st
    assert st.plan_in_scene.__name__ == "plan_in_scene"            # restored on exit
    motion = [p for p in res.phases if p.plan is not None]
    assert res.ok and len(motion) == len(timed) == 2 and len(res.phases) == 3   # approach, lift-off, lift
    for t, p in zip(timed, motion):
        assert t["result"] is p.plan
        assert 0.0 < t["spline_wall_s"] < t["wall_s"] <= p.time_s
        assert t["wall_s"] >= p.plan.timings["total_s"]


def test_run_reports_every_planner_and_judges_the_worst():
    r = bench.run(families=("in-bin",), planners=("RRTConnect", "KPIECE1"), payloads=(5.0,), ompl_seeds=1)
    fam = r["families"]["in-bin"]
    for p in ("RRTConnect", "KPIECE1"):
        g = fam[p]
        assert g["tasks"] == 16 and 16 <= g["wall_ms"]["n"] <= 2 * 16          # a lift: approach and lift
        assert g["task_failures"] > 0 or g["wall_ms"]["n"] == 2 * 16
        assert g["wall_ms"]["median"] <= g["wall_ms"]["p95"] <= g["wall_ms"]["max"]
        assert math.isclose(sum(b["share"] for b in g["breakdown_ms"].values()), 1.0, rel_tol=1e-6)
    worst = fam["max_over_planners"]["wall_ms"]["p95"]
    assert worst == max(fam[p]["wall_ms"]["p95"] for p in ("RRTConnect", "KPIECE1"))
    v = r["targets"]["scene_plan_in_bin_p95"]
    assert v["value"] == worst and v["limit"] == 50.0
    assert math.isnan(r["targets"]["scene_plan_under_table_p95"]["value"])   # family not run: no figure
    assert {t.name for t in targets_of("scene_plan")} == set(r["targets"])
    assert "| in-bin | KPIECE1 |" in bench.markdown(r) and r["gc_full_collections"] >= 0
    assert fam["slowest"][0]["wall_ms"] == fam["RRTConnect" if fam["RRTConnect"]["wall_ms"]["max"] >= fam["KPIECE1"]["wall_ms"]["max"] else "KPIECE1"]["wall_ms"]["max"]
