"""Robot description files: the shipped presets, lossless round trips, ``extends``, and bad input by name."""
import math
import re
import tomllib

import numpy as np
import pytest

from torso_planner.model.torso import Torso
from torso_planner.errors import InvalidInputError, TorsoError
from torso_planner.model.reach import ReachModel
from torso_planner.model.robot_file import RobotFileError, dumps_robot, load_robot, torso_from_dict, torso_to_dict, write_robot
from torso_planner.model.shipped import shipped_names, shipped_path

from robot_fixtures import MADE_UP_TOML, edit_file_copy, made_up_table, write_made_up


def test_the_shipped_robots_are_package_data_with_a_source_comment_per_number():
    assert {"justin", "justin-conservative"} <= set(shipped_names())
    text = shipped_path("justin").read_text()
    lines = text.splitlines()
    for i, line in enumerate(lines):
        if re.match(r"^[a-z0-9_]+ = [-\[0-9]", line) and not line.startswith("schema"):
            above = lines[i - 1]
            assert above.startswith("#") or re.match(r"^[a-z0-9_]+ = ", above), f"no source for {line!r}"
    j = Torso.preset("justin")
    assert (j.l2_m, j.l3_m) == (0.3, 0.3) and math.isclose(j.upper_body_mass_kg * 9.81, 470.0)
    assert j.reach == ReachModel() and j.stand_q_deg == (-10.0, 20.0) and j.upper_body_izz_kgm2 == 1.5
    c = Torso.preset("justin-conservative")
    assert c.tau_limits_nm == ((-140.0, 140.0), (-140.0, 140.0)) and c.name == "justin-conservative"
    from dataclasses import replace
    assert c == replace(j, name="justin-conservative", tau_limits_nm=c.tau_limits_nm, description=c.description)


@pytest.mark.parametrize("robot", ["justin", "justin-conservative", "made-up"])
def test_file_to_torso_to_file_is_lossless(tmp_path, robot):
    t = load_robot(write_made_up(tmp_path)) if robot == "made-up" else Torso.preset(robot)
    text = dumps_robot(t)
    back = torso_from_dict(tomllib.loads(text))
    assert back == t
    assert dumps_robot(back) == text
    p = write_robot(t, tmp_path / "again.toml", header="a header\nof two lines")
    assert load_robot(str(p)) == t and p.read_text().startswith("# a header\n# of two lines\n")


def test_the_made_up_table_round_trips_key_for_key():
    table = made_up_table()
    assert torso_to_dict(torso_from_dict(table)) == table


def test_angles_round_trip_exactly_through_degrees():
    rng = np.random.default_rng(3)
    base = made_up_table()
    for _ in range(30):
        lo, hi = sorted(rng.uniform(-80, 80, 2))
        d = dict(base, joints=dict(base["joints"], q2_range_deg=[float(lo), float(hi) + 20.0]))
        d.pop("stand")
        t = torso_from_dict(d)
        assert torso_from_dict(torso_to_dict(t)) == t


def test_a_user_file_extends_a_shipped_robot_and_a_relative_file(tmp_path):
    (tmp_path / "mine.toml").write_text('schema = 1\nextends = "justin"\nname = "mine"\n[geometry]\nl2_m = 0.31\n')
    t = load_robot(tmp_path / "mine.toml")
    assert t.l2_m == 0.31 and t.l3_m == 0.3 and t.name == "mine" and t.tau_limits_nm[0] == (-230.0, 230.0)
    (tmp_path / "child.toml").write_text('schema = 1\nextends = "mine.toml"\nname = "child"\n'
                                         '[actuators]\ntau3_limits_nm = [-100.0, 200.0]\n')
    c = load_robot(str(tmp_path / "child.toml"))
    assert c.l2_m == 0.31 and c.tau_limits_nm == ((-230.0, 230.0), (-100.0, 200.0))
    (tmp_path / "a.toml").write_text('schema = 1\nextends = "b.toml"\nname = "a"\n')
    (tmp_path / "b.toml").write_text('schema = 1\nextends = "a.toml"\nname = "b"\n')
    with pytest.raises(RobotFileError, match="extends: .*cycle"):
        load_robot(tmp_path / "a.toml")
    (tmp_path / "lost.toml").write_text('schema = 1\nextends = "nowhere.toml"\nname = "x"\n')
    with pytest.raises(RobotFileError, match="extends: 'nowhere.toml' is neither a shipped robot"):
        load_robot(tmp_path / "lost.toml")


