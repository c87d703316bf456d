"""Benchmark sweeps end to end: spec -> runs, local pool, store/resume after kill -9, OMPL logs -> SQLite
with OMPL's own script, Dask LocalCluster == local, run timeouts and crashes recorded."""
from __future__ import annotations

import json
import math
import os
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import pytest

from torso_planner.sweep.engine import SweepSpec, load_spec
from torso_planner.sweep.run_spec import run_id_of
from torso_planner.sweep.spec_keys import parse_payloads
from torso_planner.sweep.plots import liftable_map, plot_all, wilson_interval
from torso_planner.sweep.local import run_local
from torso_planner.sweep.records import FIELDS, METRIC_FIELDS, PARAM_FIELDS
from torso_planner.sweep.store import SweepStore, read_csv
from torso_planner.sweep.worker import WorkerChild
from torso_planner.errors import InvalidInputError
from torso_planner.status import Status

DETERMINISTIC = PARAM_FIELDS + METRIC_FIELDS
CLI = [sys.executable, "-m", "torso_planner.sweep.cli"]


def _norm(rec: dict) -> dict:
    """Deterministic fields, NaN -> None so that equal records compare equal."""
    return {k: (None if isinstance(rec[k], float) and math.isnan(rec[k]) else rec[k]) for k in DETERMINISTIC}


def _table(records) -> list[dict]:
    return sorted((_norm(r) for r in records), key=lambda r: r["run_id"])


@pytest.fixture(scope="module")
def small_sweep(tmp_path_factory):
    """The shipped small sweep (3 payloads x 4 draws x 2 planners), uninterrupted, 2 local workers, via the CLI."""
    out = tmp_path_factory.mktemp("sweep_small")
    proc = subprocess.run(CLI + ["small", "--out", str(out), "--jobs", "2", "--no-progress", "--json"],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-3000:]
    summary = json.loads(proc.stdout.strip().splitlines()[-1])
    spec = load_spec("small")
    return out, spec, SweepStore(out).records(spec.runs()), summary


# ---------------------------------------------------------------- spec
def test_spec_runs_are_determined_by_parameters_and_seed():
    spec = load_spec("small")
    runs = spec.runs()
    assert len(runs) == 3 * 4 * 2
    assert len({r.run_id for r in runs}) == len(runs)
    assert [r.run_id for r in load_spec("small").runs()] == [r.run_id for r in runs]       # stable
    assert all(r.run_id == run_id_of(r.task) for r in runs)
    # paired draws: draw k is the same object position at every payload and planner
    pos = {}
    for r in runs:
        pos.setdefault(r.draw, set()).add((r.task["object_distance_m"], r.task["object_azimuth_deg"], r.task["seed"]))
    assert all(len(v) == 1 for v in pos.values()) and len(pos) == 4
    lo, hi = spec.distance_range_m
    assert all(lo <= r.task["object_distance_m"] <= hi for r in runs)
    other = {r.run_id for r in spec.with_overrides(seed=1).runs()}
    assert not other & {r.run_id for r in runs}
    default = load_spec("default")
    assert default.payloads_kg == tuple(2.5 * i for i in range(17))
    assert len(default.runs()) == 17 * 100 * 2


def test_spec_validation_messages(tmp_path):
    assert parse_payloads("0:40:2.5")[-1] == 40.0 and len(parse_payloads("0:40:2.5")) == 17
    assert parse_payloads("0,10") == (0.0, 10.0)
    with pytest.raises(InvalidInputError, match="unknown key.*payload_kg"):
        SweepSpec.from_dict({"payload_kg": [1.0]})
    with pytest.raises(InvalidInputError, match="planner"):
        SweepSpec(planners=("PRM",))
    with pytest.raises(InvalidInputError, match="margins.*'tight'"):
        SweepSpec(margins=("tight",))
    with pytest.raises(InvalidInputError, match="start:stop:step"):
        parse_payloads("0:40")
    bad = tmp_path / "bad.toml"
    bad.write_text("[sweep\n")
    with pytest.raises(InvalidInputError, match="not valid TOML"):
        SweepSpec.from_toml(bad)


def test_grid_positions(tmp_path):
    f = tmp_path / "g.toml"
    f.write_text('[sweep]\npayloads_kg = [5.0]\nplanners = ["RRTConnect"]\npositions = "grid"\n'
                 'distances_m = [0.3, 0.5]\nazimuths_deg = [0.0, 10.0, 0.0]\n')
    runs = SweepSpec.from_toml(f).runs()
    assert SweepSpec.from_toml(f).name == "g"
    # the repeated azimuth gives the same tasks and is run once
    assert sorted((r.task["object_distance_m"], r.task["object_azimuth_deg"]) for r in runs) == \
        [(0.3, 0.0), (0.3, 10.0), (0.5, 0.0), (0.5, 10.0)]


