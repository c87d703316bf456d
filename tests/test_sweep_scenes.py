"""Scene sweeps (torso_planner.sweep.scenes): spec keys scenes / [[families]] / place, replayable scene files
in the output directory, run ids from the scene's content hash, resume after kill -9, OMPL logs with the
scene parameters (converted by OMPL's own script), the scene report and figures, and one clear error
line (exit 2) for a bad spec. Real OMPL / TOPP-RA / Pinocchio runs in worker children."""
from __future__ import annotations

import hashlib
import json
import re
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
from torso_planner.sweep.cli import main as sweep_main
from torso_planner.sweep.records import METRIC_FIELDS, PARAM_FIELDS, SCENE_FIELDS, SCENE_METRIC_FIELDS
from torso_planner.sweep.scene_report import scene_report
from torso_planner.sweep.scene_keys import parse_family_option
from torso_planner.sweep.scenes import FAMILY_PARAMETERS, scene_sha
from torso_planner.sweep.store import SweepStore
from torso_planner.errors import InvalidInputError
from torso_planner.world.families import generate, replay
from torso_planner.world.files import load_scene, resolve

CLI = [sys.executable, "-m", "torso_planner.sweep.cli"]
DETERMINISTIC = PARAM_FIELDS + SCENE_FIELDS + METRIC_FIELDS + SCENE_METRIC_FIELDS

TINY = """
[sweep]
name = "tiny-scenes"
payloads_kg = [0.0, 10.0]
planners = ["RRTConnect", "KPIECE1"]
scenes = ["in-bin"]
allow_direct = false
time_limit_s = 1.0

[[families]]
name = "place-table"
seeds = 1
params = {object_noise_m = 0.02}
"""
N_TINY = 2 * 2 * 2          # payloads x planners x (in-bin + one place-table scene)


def _norm(rec: dict) -> dict:
    return {k: (None if isinstance(rec[k], float) and math.isnan(rec[k]) else rec[k]) for k in DETERMINISTIC}


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    """The tiny scene sweep, uninterrupted, 2 local workers, via the CLI."""
    root = tmp_path_factory.mktemp("scene_sweep")
    spec_path = root / "tiny.toml"
    spec_path.write_text(TINY)
    out = root / "out"
    proc = subprocess.run(CLI + [str(spec_path), "--out", str(out), "--jobs", "2", "--no-progress", "--json"],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-3000:]
    summary = json.loads(proc.stdout.strip().splitlines()[-1])
    spec = load_spec(spec_path)
    return spec_path, out, spec, SweepStore(out, read_only=True).records(spec.runs()), summary


# ------------------------------------------------------------------------------------------ spec
def test_sweeps_without_scenes_keep_their_ids_and_spec_hash():
    """Pinned from the code before the scene keys existed (and before LiftTask had scene / place); the
    run ids re-pinned when LiftTask gained ``retime_method`` (its runs retime differently, so a cache
    of the old runs must not answer for them); the spec hashes are those of before."""
    spec = load_spec("small")
    runs = spec.runs()
    assert spec.spec_hash() == "1f9a5f6c97a0a486"
    assert (runs[0].run_id, runs[-1].run_id) == ("0ce37f16d4ac8b72", "91555be978423aee")
    assert hashlib.sha1("".join(r.run_id for r in runs).encode()).hexdigest() == \
        "8ba1c0f01ef6dbb61fec2af9f97a1d0224b2b557"
    assert all(r.scene is None and "scene" not in r.task and r.run_id == run_id_of(r.task) for r in runs)
    assert load_spec("default").spec_hash() == "b50abfeff3cb4742"