def test_a_path_works_wherever_a_name_works(tmp_path):
    from torso_planner.tasks.lift import LiftTask
    p = write_made_up(tmp_path)
    t = Torso.load(str(p))
    assert Torso.load(p) == t and load_robot(t) is t
    task = LiftTask(torso=str(p))
    assert task.robot() == t and task.stand_pose_deg == (-5.0, 25.0) and task.reach_model == t.reach
    assert LiftTask.from_dict(task.to_dict()) == task
    own = LiftTask(torso=t)                                 # a Torso (a table in a task file) works too
    assert LiftTask.from_dict(own.to_dict()).robot() == t
    with pytest.raises(InvalidInputError, match="torso: unknown robot 'atlas': neither a shipped robot"):
        Torso.load("atlas")
    with pytest.raises(InvalidInputError, match="is a URDF: convert it"):
        Torso.load(str(tmp_path / "x.urdf"))


def _without(table, dotted):
    import copy
    d = copy.deepcopy(table)
    *ts, k = dotted.split(".")
    cur = d
    for t in ts:
        cur = cur[t]
    del cur[k]
    return d


REQUIRED = ["schema", "name", "geometry", "geometry.l2_m", "geometry.l3_m", "joints.q1_range_deg",
            "joints.q2_range_deg", "joints.q3_range_deg", "joints.q23_range_deg", "joints.speed_limits_deg_s",
            "coupling.passive_joint", "coupling.q4_coefficients", "actuators.tau2_limits_nm",
            "actuators.tau3_limits_nm", "mass.upper_body_weight_n", "mass.upper_body_izz_kgm2",
            "reach.arm_reach_m", "stand.q_deg"]


@pytest.mark.parametrize("key", REQUIRED)
def test_a_missing_key_is_named(key):
    with pytest.raises(RobotFileError) as e:
        torso_from_dict(_without(made_up_table(), key), "robot.toml")
    assert key.split(".")[-1] in str(e.value) and ("missing" in str(e.value))


@pytest.mark.parametrize("key,value,match", [
    ("colour", "red", r"robot.toml: colour: unknown key in top level"),
    ("geometry.l1_m", 0.1, r"geometry.l1_m: unknown key in \[geometry\]; known: l2_m, l3_m"),
    ("reach.elbow_m", 0.1, r"reach.*elbow_m"),
    ("mass.upper_body_mass_kg", 40.0, r"give only one of them"),
    ("joints.q2_range_deg", [30.0, -30.0], r"joints.q2_range_deg: lower bound 30 must be below the upper bound -30"),
    ("joints.q3_range_deg", [-5.0, 120.0], r"joints.q3_range_deg: must lie in \[0, 180\) deg"),
    ("joints.q23_range_deg", [240.0, 260.0], r"joints.q23_range_deg: \[240, 260\] deg does not meet the sums"),
    ("stand.q_deg", [-80.0, 10.0], r"stand.q_deg: \(-80, 10\) deg is outside the joint ranges"),
    ("joints.speed_limits_deg_s", [80.0, 0.0, 95.0], r"joints.speed_limits_deg_s: must be > 0"),
    ("joints.speed_limits_deg_s", [80.0, 95.0], r"expected \[q1, q2, q3\]"),
    ("actuators.tau2_limits_nm", [10.0, 250.0], r"actuators.tau2_limits_nm: must hold lo < 0 < hi"),
    ("actuators.tau3_limits_nm", ["-1", 2], r"actuators.tau3_limits_nm: expected a number"),
    ("geometry.l3_m", float("nan"), r"geometry.l3_m: must be finite"),
    ("geometry.l2_m", True, r"geometry.l2_m: expected a number"),
    ("coupling.q4_coefficients", [-1.0, -0.5], r"only the coupling q4 = -\(q2 \+ q3\)"),
    ("coupling.passive_joint", "q3", r"only the passive joint 'q4'"),
    ("schema", 2, r"schema: this reader understands schema 1"),
    ("reach.hand_lateral_m", 0.9, r"hand_lateral_m"),
])
def test_bad_values_are_refused_by_name(key, value, match):
    from robot_fixtures import edited
    with pytest.raises(InvalidInputError, match=match):
        torso_from_dict(edited(made_up_table(), key, value), "robot.toml")


@pytest.mark.parametrize("text,match", [
    ("schema = 1\nname = [", "not valid TOML"),
    ("\x00\x01\xff", "not"),
])
def test_unreadable_files_are_named(tmp_path, text, match):
    p = tmp_path / "bad.toml"
    p.write_bytes(text.encode("latin-1"))
    with pytest.raises(TorsoError, match=match):
        load_robot(p)