# ---------------------------------------------------------------- end to end
def test_small_sweep_end_to_end(small_sweep):
    out, spec, records, summary = small_sweep
    assert len(records) == 24 and summary["n_on_disk"] == 24
    rows = read_csv(out / "runs.csv")
    assert [r["run_id"] for r in rows] == [r.run_id for r in spec.runs()]
    assert list(rows[0]) == list(FIELDS)
    statuses = {s.value for s in Status}
    assert {r["status"] for r in records} <= statuses, "no run crashed or timed out"
    by_payload = {}
    for r in records:
        by_payload.setdefault(r["payload_kg"], []).append(bool(r["success"]))
        assert r["success"] == (r["status"] == "ok")
        if r["success"]:
            # a verified lift: positive duration, path clearance >= 0, torques within their limits
            assert r["duration_s"] > 0 and r["tcp_path_length_m"] > 0
            assert r["path_min_clearance_m"] >= 0 and r["grasp_clearance_m"] >= 0
            assert 0 < r["peak_tau2_ratio"] <= 1 and 0 < r["peak_tau3_ratio"] <= 1
            assert r["plan_s"] > 0 and r["total_s"] >= r["plan_s"] + r["retime_s"]
        else:
            assert r["reason"] and r["failed_phase"]
    rate = {p: sum(v) / len(v) for p, v in by_payload.items()}
    assert rate[0.0] >= rate[40.0]
    assert rate[0.0] > 0.5, rate            # the paper: light objects are easily picked up
    assert rate[40.0] == 0.0, rate          # nothing above about 25 kg
    for name in ("success_vs_payload", "plan_times", "duration_vs_payload", "workspace_map"):
        assert Path(summary["files"][name]).stat().st_size > 10_000