def test_scene_runs_are_determined_by_scene_content_not_by_its_name(tmp_path):
    by_name = SweepSpec(name="a", payloads_kg=[10.0], planners=["RRTConnect", "KPIECE1"], scenes=["in-bin"])
    copy = tmp_path / "my-bin.toml"
    copy.write_text(resolve("in-bin").read_text())
    by_path = SweepSpec(name="b", payloads_kg=[10.0], planners=["RRTConnect", "KPIECE1"], scenes=[str(copy)])
    assert [r.run_id for r in by_name.runs()] == [r.run_id for r in by_path.runs()]
    assert by_name.spec_hash() == by_path.spec_hash()
    # one parameter changed -> other scene content -> other ids and spec hash
    fam = lambda v: SweepSpec(name="f", payloads_kg=[10.0], planners=["RRTConnect"],  # noqa: E731
                              families=[{"name": "in-bin", "seeds": 2, "params": {"bin_size_m": v}}])
    a, b = fam(0.45), fam(0.5)
    assert not {r.run_id for r in a.runs()} & {r.run_id for r in b.runs()}
    assert a.spec_hash() != b.spec_hash()
    # runs: payload x planner x scene case; OMPL seeds shared by planners (common random numbers)
    runs = SweepSpec(name="g", payloads_kg=[0.0, 10.0], planners=["RRTConnect", "KPIECE1"],
                     families=[{"name": "in-bin", "seeds": 3, "params": {"bin_wall_height_m": [0.45, 0.5]}}]).runs()
    assert len(runs) == 2 * 2 * 6 and len({r.run_id for r in runs}) == len(runs)
    seeds = {(r.task["planner"], r.task["payload_kg"], r.draw): r.task["seed"] for r in runs}
    assert all(seeds[("RRTConnect", m, k)] == seeds[("KPIECE1", m, k)] for _, m, k in seeds)
    assert len({seeds[("RRTConnect", 0.0, k)] for k in range(6)}) == 6
    for r in runs:                               # the run's scene table is the generated scene, hash and all
        meta = r.scene
        sc = generate(meta["family"], meta["seed"], **meta["params"])
        assert sc.as_dict() == r.task["scene"] and scene_sha(sc.as_dict()) == meta["sha"]
        assert r.task["object_distance_m"] == pytest.approx(sc.object.distance_m)


def test_shipped_scene_specs_round_trip_and_cover_the_families():
    spec = load_spec("scenes")
    again = SweepSpec.from_dict(json.loads(json.dumps(spec.to_dict())))          # spec.json of a sweep
    assert again == spec and again.spec_hash() == spec.spec_hash()
    assert [r.run_id for r in again.runs()] == [r.run_id for r in spec.runs()]
    assert {c.family for c in spec.scene_cases()} == {"in-bin", "under-table", "place-table", "place-shelf",
                                                       "mobile-base"}
    assert len(spec.planners) >= 2 and len(spec.runs()) == len(set(r.run_id for r in spec.runs()))
    assert {c.place for c in spec.scene_cases() if c.family.startswith("place-")} == {"on-table", "on-shelf"}
    assert load_spec("scenes-small").has_scenes and len(load_spec("scenes-small").runs()) == 12


def test_place_targets_expand_and_are_checked():
    runs = SweepSpec(name="p", payloads_kg=[10.0], planners=["RRTConnect"], scenes=["place-table", "in-bin"]).runs()
    assert [(r.scene["label"], r.task["place"]) for r in runs] == [("place-table", "on-table"), ("in-bin", None)]
    lifts = SweepSpec(name="p", payloads_kg=[10.0], planners=["RRTConnect"], scenes=["place-table"], place="none")
    assert [r.task["place"] for r in lifts.runs()] == [None]
    assert {r.run_id for r in lifts.runs()}.isdisjoint(r.run_id for r in runs)
    with pytest.raises(InvalidInputError, match=r"place target\(s\) on-shelf not in scene 'place-table'"):
        SweepSpec(name="p", scenes=["place-table"], place=["on-shelf"])