def _cli(argv, capsys, monkeypatch):
    import torso_planner.cli.main as m
    rc = m.main(argv)
    cap = capsys.readouterr()
    assert "Traceback" not in cap.err and "internal error" not in cap.err
    return rc, cap.out + cap.err


def test_torso_robot_show_prints_a_file_that_reads_back(tmp_path, capsys, monkeypatch):
    rc, out = _cli(["robot", "show", "justin"], capsys, monkeypatch)
    assert rc == 0 and "tau2 [-230, 230] N m" in out and "470 N" in out
    body = out[out.index("# Robot description"):]
    assert torso_from_dict(tomllib.loads(body)) == Torso.preset("justin")
    rc, out = _cli(["robot", "show", str(write_made_up(tmp_path)), "--json"], capsys, monkeypatch)
    import json
    assert rc == 0 and torso_from_dict(json.loads(out)) == load_robot(tmp_path / "made_up.toml")


@pytest.mark.parametrize("edit,match", [
    (("l3_m", "-0.2"), "geometry.l3_m: must be > 0"),
    (("q2_range_deg", "[10.0, -10.0]"), "joints.q2_range_deg: lower bound"),
    (("hip_height_m", '"high"'), "reach.hip_height_m"),
])
def test_bad_robot_files_exit_2_on_every_sub_command(tmp_path, capsys, monkeypatch, edit, match):
    p = tmp_path / "bad.toml"
    p.write_text(edit_file_copy(MADE_UP_TOML, *edit))
    for argv in (["robot", "show", str(p)], ["workspace", "--torso", str(p), "--out", str(tmp_path / "w.png")],
                 ["lift", "--torso", str(p), "--out", str(tmp_path / "l"), "--no-figures"],
                 ["capability", "--torso", str(p), "--out", str(tmp_path / "c"), "--no-figures"],
                 ["control", "exp2", "--torso", str(p), "--out", str(tmp_path / "k"), "--duration", "0.01"],
                 ["robot", "export", str(p), "--toml", str(tmp_path / "x.toml")]):
        rc, out = _cli(argv, capsys, monkeypatch)
        assert rc == 2 and match in out, (argv, out)
    rc, out = _cli(["workspace", "--torso", "atlas"], capsys, monkeypatch)
    assert rc == 2 and "unknown robot 'atlas': neither a shipped robot (choose one of justin, justin-conservative" in out


def test_the_collision_table_goes_through_collision_geometry():
    from torso_planner.model.collision_geometry import CollisionGeometry
    from robot_fixtures import justin_table
    j = Torso.preset("justin")
    assert j.collision == CollisionGeometry() and j.collision.covers_shoulders()
    d = justin_table()
    d["collision"]["link2_radius_m"] = 0.05
    assert torso_from_dict(d).collision.link2_radius_m == 0.05
    assert torso_to_dict(torso_from_dict(d))["collision"] == d["collision"]
    del d["collision"]["chest_up_m"]
    with pytest.raises(RobotFileError, match=r"collision.chest_up_m: missing key in \[collision\]"):
        torso_from_dict(d)
    d = justin_table()
    d["collision"]["helmet_m"] = 0.1
    with pytest.raises(RobotFileError, match=r"collision.helmet_m: unknown key in \[collision\]"):
        torso_from_dict(d)
    d = justin_table()
    d["collision"]["link3_radius_m"] = -0.1
    with pytest.raises(RobotFileError, match=r"collision: link3_radius_m"):
        torso_from_dict(d)


def test_the_tasks_stand_and_reach_follow_a_new_robot_unless_given(tmp_path):
    from torso_planner.tasks.lift import LiftTask, with_overrides
    p = write_made_up(tmp_path)
    t = LiftTask()
    assert t.stand_q_deg == (-10.0, 20.0) and t.reach == ReachModel()
    assert t.to_dict()["stand_q_deg"] is None and t.to_dict()["reach"] is None     # a task file keeps following its robot
    moved = with_overrides(t, torso=str(p), payload_kg=3.0)
    assert moved.stand_q_deg == (-5.0, 25.0) and moved.reach.hip_height_m == 0.84 and moved.payload_kg == 3.0
    own = LiftTask(stand_q_deg=(-12.0, 30.0))
    assert with_overrides(own, torso=str(p)).stand_q_deg == (-12.0, 30.0)      # given by the task: kept
    assert own.to_dict()["stand_q_deg"] == [-12.0, 30.0]
