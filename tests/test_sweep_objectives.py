"""Sweep spec key ``objectives``: optimizing planners once per objective, feasibility planners once without
one; run ids of specs (and runs) without an objective unchanged; records, CSV, OMPL logs / DB and the scene
report grouped by planner and objective ("BITstar/duration"). A real tiny sweep in worker children."""
from __future__ import annotations

import csv
import json
import math
import sqlite3
import subprocess
import sys

import pytest

from torso_planner.sweep.engine import SweepSpec, load_spec
from torso_planner.sweep.run_spec import run_id_of
from torso_planner.sweep.records import PARAM_FIELDS, planner_label
from torso_planner.sweep.scene_report import scene_report
from torso_planner.sweep.store import SweepStore
from torso_planner.errors import InvalidInputError
from torso_planner.tasks.lift import LiftTask

CLI = [sys.executable, "-m", "torso_planner.sweep.cli"]
FAM = [{"name": "in-bin", "seeds": 2, "params": {"object_noise_m": 0.02}}]


def _spec(**kw):
    d = dict(name="obj", payloads_kg=[10.0], planners=["RRTConnect", "BITstar"], families=FAM)
    d.update(kw)
    return SweepSpec(**d)


# ------------------------------------------------------------------------------------------ spec
def test_objectives_cross_the_optimizing_planners_only_and_leave_other_ids_alone():
    plain, spec = _spec(), _spec(objectives=["length", "duration"])
    assert plain.objectives == () and spec.objectives == ("length", "duration")
    assert spec.planner_objectives() == (("RRTConnect", None), ("BITstar", "length"), ("BITstar", "duration"))
    runs = spec.runs()
    assert len(runs) == 3 * 2 and len({r.run_id for r in runs}) == 6
    got = {(r.task["planner"], r.task.get("objective"), r.draw) for r in runs}
    assert got == {(p, o, k) for p, o in spec.planner_objectives() for k in range(2)}
    # the feasibility planner's runs are the runs of the spec without objectives (same ids, same tasks)
    old = {r.run_id: r for r in plain.runs()}
    for r in runs:
        if r.task["planner"] == "RRTConnect":
            assert r.run_id in old and old[r.run_id].task == r.task and "objective" not in r.task
        else:
            assert r.run_id not in old
            # the id hashes the objective: the same task without it is another run
            ident = {"task": {k: v for k, v in r.task.items() if k not in ("scene", "place")},
                     "scene": {"sha": r.scene["sha"], "place": r.scene["place"]}}
            assert r.run_id == run_id_of(ident) and ident["task"]["objective"] == r.task["objective"]
            assert LiftTask.from_dict(r.task).objective == r.task["objective"]
    # seeds are shared by every planner / objective (common random numbers)
    seeds = {(r.task["planner"], r.task.get("objective"), r.draw): r.task["seed"] for r in runs}
    assert len({v for (p, o, k), v in seeds.items() if k == 0}) == 1
    # the hash of a spec without objectives is as before; with them it differs; both round-trip
    assert spec.spec_hash() != plain.spec_hash()
    for s in (plain, spec):
        again = SweepSpec.from_dict(json.loads(json.dumps(s.to_dict())))
        assert again == s and again.spec_hash() == s.spec_hash()
        assert [r.run_id for r in again.runs()] == [r.run_id for r in s.runs()]


@pytest.mark.parametrize("kw, message", [
    (dict(objectives=["speed"]), r"^objectives: unknown objective 'speed'; choose from duration, length$"),
    (dict(objectives=["length", "length"]), r"objectives: has duplicates"),
    (dict(objectives=3), r"objectives: expected a list of objective names"),
    (dict(objectives=["length"], planners=["RRTConnect", "KPIECE1"]),
     r"objectives: planners RRTConnect, KPIECE1 are feasibility planners.*add an optimizing planner: .*BITstar"),
    (dict(objectives=["duration"], planners=["AORRTC"]), r"objectives: \"duration\" with planner AORRTC: AORRTC never"),
    (dict(objectives=["length"], families=()), r"objectives: .*used when planning in a scene"),
])
def test_bad_objectives_are_refused_naming_the_key(kw, message):
    with pytest.raises(InvalidInputError, match=message):
        _spec(**kw)


def test_aorrtc_takes_the_length_objective():
    spec = _spec(planners=["AORRTC"], objectives=["length"])
    assert spec.planner_objectives() == (("AORRTC", "length"),)


def test_shipped_objectives_spec():
    spec = load_spec("scenes-objectives")
    assert spec.objectives == ("length", "duration")
    pairs = spec.planner_objectives()
    assert sum(o is None for _, o in pairs) >= 1 and sum(o == "duration" for _, o in pairs) >= 1
    assert {c.family for c in spec.scene_cases()} == {"in-bin", "under-table", "place-shelf", "place-table"}
    assert len(spec.runs()) == len({r.run_id for r in spec.runs()})