def test_family_option_syntax():
    assert parse_family_option("under-table seeds=3 table_height_m=0.5:0.6:0.05 place=none") == {
        "name": "under-table", "seeds": 3, "place": "none", "params": {"table_height_m": "0.5:0.6:0.05"}}
    spec = SweepSpec(name="o", families=[parse_family_option("under-table seeds=2 table_height_m=0.55:0.65:0.05")])
    assert [(c.params["table_height_m"], c.seed) for c in spec.scene_cases()] == \
        [(0.55, 0), (0.55, 1), (0.6, 0), (0.6, 1), (0.65, 0), (0.65, 1)]
    # a grid value the family refuses (no room under a 0.5 m table) is one error naming it
    with pytest.raises(InvalidInputError, match=r"table_height_m >= 0\.52 m"):
        SweepSpec(name="o", families=[parse_family_option("under-table seeds=1 table_height_m=0.5:0.6:0.05")]
                  ).scene_cases()


@pytest.mark.parametrize("extra, flag, message", [
    (["--family", "in-box seeds=2"], "--family", r"unknown scene family 'in-box'; choose one of .*in-bin"),
    (["--family", "in-bin bin_depth_m=0.5"], "--family", r"unknown parameter\(s\) bin_depth_m of family 'in-bin'; "
                                                         r"known: bin_size_m"),
    (["--family", "in-bin seeds=0"], "--family", r"seeds: expected a number of seeds in 1\.\.10000"),
    (["--family", "in-bin seeds=1,-2"], "--family", r"a seed must be an integer in \[0, 2\^31\), got -2"),
    (["--family", "in-bin seeds=many"], "--family", r"seeds: expected an integer"),
    (["--family", "in-bin bin_size_m=0.2"], "--family", r"bin_size_m: 0.2 m: the 0.3 x 0.2 m object does not fit"),
    (["--scenes", "no-such-scene"], "--scenes", r"unknown scene 'no-such-scene' .*shipped: .*in-bin"),
    (["--scenes", "place-table", "--place", "on-shelf"], "--place", r"on-shelf not in scene 'place-table'"),
])
def test_bad_scene_options_give_one_error_line(extra, flag, message, capsys, tmp_path):
    code = sweep_main(["small", "--out", str(tmp_path / "x"), "--dry-run", *extra])
    err = capsys.readouterr().err.strip()
    assert code == 2
    assert len(err.splitlines()) == 1 and "Traceback" not in err, err
    assert err.startswith(f"sweep: error: {flag}"), err
    assert re.search(message, err), err
    assert not (tmp_path / "x").exists()


def test_a_scene_without_an_object_is_refused(tmp_path, capsys):
    f = tmp_path / "empty.toml"
    f.write_text('name = "empty"\n\n[[box]]\nname = "crate"\ncentre_m = [0.5, 0.0, 0.1]\nsize_m = [0.2, 0.2, 0.2]\n')
    code = sweep_main(["small", "--out", str(tmp_path / "x"), "--dry-run", "--scenes", str(f)])
    err = capsys.readouterr().err.strip()
    assert code == 2 and len(err.splitlines()) == 1
    assert "--scenes: scene" in err and "has no [object] to pick" in err


