"""Smoke test of the planner benchmark: a tiny run has the documented structure and sane figures.

No timing assertions (the machine is shared): only structure, finiteness and positivity, plus
properties that would be false if the benchmark measured the wrong thing (counts agree with the
sizes asked for, the checkers agree with the batch paths, the tasks follow their documented mix).
"""
from __future__ import annotations

import json
import math

import pytest

from benchmarks import bench_planner as bp
from benchmarks import bench_tasks
from benchmarks.planner_report import table
from benchmarks.targets import targets_of
from torso_planner.tasks.lift import LiftTask, solve_lift

RANGES = {0.0: (0.15, 0.97), 10.0: (0.28, 0.67)}


SEED = 1
"""Base seed of the smoke run: its 20 kg task (0.395 m) is inside the part of HEAVY_RANGE_M that the
default robust retiming (payload +-10 %) can lift; seed 0 draws 0.358 m, which it cannot."""


@pytest.fixture(scope="module")
def result():
    return bp.run(3, seed=SEED, n_states=2000, n_segments=300, gridpoints=(100, 200), retime_repeats=1, profile_calls=1)


def _positive_finite(x) -> bool:
    return isinstance(x, (int, float)) and math.isfinite(x) and x > 0


def test_tasks_follow_the_documented_mix():
    tasks = bench_tasks.make_tasks(20, 0, RANGES)
    assert [t.seed for t in tasks] == list(range(20))
    for t in tasks:
        if t.seed % 10 == 2:
            assert (t.payload_kg, t.margins) == (20.0, "none")
            assert bench_tasks.HEAVY_RANGE_M[0] <= t.object_distance_m <= bench_tasks.HEAVY_RANGE_M[1]
        else:
            assert t.payload_kg == (0.0 if t.seed % 2 == 0 else 10.0) and t.margins == "default"
            lo, hi = RANGES[t.payload_kg]
            assert lo + bench_tasks.RANGE_INSET_M <= t.object_distance_m <= hi - bench_tasks.RANGE_INSET_M
    assert [t.object_distance_m for t in bench_tasks.make_tasks(20, 0, RANGES)] == [t.object_distance_m for t in tasks]
    assert [t.object_distance_m for t in bench_tasks.make_tasks(20, 1, RANGES)] != [t.object_distance_m for t in tasks]


def test_feasible_range_ends_are_feasible_and_just_outside_is_not():
    lo, hi = bench_tasks.feasible_range_m(10.0, tol_m=0.01)
    assert 0.2 < lo < 0.5 < hi < 0.8                      # docs/model.md §3: about 0.25-0.75 m without margins
    for d, expect in ((lo, True), (hi, True), (lo - 0.011, False), (hi + 0.011, False)):
        assert solve_lift(LiftTask(object_distance_m=d, payload_kg=10.0)).grasp.feasible is expect


def test_structure_and_finite_positive_figures(result):
    lift = result["lift"]
    assert lift["n_tasks"] == 3 and lift["n_ok"] == 3 and lift["statuses"] == {"ok": 3}
    assert lift["payload_counts"] == {"0.0": 1, "10.0": 1, "20.0": 1}
    for key in ("total_ms", "wall_ms", "cpu_ms", "grasp_ms", "plan_ms", "retime_ms", "verify_ms"):
        s = lift[key]
        assert s["n"] == 3 and _positive_finite(s["median"]) and s["median"] <= s["p95"] <= s["max"] + 1e-12
    # the parts of a lift take less than the whole
    for t in lift["tasks"]:
        tm = t["timings"]
        assert tm["grasp_s"] + tm["plan_s"] + tm["retime_s"] + tm["verify_s"] <= tm["total_s"] <= t["wall_s"]
    for name in ("approach", "lift"):
        ph = lift["phases"][name]
        assert ph["plan_ms"]["n"] == 3 and _positive_finite(ph["retime_ms"]["median"])
        assert 0.0 <= ph["direct_fraction"] <= 1.0
    ompl = result["ompl"]
    assert ompl["n_problems"] == 6 and ompl["n_ok"] == 6
    assert all(_positive_finite(ompl[k]["median"]) for k in ("ompl_total_ms", "ompl_solve_ms", "ompl_setup_ms"))
    assert ompl["validity_checks"]["min"] >= 2                 # OMPL was really called (start and goal at least)
    assert not any(p["direct"] for p in ompl["problems"])


def test_checkers_agree_and_count_every_call(result):
    v = result["validity"]
    assert v["n_states"] == 2000 and v["checker_calls_counted"] == 2000
    assert v["mismatches_ompl_vs_batch"] == 0 and v["mismatches_xz_vs_batch"] == 0
    assert 0.0 < v["valid_fraction"] < 1.0
    for k in ("ompl_isValid", "valid_xz_loop", "batch_valid"):
        assert _positive_finite(v[k]["per_s"]) and _positive_finite(v[k]["us_per_state"])
        assert v[k]["per_s"] * v[k]["wall_s"] == pytest.approx(2000)
    s = result["segments"]
    assert s["n_segments"] == 300 and s["motion_validator_calls_counted"] == 300
    assert s["mismatches_py_vs_batch"] == 0 and s["mismatches_ompl_vs_batch"] == 0
    assert 0.0 < s["valid_fraction"] < 1.0
    assert all(_positive_finite(s[k]["per_s"]) for k in ("valid_xz_segment", "ompl_checkMotion", "valid_batch"))


def test_toppra_and_targets(result):
    t = result["toppra"]
    assert set(t["by_gridpoints"]) == {"100", "200"}
    assert all(_positive_finite(v["median_ms"]) and _positive_finite(v["duration_s"]) for v in t["by_gridpoints"].values())
    assert t["fine_gridpoints"] == 4 * t["gridpoints"] == 800
    d = t["duration_diff_pct"]
    assert d["n"] == 6 and all(math.isfinite(d[k]) for k in ("median", "max", "min"))
    # the finer grid is at least as fast as the coarse one, up to rounding (TOPP-RA is conservative)
    assert d["min"] > -0.1
    assert set(result["targets"]) == {t.name for t in targets_of("planner")}
    for tg in result["targets"].values():
        assert math.isfinite(tg["value"]) and tg["pass"] == (tg["value"] <= tg["limit"])
    assert len(result["profile"]["top_cumulative"]) == 15
    assert "solve_lift" in result["profile"]["top_cumulative"][0]["function"]
    assert len(result["loadavg_start"]) == 3 and result["elapsed_cpu_s"] > 0


def test_report_and_files(result, tmp_path):
    md = table(result)
    assert "## Targets" in md and md.count("PASS") + md.count("MISS") == len(targets_of("planner"))
    json.loads(json.dumps(result, default=str))


def test_main_writes_json_and_markdown(tmp_path, capsys):
    rc = bp.main(["--out", str(tmp_path), "--tasks", "1", "--states", "200", "--segments", "50", "--repeats", "1",
                  "--no-profile"])
    assert rc == 0
    data = json.loads((tmp_path / "planner.json").read_text())
    assert data["n_tasks"] == 1 and "profile" not in data
    assert (tmp_path / "planner.md").read_text().startswith("# Planner benchmark")
    assert "wrote" in capsys.readouterr().out


def test_bad_sizes_are_rejected():
    with pytest.raises(ValueError, match="n_tasks must be an integer >= 1, got 0"):
        bp.run(0)
