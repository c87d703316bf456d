"""benchmarks.bench_objective --retime lift: the per-task durations are the lift task's own (solve_lift,
robust, torque-rate limited, split at corners), and the paired change is the mean relative difference
over the tasks both configurations solved. Real planning (RRTConnect: deterministic for a seed)."""
from __future__ import annotations

import math

import numpy as np
import pytest

from benchmarks.bench_objective import FEASIBILITY_LIMIT_S, PAYLOAD_KG, _paired, run_lift_tasks, summarise
from torso_planner.tasks.lift import LiftTask, solve_lift
from torso_planner.world.families import generate


def test_lift_mode_reports_the_lift_tasks_own_durations():
    cfgs = [("RRTConnect", None)]
    tasks = run_lift_tasks(2, 0.02, 0.2, cfgs, families=(("in-bin", None),))
    rows = tasks["in-bin"]["configs"]["RRTConnect"]
    assert [r["seed"] for r in rows] == [0, 1]
    for r in rows:
        # an independent solve of the same task: the same phases and durations
        res = solve_lift(LiftTask(scene=generate("in-bin", r["seed"], object_noise_m=0.02).as_dict(),
                                  planner="RRTConnect", seed=r["seed"], payload_kg=PAYLOAD_KG,
                                  time_limit_s=FEASIBILITY_LIMIT_S))
        assert r["ok"] == (res.status.value == "ok") and r["ok"]
        by_name = {p.name: p for p in res.phases}
        plan = {p.name: p for p in res.scene_plan.phases}
        assert [ph["name"] for ph in r["phases"]] == [n for n, p in plan.items() if p.plan is not None]
        for ph in r["phases"]:
            assert ph["retimed_s"] == pytest.approx(by_name[ph["name"]].duration_s, rel=1e-9)
            assert ph["direct"] == bool(plan[ph["name"]].plan.direct)
            assert ph["vertices"] == len(plan[ph["name"]].path) and ph["turns_over_2deg"] >= 0
            assert ph["post"] == plan[ph["name"]].plan.post
        omp = [ph["retimed_s"] for ph in r["phases"] if not ph["direct"]]
        assert omp and r["planned_retimed_s"] == pytest.approx(sum(omp))
        assert r["task_duration_s"] == pytest.approx(res.duration_s, rel=1e-9)
        # retimed_s: the planned phases (direct or OMPL); the task adds the vertical edges and the dwell
        assert r["retimed_s"] == pytest.approx(sum(by_name[n].duration_s for n, p in plan.items()
                                                   if p.plan is not None), rel=1e-9)
        assert r["task_duration_s"] == pytest.approx(sum(p.duration_s for p in res.phases), rel=1e-9)
        assert r["task_duration_s"] > r["retimed_s"] + res.task.grasp_dwell_s
    s = summarise(tasks, cfgs)
    row = s["families"]["in-bin"]["configs"]["RRTConnect"]
    assert row["success"] == 2 and row["planned_retimed_s"][0] == pytest.approx(
        np.mean([r["planned_retimed_s"] for r in rows]))
    assert row["smoothed"] == sum(ph["post"] == "smoothed" for r in rows for ph in r["phases"] if not ph["direct"])


def test_paired_change_is_relative_over_the_tasks_both_solved():
    a = [{"planned_retimed_s": v} for v in (1.1, 2.2, math.nan, 3.3)]
    b = [{"planned_retimed_s": v} for v in (1.0, 2.0, 1.0, 3.0)]
    m, lo, hi, n = _paired(a, b, np.random.default_rng(0))
    assert n == 3 and m == pytest.approx(10.0) and lo == pytest.approx(10.0) and hi == pytest.approx(10.0)
    a2 = [{"planned_retimed_s": v} for v in (0.9, 2.2, 3.0)]
    m, lo, hi, n = _paired(a2, b[:2] + b[3:], np.random.default_rng(0))
    assert n == 3 and m == pytest.approx(0.0) and lo < 0.0 < hi