@pytest.mark.parametrize("families, message", [
    ('[[families]]\nname = "shelf"\nseeds = 2\n', r"families\[0\]\.name: unknown scene family 'shelf'"),
    ('[[families]]\nname = "in-bin"\nseeds = 2\nparams = {wall_m = 0.4}\n',
     r"families\[0\]\.params: unknown parameter\(s\) wall_m of family 'in-bin'"),
    ('[[families]]\nname = "in-bin"\nseeds = 1.5\n', r"families\[0\]\.seeds: expected a number of seeds"),
    ('[[families]]\nname = "in-bin"\nseeds = [1, 1]\n', r"families\[0\]\.seeds: has duplicate seeds"),
    ('[[families]]\nname = "in-bin"\nseeds = 2\ncolour = "red"\n', r"families\[0\]: unknown key\(s\) colour"),
    ('[[families]]\nname = "in-bin"\nparams = {bin_size_m = "0.5:0.4:0.1"}\n',
     r"families\[0\]\.params\.bin_size_m: need finite start <= stop and step > 0"),
])
def test_bad_spec_files_give_one_error_line_via_torso_bench(families, message, tmp_path):
    spec = tmp_path / "bad.toml"
    spec.write_text('[sweep]\nname = "bad"\npayloads_kg = [0.0]\n\n' + families)
    proc = subprocess.run([sys.executable, "-m", "torso_planner.cli", "bench", str(spec), "--dry-run", "--out",
                           str(tmp_path / "o")], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2, proc.stderr
    err = proc.stderr.strip()
    assert len(err.splitlines()) == 1 and "Traceback" not in err, err
    assert re.search(message, err), err


# ------------------------------------------------------------------------------------------ end to end
def test_tiny_scene_sweep_end_to_end(tiny):
    _, out, spec, records, summary = tiny
    assert summary["n_runs"] == N_TINY and summary["n_on_disk"] == N_TINY
    assert summary["n_scene_files"] == 2
    assert {r["status"] for r in records} <= {"ok", "no_solution", "start_invalid", "goal_unreachable",
                                              "path_invalid", "retime_infeasible", "verify_failed"}
    assert sum(r["success"] for r in records) >= N_TINY // 2, [r["reason"] for r in records]
    for r in records:
        assert r["scene"] in ("in-bin", "place-table")
        assert r["place"] == ("on-table" if r["scene"] == "place-table" else "")
        assert r["n_motion_phases"] in ((2,) if r["scene"] == "in-bin" else (4,)) or not r["success"]
        assert 0 <= r["n_straight_invalid"] <= r["n_motion_phases"]
        assert set(json.loads(r["phase_plan_s"])) <= {"approach", "lift", "carry", "return"}
        if r["scene"] == "place-table":
            assert r["scene_object_noise_m"] == 0.02 and r["scene_table_height_m"] == 0.7
            assert math.isnan(r["scene_bin_size_m"])
    # the report and the figures of a sweep with scenes
    rep = summary["scenes"]
    assert rep == json.loads(json.dumps(scene_report(records)))
    ok = sum(v["ok"] for v in rep["success"]["all"].values())
    assert ok == sum(r["success"] for r in records)
    assert rep["straight_invalid"]["all"]["phases"] == sum(r["n_motion_phases"] for r in records)
    for name in ("scene_success_vs_payload", "scene_plan_times", "scene_durations"):
        assert Path(summary["files"][name]).stat().st_size > 10_000


def test_scene_files_replay_the_runs(tiny):
    """Every record names a scene file inside the output directory; the file hashes to the record's
    content hash, regenerates from its [family] record, and solving the run's task with the file as
    its scene gives the recorded outcome again."""
    from torso_planner.tasks.lift import LiftTask, solve_lift
    _, out, spec, records, _ = tiny
    files = sorted((out / "scenes").glob("*.toml"))
    assert len(files) == 2
    by_id = {r.run_id: r for r in spec.runs()}
    for rec in records:
        path = out / rec["scene_file"]
        assert path.parent == out / "scenes" and path.is_file()
        sc = load_scene(path)
        assert scene_sha(sc.as_dict()) == rec["scene_sha"]
        assert sc.family["name"] == rec["scene_family"] and sc.family["seed"] == rec["scene_seed"]
        assert json.loads(rec["scene_params"]) == sc.family["params"]
        assert replay(sc) == sc
    for rec in records[:: 3]:                           # a replay of some runs from the files alone
        task = dict(by_id[rec["run_id"]].task, scene=str(out / rec["scene_file"]))
        res = solve_lift(LiftTask.from_dict(task))
        assert str(res.status) == rec["status"]
        if rec["success"]:
            assert res.duration_s == pytest.approx(rec["duration_s"], rel=1e-9)


def test_ompl_logs_carry_the_scene_parameters(tiny):
    _, out, spec, records, summary = tiny
    logs = sorted((out / "ompl").glob("*.log"))
    assert [p.name for p in logs] == ["lift_0kg_default_230Nm_in-bin.log",
                                      "lift_0kg_default_230Nm_place-table_place-on-table.log",
                                      "lift_10kg_default_230Nm_in-bin.log",
                                      "lift_10kg_default_230Nm_place-table_place-on-table.log"]
    con = sqlite3.connect(summary["files"]["db"])       # written by OMPL's ompl_benchmark_statistics
    exp = con.execute("SELECT name, payload_kg, scene, place, scene_family, scene_cases FROM experiments "
                      "ORDER BY name").fetchall()
    assert exp == [("lift_0kg_default_230Nm_in-bin", 0.0, "in-bin", "-", "in-bin", 1),
                   ("lift_0kg_default_230Nm_place-table_place-on-table", 0.0, "place-table", "on-table",
                    "place-table", 1),
                   ("lift_10kg_default_230Nm_in-bin", 10.0, "in-bin", "-", "in-bin", 1),
                   ("lift_10kg_default_230Nm_place-table_place-on-table", 10.0, "place-table", "on-table",
                    "place-table", 1)]
    cols = [f"scene_{p}" for p in FAMILY_PARAMETERS]
    rows = con.execute(f"SELECT r.run_id, r.payload, r.scene_family, r.scene_seed, r.place, r.scene_sha, "
                       f"r.straight_invalid_phases, r.solved, {', '.join('r.' + c for c in cols)} "
                       "FROM runs r JOIN experiments e ON r.experimentid = e.id").fetchall()
    assert len(rows) == N_TINY
    by_id = {r["run_id"]: r for r in records}
    for row in rows:
        rec = by_id[row[0]]
        assert row[1:8] == (rec["payload_kg"], rec["scene_family"], rec["scene_seed"], rec["place"] or "-",
                            rec["scene_sha"], rec["n_straight_invalid"], int(rec["success"]))
        for c, v in zip(cols, row[8:]):
            assert (v is None) if math.isnan(rec[c]) else v == pytest.approx(rec[c])
    # Planner Arena can split by family: success per experiment and planner
    n = con.execute("SELECT COUNT(*) FROM runs r JOIN experiments e ON r.experimentid = e.id "
                    "WHERE e.scene = 'place-table'").fetchone()[0]
    assert n == N_TINY // 2


def test_rerun_resumes_and_kill_restart_redoes_nothing(tiny, tmp_path):
    spec_path, _, spec, reference, _ = tiny
    # a bigger sweep (more payloads) so that a kill lands in the middle: the tiny sweep's runs are a subset
    out = tmp_path / "killed"
    cmd = CLI + [str(spec_path), "--out", str(out), "--no-progress", "--no-plots", "--no-logs",
                 "--payloads", "0:10:2.5"]
    n_total = 5 * 2 * 2
    jsonl = out / "runs.jsonl"
    proc = subprocess.Popen(cmd + ["--jobs", "1"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and proc.poll() is None:
        if jsonl.exists() and jsonl.read_bytes().count(b"\n") >= 2:
            break
        time.sleep(0.002)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    before = jsonl.read_bytes()
    n_killed = before.count(b"\n")
    assert 2 <= n_killed < n_total, f"the kill came too late: {n_killed} runs were already done"
    n_on_disk = len(SweepStore(out, read_only=True))
    res = subprocess.run(cmd + ["--jobs", "2", "--json"], capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr[-3000:]
    summary = json.loads(res.stdout.strip().splitlines()[-1])
    assert summary["session"]["n_skipped"] == n_on_disk
    assert summary["session"]["n_executed"] == n_total - n_on_disk
    lines = jsonl.read_text().splitlines()
    assert len(lines) == n_total and len({json.loads(x)["run_id"] for x in lines}) == n_total
    # the tiny sweep's runs in the bigger one have the same ids and outcomes (0 and 10 kg are in both)
    done = {r["run_id"]: r for r in SweepStore(out, read_only=True).records()}
    assert {_r["run_id"] for _r in reference} <= set(done)
    assert all(_norm(dict(done[r["run_id"]], index=r["index"])) == _norm(r) for r in reference)
    # and rerunning the finished tiny sweep's command (in a copy of its directory) runs nothing
    import shutil
    copy = tmp_path / "again"
    shutil.copytree(tiny[1], copy)
    again = subprocess.run(CLI + [str(spec_path), "--out", str(copy), "--jobs", "2", "--no-progress", "--json",
                                  "--no-plots", "--no-logs"], capture_output=True, text=True, timeout=300)
    assert again.returncode == 0, again.stderr[-3000:]
    s2 = json.loads(again.stdout.strip().splitlines()[-1])
    assert (s2["session"]["n_skipped"], s2["session"]["n_executed"]) == (N_TINY, 0)


def test_an_edited_scene_file_in_the_output_is_refused(tiny, tmp_path):
    import shutil
    spec_path, out, *_ = tiny
    copy = tmp_path / "copy"
    shutil.copytree(out, copy)
    f = sorted((copy / "scenes").glob("in-bin-*.toml"))[0]
    f.write_text(f.read_text().replace("0.45", "0.46"))
    proc = subprocess.run(CLI + [str(spec_path), "--out", str(copy), "--jobs", "1", "--no-progress"],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2
    assert "exists with other content" in proc.stderr and "Traceback" not in proc.stderr


# ------------------------------------------------------------------------------------------ report
def _rec(planner, task, ok, duration, scene="in-bin", phases=2, invalid=1):
    return {"scene": scene, "place": "", "scene_sha": f"sha{task % 5}", "payload_kg": 10.0, "margins": "default",
            "tau_limit_nm": 230.0, "repetition": task // 5, "planner": planner, "success": ok,
            "duration_s": duration if ok else math.nan, "n_motion_phases": phases, "n_straight_invalid": invalid,
            "phase_plan_s": json.dumps({"approach": 0.002, "lift": 0.004})}


def test_report_pairs_planners_by_task_and_counts_straight_edges():
    """B is 0.1 s slower than A on every task while the tasks spread over 4 s: the unpaired intervals
    overlap, the paired difference is +0.1 s with a tight interval; success 20/20 vs 10/20 differs
    beyond the Wilson intervals."""
    base = [4.0 + 0.2 * k for k in range(20)]
    recs = [_rec("A", k, True, base[k]) for k in range(20)] + \
           [_rec("B", k, k % 2 == 0, base[k] + 0.1, invalid=2) for k in range(20)]
    recs.append({**_rec("A", 0, True, 1.0), "scene": ""})          # a record without a scene is left out
    rep = scene_report(recs)
    assert rep["n_runs"] == 40
    a, b = rep["success"]["in-bin"]["A"], rep["success"]["in-bin"]["B"]
    assert (a["ok"], a["n"], b["ok"], b["n"]) == (20, 20, 10, 20) and a["lo"] > b["hi"]
    assert {(d["scene"], d["metric"]) for d in rep["differences"]} == {("in-bin", "success"), ("all", "success")}
    d = next(p for p in rep["paired"] if p["scene"] == "in-bin")
    assert d["planners"] == ["A", "B"] and (d["only_A_ok"], d["only_B_ok"], d["both_ok"]) == (10, 0, 10)
    assert d["duration_diff_s"] == pytest.approx(-0.1) and d["hi"] < 0 and d["differs"]
    du = rep["duration_s"]["in-bin"]
    assert du["A"]["lo"] < du["B"]["hi"] and du["B"]["lo"] < du["A"]["hi"]       # unpaired: they overlap
    s = rep["straight_invalid"]["in-bin"]
    assert (s["invalid"], s["phases"], s["fraction"]) == (60, 80, 0.75) and s["lo"] < 0.75 < s["hi"]
    assert rep["phase_plan_ms"]["in-bin"]["A"] == {"n": 40, "median": 3.0, "p95": 4.0}