def test_ompl_logs_convert_with_ompl_script(small_sweep, tmp_path):
    out, spec, records, _ = small_sweep
    logs = sorted((out / "ompl").glob("*.log"))
    assert len(logs) == 3                           # one experiment per payload (one margin setting, one limit)
    db = tmp_path / "check.db"
    proc = subprocess.run([sys.executable, "-m", "ompl.ompl_benchmark_statistics", *map(str, logs), "-d", str(db)],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    con = sqlite3.connect(db)
    assert con.execute("SELECT COUNT(*) FROM runs").fetchone()[0] == 24
    assert con.execute("SELECT COUNT(*) FROM experiments").fetchone()[0] == 3
    assert sorted(n for (n,) in con.execute("SELECT name FROM plannerConfigs")) == ["KPIECE1", "RRTConnect"]
    got = {(p, k): (n, s) for p, k, n, s in con.execute(
        "SELECT e.payload_kg, c.name, COUNT(*), SUM(r.solved) FROM runs r JOIN experiments e ON r.experimentid = e.id "
        "JOIN plannerConfigs c ON c.id = r.plannerid GROUP BY e.payload_kg, c.name")}
    want = {}
    for r in records:
        n, s = want.get((r["payload_kg"], r["planner"]), (0, 0))
        want[(r["payload_kg"], r["planner"])] = (n + 1, s + bool(r["success"]))
    assert got == want
    # every metric arrives as a typed column; NaN -> NULL; the status enum decodes to the record's status
    by_id = {r["run_id"]: r for r in records}
    rows = con.execute("SELECT r.run_id, r.plan_time, r.trajectory_duration, r.validity_checks, en.description "
                       "FROM runs r JOIN enums en ON en.name = 'lift_status' AND en.value = r.lift_status").fetchall()
    assert len(rows) == 24
    for rid, plan_t, dur, checks, status in rows:
        rec = by_id[rid]
        assert status == rec["status"] and checks == rec["n_validity_checks"]
        if math.isnan(rec["plan_s"]):                # no plan (no grasp pose): NULL
            assert plan_t is None
        else:
            assert plan_t == pytest.approx(rec["plan_s"], rel=1e-12)
        assert (dur is None) == (not rec["success"])
    exp = con.execute("SELECT payload_kg, margins, tau_limit_nm, draws, master_seed FROM experiments "
                      "ORDER BY payload_kg").fetchall()
    assert exp == [(0.0, "default", 230.0, 4, 0), (10.0, "default", 230.0, 4, 0), (40.0, "default", 230.0, 4, 0)]
    assert con.execute("SELECT COUNT(*) FROM bestPlannerConfigsPerExperiment").fetchone()[0] == 6


def test_killed_sweep_resumes_to_the_same_table(small_sweep, tmp_path):
    _, spec, reference, _ = small_sweep
    out = tmp_path / "killed"
    cmd = CLI + ["small", "--out", str(out), "--no-progress", "--no-plots", "--no-logs"]
    jsonl = out / "runs.jsonl"
    proc = subprocess.Popen(cmd + ["--jobs", "1"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 120
    n = 0
    while time.monotonic() < deadline and proc.poll() is None:
        n = jsonl.read_bytes().count(b"\n") if jsonl.exists() else 0
        if n >= 3:
            break
        time.sleep(0.002)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    n_killed = jsonl.read_bytes().count(b"\n")
    assert 3 <= n_killed < 24, f"the kill came too late: {n_killed} runs were already done"
    first = SweepStore(out).records()
    res = subprocess.run(cmd + ["--jobs", "2", "--json"], capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr[-3000:]
    summary = json.loads(res.stdout.strip().splitlines()[-1])
    assert summary["session"]["n_skipped"] == len(first)
    assert summary["session"]["n_executed"] == 24 - len(first)
    lines = jsonl.read_text().splitlines()
    assert len(lines) == 24 and len({json.loads(x)["run_id"] for x in lines}) == 24     # none lost, none twice
    assert _table(SweepStore(out).records(spec.runs())) == _table(reference)


def test_store_repairs_a_torn_last_line(tmp_path, small_sweep):
    _, spec, reference, _ = small_sweep
    with SweepStore(tmp_path) as st:
        st.append(reference[0])
        st.append(reference[1])
    with open(tmp_path / "runs.jsonl", "a") as fh:
        fh.write('{"run_id": "abc", "succ')               # a write cut by kill -9
    st = SweepStore(tmp_path)
    assert st.done_ids() == {reference[0]["run_id"], reference[1]["run_id"]}
    st.append(reference[2])
    st.close()
    assert _table(SweepStore(tmp_path).records()) == _table(reference[:3])
    with pytest.raises(InvalidInputError, match="unknown field"):
        SweepStore(tmp_path / "x").append(dict(reference[3], colour="red"))


def test_dask_local_cluster_matches_local_pool(small_sweep, tmp_path):
    pytest.importorskip("distributed")
    from torso_planner.sweep.dask import run_dask

    _, spec, reference, _ = small_sweep
    runs = spec.runs()
    with SweepStore(tmp_path / "dask") as st:
        summary = run_dask(runs, st, scheduler="local", jobs=2, timeout_s=60.0)
    assert summary.n_executed == 24
    got = SweepStore(tmp_path / "dask").records(runs)
    assert _table(got) == _table(reference)
    assert len({r["worker"] for r in got}) >= 1


def test_run_timeout_and_crash_are_recorded(tmp_path):
    runs = SweepSpec(name="t", payloads_kg=[0.0], planners=["RRTConnect"], draws=2).runs()
    with SweepStore(tmp_path / "timeout") as st:
        summary = run_local(runs, st, jobs=1, timeout_s=1e-4)        # far shorter than any lift (>= 2 ms)
    recs = SweepStore(tmp_path / "timeout").records(runs)
    assert summary.statuses == {"run_timeout": 2} and [r["status"] for r in recs] == ["run_timeout"] * 2
    assert all("0.0001 s run timeout" in r["reason"] and not r["success"] for r in recs)
    # a worker that dies during a run (here: SIGKILL from outside) gives a 'crashed' record
    child = WorkerChild(stderr=subprocess.DEVNULL)
    try:
        child.send(runs[0])
        os.kill(child.proc.pid, signal.SIGKILL)
        rec = child.receive()
    finally:
        child.close()
    assert rec["status"] == "crashed" and "signal 9" in rec["reason"] and rec["run_id"] == runs[0].run_id


# ---------------------------------------------------------------- figures
def test_wilson_interval_known_values():
    lo, hi = wilson_interval(5, 10)
    assert (round(lo, 4), round(hi, 4)) == (0.2366, 0.7634)
    lo, hi = wilson_interval(0, 10)
    assert lo == 0.0 and round(hi, 4) == 0.2775
    lo, hi = wilson_interval([10, 3], [10, 100])
    assert hi[0] == 1.0 and round(lo[0], 4) == 0.7225 and lo[1] < 0.03 < hi[1]
    with pytest.raises(InvalidInputError, match="successes <= trials"):
        wilson_interval(3, 2)


def test_liftable_map_takes_the_largest_successful_payload():
    recs = [dict(success=True, grasp_x_m=0.301, grasp_z_m=-0.299, payload_kg=p) for p in (0.0, 10.0, 5.0)]
    recs.append(dict(success=False, grasp_x_m=0.301, grasp_z_m=-0.299, payload_kg=40.0))
    recs.append(dict(success=True, grasp_x_m=0.401, grasp_z_m=-0.299, payload_kg=2.5))
    xe, ze, grid = liftable_map(recs, cell_m=0.05)
    vals = sorted(v for v in grid.ravel() if not math.isnan(v))
    assert vals == [2.5, 10.0]


def test_plot_all_rejects_empty(tmp_path):
    with pytest.raises(InvalidInputError, match="no runs"):
        plot_all([], tmp_path)


def test_worker_start_up_does_not_count_against_the_run_timeout(tmp_path):
    """A worker needs about 1.5 s to import OMPL/Pinocchio/TOPP-RA; a 1 s run timeout must still let
    every (much shorter) run finish, also after a worker was killed for a timeout."""
    runs = SweepSpec(name="t", payloads_kg=[0.0], planners=["RRTConnect"], draws=3).runs()
    with SweepStore(tmp_path / "s") as st:
        summary = run_local(runs, st, jobs=1, timeout_s=1.0)
    assert summary.statuses == {"ok": 3}
