"""Hostile combinations of `torso lift` and `torso check`: a flag the scene would ignore, a scene file
not found from the checking directory, scene tasks whose collisions cannot be checked, and sidecars
that record words ("default") instead of the numbers that were applied (D9, D10, gray cases).

Every run goes through the CLI (``torso_planner.cli.main.main``, which returns the exit code) in an
empty working directory."""
import json
import shutil

import pytest

from torso_planner.cli import lift as lift_cli
from torso_planner.cli.main import build_parser, main
from torso_planner.errors import InvalidInputError, TrajectoryFileError
from torso_planner.model.margins import Margins
from torso_planner.retime.robust import DEFAULT_TORQUE_RATE_NM_S
from torso_planner.tasks.lift import LiftTask
from torso_planner.verify.check import check_file
from torso_planner.world import Scene, load_scene, write_scene

RATE = "250"          # small files; the check notes the loose ddq check, nothing else changes


def _run(capsys, *argv):
    rc = main([str(a) for a in argv])
    cap = capsys.readouterr()
    assert "Traceback" not in cap.err and "internal error" not in cap.err, cap.err
    return rc, cap.out, cap.err


@pytest.fixture(scope="module")
def lifts(tmp_path_factory):
    """An empty-world lift, a nominal one (no margins, no robust retiming), a lift in the shipped in-bin
    scene and one in a scene file given by a relative path (planned from its directory)."""
    base = tmp_path_factory.mktemp("hostile")
    common = ["--no-figures", "--rate-hz", RATE]
    assert main(["lift", "--out", str(base / "empty"), *common]) == 0
    assert main(["lift", "--margins", "none", "--robust", "none", "--out", str(base / "nominal"), *common]) == 0
    assert main(["lift", "--scene", "in-bin", "--out", str(base / "bin"), *common]) == 0
    work = base / "work"
    work.mkdir()
    write_scene(load_scene("in-bin"), work / "bin.toml")
    mp = pytest.MonkeyPatch()
    mp.chdir(work)
    try:
        assert main(["lift", "--scene", "bin.toml", "--out", "out", *common]) == 0
    finally:
        mp.undo()
    return {"empty": base / "empty", "nominal": base / "nominal", "bin": base / "bin", "work": work,
            "rel": work / "out"}


def _side(d):
    return json.loads((d / "trajectory.json").read_text())


def _copy_with_sidecar(src, dst, edit):
    shutil.copytree(src, dst)
    side = _side(dst)
    edit(side)
    (dst / "trajectory.json").write_text(json.dumps(side))
    return dst / "trajectory.csv"


# ------------------------------------------------------------------ D9: the scene places the object
@pytest.mark.parametrize("flag, value, unit", [("--object-distance-m", "0.3", "m"), ("--object-azimuth-deg", "20", "deg")])
def test_an_object_position_flag_with_a_scene_is_refused(tmp_path, monkeypatch, capsys, flag, value, unit):
    monkeypatch.chdir(tmp_path)
    rc, out, err = _run(capsys, "lift", "--scene", "in-bin", flag, value, "--out", "o", "--no-figures")
    assert rc == 2 and out == ""
    assert f"{flag}: {value} {unit} is not used in a scene" in err
    assert "the scene 'in-bin' places the object at 0.55 m, azimuth 0 deg" in err
    assert "give no --object-distance-m / --object-azimuth-deg with --scene" in err
    assert not (tmp_path / "o").exists()                       # refused before anything is written
    args = build_parser(["lift"]).parse_args(["lift", "--scene", "place-table", flag, value])
    with pytest.raises(InvalidInputError, match=r"places the object at 0\.55 m, azimuth -90 deg"):
        lift_cli._task_from_args(args, LiftTask)