# ------------------------------------------------------------------------------------------ report
def test_report_groups_by_planner_and_objective():
    def rec(planner, objective, task, ok, d):
        return {"scene": "in-bin", "place": "", "scene_sha": f"s{task}", "payload_kg": 10.0, "margins": "default",
                "tau_limit_nm": 230.0, "repetition": 0, "planner": planner, "objective": objective, "success": ok,
                "duration_s": d if ok else math.nan, "n_motion_phases": 2, "n_straight_invalid": 1,
                "phase_plan_s": "{}"}
    recs = ([rec("BITstar", "length", k, True, 2.0 + k) for k in range(6)]
            + [rec("BITstar", "duration", k, True, 2.5 + k) for k in range(6)]
            + [rec("RRTConnect", "", k, k < 3, 2.2 + k) for k in range(6)])
    recs.append({**rec("RRTConnect", "", 9, True, 1.0), "objective": math.nan})   # an old record: no objective
    assert planner_label(recs[0]) == "BITstar/length" and planner_label(recs[-1]) == "RRTConnect"
    rep = scene_report(recs)
    assert set(rep["success"]["in-bin"]) == {"BITstar/length", "BITstar/duration", "RRTConnect"}
    assert rep["success"]["in-bin"]["RRTConnect"]["n"] == 7
    d = next(p for p in rep["paired"] if p["scene"] == "in-bin" and p["planners"] == ["BITstar/duration",
                                                                                         "BITstar/length"])
    assert d["both_ok"] == 6 and d["duration_diff_s"] == pytest.approx(0.5) and d["differs"]


# ------------------------------------------------------------------------------------------ end to end
TINY = """
[sweep]
name = "tiny-objectives"
payloads_kg = [10.0]
planners = ["RRTConnect", "BITstar"]
objectives = ["length", "duration"]
scenes = ["in-bin"]
time_limit_s = 0.2
"""


def test_tiny_sweep_with_objectives_records_csv_logs_and_report(tmp_path):
    spec_path = tmp_path / "tiny.toml"
    spec_path.write_text(TINY)
    out = tmp_path / "out"
    proc = subprocess.run(CLI + [str(spec_path), "--out", str(out), "--jobs", "2", "--no-progress", "--json",
                                 "--no-plots"], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-3000:]
    summary = json.loads(proc.stdout.strip().splitlines()[-1])
    spec = load_spec(spec_path)
    runs = spec.runs()
    records = SweepStore(out, read_only=True).records(runs)
    assert "objective" in PARAM_FIELDS and len(records) == 3
    by_id = {r.run_id: r for r in runs}
    assert {(r["planner"], r["objective"]) for r in records} == {("RRTConnect", ""), ("BITstar", "length"),
                                                                 ("BITstar", "duration")}
    for r in records:                                   # the record's objective is its task's
        assert r["objective"] == (by_id[r["run_id"]].task.get("objective") or "")
    assert sum(r["success"] for r in records) >= 2, [r["reason"] for r in records]
    with open(out / "runs.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert {(row["planner"], row["objective"]) for row in rows} == {(r["planner"], r["objective"]) for r in records}
    # the scene report (what the CLI summary carries) groups by planner / objective
    rep = summary["scenes"]
    assert rep == json.loads(json.dumps(scene_report(records)))
    assert set(rep["success"]["in-bin"]) == {"RRTConnect", "BITstar/length", "BITstar/duration"}
    assert {tuple(p["planners"]) for p in rep["paired"] if p["scene"] == "in-bin"} == {
        ("BITstar/duration", "BITstar/length"), ("BITstar/duration", "RRTConnect"), ("BITstar/length", "RRTConnect")}
    # OMPL log -> OMPL's own database: one planner per planner / objective, the objective as run and
    # experiment property
    con = sqlite3.connect(summary["files"]["db"])
    got = con.execute("SELECT p.name, r.objective, r.run_id FROM runs r JOIN plannerConfigs p "
                      "ON r.plannerid = p.id").fetchall()
    assert sorted(g[:2] for g in got) == [("BITstar/duration", "duration"), ("BITstar/length", "length"),
                                          ("RRTConnect", "-")]
    assert con.execute("SELECT objectives FROM experiments").fetchall() == [("length,duration",)]


def test_a_failed_scene_plan_records_the_phase_that_failed():
    """A carry the planner does not find in time is recorded as failing in "carry" (not "start")."""
    from torso_planner.sweep.records import record_of
    from torso_planner.sweep.worker import solve_run
    spec = SweepSpec(name="fail", payloads_kg=[10.0], planners=["RRTstar"], objectives=["duration"],
                     time_limit_s=0.001, families=[{"name": "place-shelf", "seeds": 1}])
    run = spec.runs()[0]
    res = solve_run(run)
    assert not res.ok and res.scene_plan is not None and not res.scene_plan.ok
    failed = res.scene_plan.phases[-1]
    assert failed.status is res.status and str(res.reason).startswith(failed.name)
    rec = record_of(run, res, 0.0)
    assert rec["failed_phase"] == failed.name and rec["failed_phase"] != "start"
    assert rec["objective"] == "duration" and planner_label(rec) == "RRTstar/duration"


def test_objectives_flag_overrides_the_spec_and_errors_name_the_flag(capsys):
    from torso_planner.sweep.cli import main as sweep_main
    args = ["scenes-small", "--planners", "RRTConnect,BITstar", "--dry-run", "--out", "/nonexistent/never-made"]
    assert sweep_main(args) == 0
    without = capsys.readouterr().out
    assert sweep_main(args + ["--objectives", "length,duration"]) == 0
    with_both = capsys.readouterr().out
    n = lambda text: int(text.split(" runs")[0].split()[-1])        # noqa: E731 -- "sweep NAME: N runs, ..."
    assert n(with_both) == n(without) + n(without) // 2              # BITstar's half of the runs doubles
    assert sweep_main(args + ["--objectives", "speed"]) == 2
    err = capsys.readouterr().err
    assert "--objectives: unknown objective 'speed'; choose from duration, length" in err