def test_a_task_file_with_a_scene_refuses_the_flag_too(lifts, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    task = lifts["bin"] / "trajectory.json"
    rc, _, err = _run(capsys, "lift", "--task", task, "--object-distance-m", "0.3", "--out", "o", "--no-figures")
    assert rc == 2 and "places the object at 0.55 m" in err and f"the task file {task} names one" in err


def test_a_scene_task_records_where_the_object_really_is(lifts):
    sc = load_scene("in-bin")
    assert sc.object.distance_m == pytest.approx(0.55)
    t = LiftTask(scene="in-bin", object_distance_m=0.3, object_azimuth_deg=20.0)   # the API: the scene wins
    assert (t.object_distance_m, t.object_azimuth_deg) == (0.55, 0.0)
    assert LiftTask(scene="place-table").object_azimuth_deg == -90.0
    side = _side(lifts["bin"])
    assert side["task"]["object_distance_m"] == 0.55 and side["task"]["object_azimuth_deg"] == 0.0
    assert side["summary"]["object_distance_m"] == 0.55
    assert LiftTask.from_dict(side["task"]) == LiftTask(scene="in-bin", torque_rate_limit_nm_s=2000.0)  # round trip
    assert LiftTask().object_distance_m == 0.5                                 # the empty world keeps its default


# ------------------------------------------------------------------ D10: a relative scene file, checked elsewhere
def test_a_relative_scene_file_not_found_is_checked_against_the_recorded_table(lifts, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)                                # an empty directory: no bin.toml here
    rc, out, err = _run(capsys, "check", lifts["rel"] / "trajectory.csv")
    assert rc == 0, err
    assert "scene: in-bin (the scene table recorded in the sidecar: task.scene 'bin.toml' is not found from" in out
    assert "\nVALID:" in out and "collision clearance to the scene at every sample" in out


def test_a_relative_scene_file_that_exists_and_differs_is_still_refused(lifts, tmp_path, monkeypatch, capsys):
    work = tmp_path / "work"
    shutil.copytree(lifts["work"], work)
    sc = load_scene("in-bin")
    write_scene(Scene(name=sc.name, solids=sc.solids[:-1], object=sc.object, family=sc.family), work / "bin.toml")
    monkeypatch.chdir(work)
    rc, _, err = _run(capsys, "check", "out/trajectory.csv")
    assert rc == 2
    assert "scene: the trajectory was planned in a scene where there is a solid 'bin-right' that scene 'in-bin' " \
           "does not have, unlike scene 'bin.toml' (a changed scene file?)" in err
    with pytest.raises(TrajectoryFileError, match=r"unlike scene 'bin\.toml' \(a changed scene file\?\)"):
        check_file("out/trajectory.csv")


# ------------------------------------------------------------------ gray (a): scene phases without a sidecar
def test_scene_phases_without_a_sidecar_are_not_valid_unless_no_collision_is_asked(lifts, tmp_path, monkeypatch,
                                                                                   capsys):
    monkeypatch.chdir(tmp_path)
    f = lifts["bin"] / "trajectory.csv"
    rc, out, _ = _run(capsys, "check", f, "--no-sidecar", "--junit", "j.xml")
    assert rc == 1 and "\nVALID" not in out
    assert ("NOT VALID: collisions were not checked: the file's phase lift-off is of a task planned in a scene, "
            "but without its sidecar no scene is known. Every other check passes") in out
    assert "collision clearance: NOT CHECKED (the file's phase lift-off" in out          # in "checked against"
    assert 'name="collision">' in (tmp_path / "j.xml").read_text()                      # a failing JUnit case
    rc, out, _ = _run(capsys, "check", f, "--no-sidecar", "--no-collision")
    assert rc == 0 and "; collisions NOT checked (--no-collision)" in out and "\nVALID:" in out
    rc, out, _ = _run(capsys, "check", lifts["empty"] / "trajectory.csv", "--no-sidecar")
    assert rc == 0 and "NOT CHECKED" not in out                                           # no scene phases


def test_no_collision_with_a_scene_is_bad_input(lifts, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    rc, _, err = _run(capsys, "check", lifts["bin"] / "trajectory.csv", "--no-collision", "--scene", "in-bin")
    assert rc == 2 and "--no-collision checks without a scene, --scene in-bin against one: give one of them" in err
    with pytest.raises(SystemExit, match="0"):
        main(["check", "--help"])
    assert "--no-collision" in capsys.readouterr().out.replace("\n", " ")


# ------------------------------------------------------------------ gray (b): a table without its family's solids
def _drop_bin_back(side):
    side["scene"]["box"] = [b for b in side["scene"]["box"] if b["name"] != "bin-back"]


def test_an_inline_scene_table_without_a_solid_of_its_family_is_not_valid(lifts, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)

    def inline(side):
        _drop_bin_back(side)
        side["task"]["scene"] = side["scene"]                 # the task carries the (thinned) table itself
    f = _copy_with_sidecar(lifts["bin"], tmp_path / "inline", inline)
    rc, out, _ = _run(capsys, "check", f)
    assert rc == 1 and "\nVALID" not in out
    assert ("NOT VALID: collisions were not checked: scene 'in-bin' lacks solid 'bin-back' that its [family] "
            "record (in-bin, seed 0) implies") in out
    rc, out, _ = _run(capsys, "check", f, "--no-collision")
    assert rc == 0 and "collisions NOT checked (--no-collision)" in out
    rc, out, _ = _run(capsys, "check", f, "--scene", "in-bin")          # an explicit scene: checked against it
    assert rc == 0 and "collision clearance to the scene at every sample" in out


def test_a_recorded_table_used_for_a_missing_file_must_hold_its_family_too(lifts, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)

    def gone(side):
        _drop_bin_back(side)
        side["task"]["scene"] = "gone.toml"
    f = _copy_with_sidecar(lifts["bin"], tmp_path / "gone", gone)
    rc, out, _ = _run(capsys, "check", f)
    assert rc == 1 and "lacks solid 'bin-back'" in out and "'gone.toml' is not found" in out


def test_a_family_record_that_does_not_replay_is_unreadable(lifts, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)

    def bad_family(side):
        side["scene"]["family"]["params"]["bin_size_m"] = 0.1      # the object does not fit such a bin
        side["task"]["scene"] = side["scene"]
    f = _copy_with_sidecar(lifts["bin"], tmp_path / "fam", bad_family)
    with pytest.raises(TrajectoryFileError, match=r"family.*bin_size_m: 0\.1 m"):       # the key and the amount
        check_file(f)
    rc, _, err = _run(capsys, "check", f)
    assert rc == 2 and "bin_size_m: 0.1 m" in err


# ------------------------------------------------------------------ the sidecar records numbers, not words
def test_the_sidecar_records_the_applied_torque_rate_and_robustness(lifts):
    m = Margins.default()
    side = _side(lifts["empty"])
    assert side["task"]["torque_rate_limit_nm_s"] == DEFAULT_TORQUE_RATE_NM_S
    transfer = side["robustness"].pop("load_transfer")
    assert transfer["dwell_s"] == transfer["ramp_s"] == 0.5 and transfer["peak_rate_factor"] == 1.5
    assert side["robustness"] == {"robust": True, "payload_kg": 10.0, "payload_tolerance_kg": 1.0,
                                  "payload_lo_kg": 9.0, "payload_hi_kg": 11.0, "force_margin_n": m.force_margin_n,
                                  "headroom_nm": m.tau_margin_nm, "torque_rate_limit_nm_s": DEFAULT_TORQUE_RATE_NM_S}
    nominal = _side(lifts["nominal"])
    assert nominal["task"]["torque_rate_limit_nm_s"] is None          # "default" resolved to none: no bound
    assert nominal["robustness"].pop("load_transfer")["dwell_s"] == 0.5
    assert nominal["robustness"] == {"robust": False, "payload_kg": 10.0, "payload_tolerance_kg": 0.0,
                                     "payload_lo_kg": 10.0, "payload_hi_kg": 10.0, "force_margin_n": 0.0,
                                     "headroom_nm": 0.0, "torque_rate_limit_nm_s": None}
    for s in (side, nominal, _side(lifts["bin"])):
        assert "default" not in json.dumps({k: v for k, v in s["task"].items() if k != "margins"})
        assert "default" not in json.dumps(s["robustness"])


def test_written_and_old_style_sidecars_are_checked_with_the_same_numbers(lifts, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    for d in ("empty", "nominal", "bin"):
        rc, out, _ = _run(capsys, "check", lifts[d] / "trajectory.csv")
        assert rc == 0 and "\nVALID:" in out, out
        rate = "2000 N m/s (sidecar task.torque_rate_limit_nm_s)" if d != "nominal" else "none"
        assert f"torque-rate limit: {rate}" in out

    def old(side):
        side["task"]["torque_rate_limit_nm_s"] = "default"
        del side["robustness"]
    f = _copy_with_sidecar(lifts["empty"], tmp_path / "old", old)
    rc, out, _ = _run(capsys, "check", f)
    assert rc == 0 and "torque-rate limit: 2000 N m/s" in out
