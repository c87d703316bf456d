"""Hostile robot files, URDFs and export paths: each is refused with one line naming the file, flag or key
(exit code 2), never a traceback, a silently wrong robot, or a file written to the wrong place."""
from __future__ import annotations

import re
import tomllib
import xml.etree.ElementTree as ET
from dataclasses import replace
from pathlib import Path

import pytest

from torso_planner.cli.main import main
from torso_planner.errors import InvalidInputError
from torso_planner.model.robot_file import dumps_robot, load_robot, torso_from_dict, torso_to_dict
from torso_planner.model.robot_schema import RobotFileError, read_toml
from torso_planner.model.torso import load_shipped
from torso_planner.model.urdf import (chain_from_urdf, coupling_dict, dumps_coupling, to_urdf, torso_from_urdf,
                                      write_urdf)
from torso_planner.toml_text import toml_string, toml_table
from torso_planner.world.files import load_scene

JUSTIN = load_shipped("justin")
ODD_NAMES = ['say "hi"', "a<b & c>d", "Jüstin 日本 ĉ", "it's a--b-", "back\\slash \\n {x} [y] #z", "x = 1"]


def _dumps(table: dict) -> str:
    lines: list = []
    toml_table(lines, "", table, "robot")
    return "\n".join(lines) + "\n"


def _robot_file(tmp_path: Path, edit=None, name: str = "r.toml") -> Path:
    """The justin robot file with ``edit(table)`` applied, written to ``tmp_path / name``."""
    d = torso_to_dict(JUSTIN)
    if edit is not None:
        edit(d)
    p = tmp_path / name
    p.write_text(_dumps(d), encoding="utf-8")
    return p


def _cli(capsys, *argv) -> tuple[int, str, str]:
    rc = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return rc, out, err


def _one_error_line(err: str) -> None:
    lines = [ln for ln in err.splitlines() if ln.startswith("torso ")]
    assert len(lines) == 1 and "error:" in lines[0], err
    assert "Traceback" not in err and "internal error" not in err, err


# ---------------------------------------------------------------- D1: a massless chest from a URDF
@pytest.mark.parametrize("edit,match", [
    (lambda x: re.sub(r'<mass value="[^"]*"', '<mass value="nan"', x), r"link 'chest': <mass value> is 'nan'"),
    (lambda x: re.sub(r"<inertial>.*?</inertial>", "", x), r"link 'chest': has no <inertial>.* at least 1 kg"),
    (lambda x: re.sub(r'<mass value="[^"]*"', '<mass value="0.5"', x), r"link 'chest': carries 0.5 kg.*at least 1 kg"),
    (lambda x: re.sub(r'<mass value="[^"]*"', '<mass value="-5"', x), r"link 'chest': <mass value> is '-5'"),
    (lambda x: x.replace('izz="1.5"', 'izz="inf"'), r"link 'chest': <inertia izz> is 'inf'"),
    (lambda x: x.replace('<inertial><origin xyz="0 0 0"', '<inertial><origin xyz="nan 0 0"'),
     r"link 'chest': <inertial><origin xyz> is 'nan 0 0': expected 3 finite numbers"),
])
def test_a_urdf_chest_without_a_finite_mass_of_at_least_1_kg_is_refused_naming_the_link(edit, match):
    xml = edit(to_urdf(JUSTIN))
    with pytest.raises(RobotFileError, match=match):
        chain_from_urdf(xml, "t.urdf")


def test_robot_import_of_a_massless_chest_exits_2_and_writes_nothing(tmp_path, capsys):
    u, c = write_urdf(JUSTIN, tmp_path / "j.urdf")
    for label, xml in (("nan", re.sub(r'<mass value="[^"]*"', '<mass value="nan"', u.read_text())),
                       ("none", re.sub(r"<inertial>.*?</inertial>", "", u.read_text()))):
        bad = tmp_path / f"{label}.urdf"
        bad.write_text(xml)
        rc, _, err = _cli(capsys, "robot", "import", bad, "--coupling", c, "-o", tmp_path / f"{label}.toml")
        assert rc == 2 and f"{bad}: link 'chest'" in err and not (tmp_path / f"{label}.toml").exists()
        _one_error_line(err)


# ---------------------------------------------------------------- D2: robot names
@pytest.mark.parametrize("name,match", [
    ("a\x01b", r"name: has the non-printable character U\+0001 at position 1"),
    ("two\nlines", r"name: has the non-printable character U\+000A at position 3"),
    ("tab\there", r"U\+0009"), ("del\x7f", r"U\+007F"), ("a\u2028b", r"U\+2028"), ("zero\u200bwidth", r"U\+200B"),
    (" padded", r"name: must not begin or end with a space, got ' padded'"),
    ("x" * 201, r"name: is 201 characters long, at most 200"),
    ("   ", r"name: expected a non-empty string"),
])
def test_a_robot_name_that_is_not_one_line_of_printable_text_is_refused_by_key(tmp_path, name, match):
    p = _robot_file(tmp_path, lambda d: d.__setitem__("name", name))
    with pytest.raises(RobotFileError, match=match):
        load_robot(p)
    with pytest.raises(InvalidInputError, match=match):        # the writers refuse what the reader would
        dumps_robot(replace(JUSTIN, name=name))
    if name.strip():
        with pytest.raises(RobotFileError, match=match):
            to_urdf(replace(JUSTIN, name=name))


def test_robot_show_of_a_control_character_name_exits_2_naming_the_file_and_key(tmp_path, capsys):
    p = _robot_file(tmp_path, lambda d: d.__setitem__("name", "a\x01b"))
    rc, out, err = _cli(capsys, "robot", "show", p)
    assert rc == 2 and f"{p}: name: has the non-printable character U+0001" in err and out == ""
    _one_error_line(err)
    rc, out, err = _cli(capsys, "robot", "export", p, "--toml", tmp_path / "o.toml", "--urdf", tmp_path / "o.urdf")
    assert rc == 2 and not list(tmp_path.glob("o.*"))


@pytest.mark.parametrize("name", ODD_NAMES)
def test_an_odd_printable_name_round_trips_exactly_through_toml_urdf_and_coupling(name):
    t = replace(JUSTIN, name=name, description=f"about {name}\n\ttab, bell \x07, quote \"")
    back = torso_from_dict(tomllib.loads(dumps_robot(t)))
    assert back == t and back.name == name and back.description == t.description
    xml = to_urdf(t)
    assert ET.fromstring(xml).get("name") == name and chain_from_urdf(xml)["name"] == name
    c = tomllib.loads(dumps_coupling(t))
    assert c["name"] == name and torso_from_urdf(xml, c) == t
    del c["name"]                                   # the name from the URDF alone
    assert torso_from_urdf(xml, c).name == name


@pytest.mark.parametrize("name", ODD_NAMES[:4])
def test_robot_export_of_an_odd_name_writes_files_that_read_back(tmp_path, capsys, name):
    src = _robot_file(tmp_path, lambda d: d.__setitem__("name", name), "src.toml")
    o = tmp_path / "o"
    rc, _, err = _cli(capsys, "robot", "export", src, "--toml", f"{o}.toml", "--urdf", f"{o}.urdf",
                      "--mjcf", f"{o}.xml")
    assert rc == 0, err
    assert tomllib.loads(Path(f"{o}.toml").read_text())["name"] == name and load_robot(f"{o}.toml").name == name
    assert ET.parse(f"{o}.urdf").getroot().get("name") == name
    assert ET.parse(f"{o}.xml").getroot().get("model") == name    # MJCF: well-formed XML, the name escaped
    rc, out, err = _cli(capsys, "robot", "import", f"{o}.urdf", "--coupling", f"{o}.coupling.toml", "-o", f"{o}2.toml")
    assert rc == 0 and load_robot(f"{o}2.toml").name == name, err


def test_toml_strings_of_every_character_read_back_exactly():
    s = "".join(chr(i) for i in range(0x110000) if not 0xD800 <= i <= 0xDFFF)
    assert tomllib.loads(f"a = {toml_string(s, 't')}\n")["a"] == s
    assert tomllib.loads(_dumps({"ä b": 1, "日本": 2})) == {"ä b": 1, "日本": 2}     # non-ASCII keys are quoted


# ---------------------------------------------------------------- D6: deeply nested TOML
@pytest.mark.parametrize("text", ["a = " + "[" * 5000 + "]" * 5000 + "\n", "a = " + "{b = " * 5000 + "1" + "}" * 5000])
def test_a_deeply_nested_toml_file_is_refused_as_malformed_naming_the_file(tmp_path, capsys, text):
    p = tmp_path / "deep.toml"
    p.write_text(text)
    with pytest.raises(RobotFileError, match=r"deep.toml: not valid TOML: arrays or inline tables nested too deeply"):
        read_toml(p)
    for cmd in ("robot", "scene"):
        rc, out, err = _cli(capsys, cmd, "show", p)
        assert rc == 2 and "deep.toml" in err and "not valid TOML" in err and "nested too deeply" in err
        _one_error_line(err)
    with pytest.raises(InvalidInputError, match=r"scene: .*deep.toml: not valid TOML \(arrays or inline tables nested"):
        load_scene(p)


# ---------------------------------------------------------------- D12: degenerate numbers
@pytest.mark.parametrize("edit,match", [
    (lambda d: d["geometry"].__setitem__("l2_m", 1e-300),
     r"geometry.l2_m: must be at least 0.001 m \(1 mm\), got 1e-300 m"),
    (lambda d: d["geometry"].__setitem__("l3_m", 0.0009),
     r"geometry.l3_m: must be at least 0.001 m \(1 mm\), got 0.0009 m"),
    (lambda d: d["mass"].__setitem__("upper_body_weight_n", 0.0),
     r"mass.upper_body_weight_n: the lumped upper body .* at least 9.81 N \(1 kg\), got 0 N: a massless chest"),
    (lambda d: d.__setitem__("mass", {"upper_body_mass_kg": 0.5, "upper_body_izz_kgm2": 1.0}),
     r"mass.upper_body_mass_kg: .* at least 1 kg, got 0.5 kg"),
    (lambda d: d["collision"].__setitem__("payload_forward_m", 0.0),
     r"collision: the payload box \(centre 0 m forward and -0.25 m up .*\) overlaps the chest block .* by 0.05 m"),
    (lambda d: d["collision"].update(payload_forward_m=0.0, payload_up_m=-0.45),
     r"collision: the payload box .* touches link l2 at the standing pose q = \(-10, 20\) deg: it is 0 m from"),
    (lambda d: d["collision"].update(payload_forward_m=0.15, payload_up_m=-0.17, payload_half_height_m=0.05),
     r"touches link l3 at the standing pose q = \(-10, 20\) deg: it is 0.0208 m from the link's axis, "
     r"within its capsule radius 0.08 m"),
    (lambda d: (d.pop("stand"), d["collision"].update(chest_up_m=0.4, chest_half_height_m=0.2, payload_forward_m=0.0)),
     r"touches link l3 \(its end at the TCP\): it is 0.05 m from the link's axis, within its capsule radius 0.08 m"),
])
def test_degenerate_lengths_masses_and_self_colliding_payload_boxes_are_refused_with_the_number(tmp_path, edit, match):
    with pytest.raises(RobotFileError, match=match):
        load_robot(_robot_file(tmp_path, edit))


def test_the_shipped_payload_box_and_a_box_just_clear_of_the_links_are_accepted(tmp_path):
    assert load_robot(_robot_file(tmp_path)) == JUSTIN
    # at the standing pose link l3 ends at the TCP; a box 0.25 m forward of it is clear of both capsules
    assert load_robot(_robot_file(tmp_path, lambda d: d["collision"].update(payload_up_m=-0.45))).collision is not None


def test_export_refuses_before_writing_anything(tmp_path, capsys):
    p = _robot_file(tmp_path, lambda d: d["mass"].__setitem__("upper_body_izz_kgm2", 0.0))   # the MJCF needs izz > 0
    u, m = tmp_path / "u.urdf", tmp_path / "m.xml"
    rc, out, err = _cli(capsys, "robot", "export", p, "--urdf", u, "--mjcf", m)
    assert rc == 2 and "upper_body_izz_kgm2" in err and not u.exists() and not m.exists()
    assert not (tmp_path / "u.coupling.toml").exists()


@pytest.mark.parametrize("flags,match", [
    (["--urdf", "x", "--mjcf", "x"], "--urdf and --mjcf: both name the file 'x': give each output its own path"),
    (["--urdf", "x", "--toml", "x"], "--urdf and --toml: both name the file 'x'"),
    (["--mjcf", "x", "--toml", "./x"], "--mjcf and --toml: both name the file 'x'"),
    (["--urdf", "j.urdf", "--toml", "j.coupling.toml"],
     "--coupling (default: <urdf stem>.coupling.toml) and --toml: both name the file 'j.coupling.toml'"),
    (["--urdf", "j.urdf", "--coupling", "c.toml", "--mjcf", "c.toml"], "--coupling and --mjcf: both name the file"),
    (["--toml", "-", "--mjcf", "-"], "--mjcf and --toml: both name stdout ('-')"),
    (["--urdf", "-"], "--urdf: '-' (stdout) is not supported here"),
    (["--urdf", "u.urdf", "--coupling", "-"], "--coupling: '-' (stdout) is not supported here"),
])
def test_two_outputs_on_one_path_are_refused_naming_both_flags(tmp_path, capsys, monkeypatch, flags, match):
    monkeypatch.chdir(tmp_path)
    rc, out, err = _cli(capsys, "robot", "export", "justin", *flags)
    assert rc == 2 and match in err and list(tmp_path.iterdir()) == []
    _one_error_line(err)


def test_toml_dash_writes_the_robot_file_to_stdout(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    rc, out, err = _cli(capsys, "robot", "export", "justin", "--toml", "-")
    assert rc == 0 and torso_from_dict(tomllib.loads(out)) == JUSTIN and "wrote to stdout (robot file)" in err
    rc, out2, err = _cli(capsys, "robot", "export", "justin", "--mjcf", "-", "--toml", "t.toml")
    assert rc == 0 and ET.fromstring(out2).tag == "mujoco" and load_robot("t.toml") == JUSTIN
    u, c = write_urdf(JUSTIN, tmp_path / "j.urdf")
    rc, out3, err = _cli(capsys, "robot", "import", u, "--coupling", c, "-o", "-")
    assert rc == 0 and torso_from_dict(tomllib.loads(out3)) == JUSTIN and "robot justin" in err
    assert not (tmp_path / "-").exists()


def test_an_output_over_an_input_is_refused(tmp_path, capsys):
    src = _robot_file(tmp_path)
    before = src.read_text()
    rc, _, err = _cli(capsys, "robot", "export", src, "--mjcf", src)
    assert rc == 2 and "--mjcf and NAME|FILE: both name" in err and src.read_text() == before
    u, c = write_urdf(JUSTIN, tmp_path / "j.urdf")
    rc, _, err = _cli(capsys, "robot", "import", u, "--coupling", c, "-o", c)
    assert rc == 2 and "-o and --coupling: both name" in err and tomllib.loads(c.read_text()) == coupling_dict(JUSTIN)


# ---------------------------------------------------------------- D13: output paths name the flag
@pytest.mark.parametrize("flag", ["--toml", "--mjcf", "--urdf"])
def test_an_output_that_is_a_directory_names_the_flag_and_the_given_path(tmp_path, capsys, flag):
    d = tmp_path / "adir"
    d.mkdir()
    rc, out, err = _cli(capsys, "robot", "export", "justin", flag, d)
    assert rc == 2 and f"{flag}: '{d}' is a directory: give the path of the file to write" in err
    assert ".tmp" not in err and list(d.iterdir()) == []
    rc, out, err = _cli(capsys, "robot", "export", "justin", flag, tmp_path / "nodir" / "x")
    assert rc == 2 and f"{flag}: cannot write '{tmp_path / 'nodir' / 'x'}': its directory" in err
    assert "does not exist" in err


def test_import_out_that_is_a_directory_names_the_flag(tmp_path, capsys):
    u, c = write_urdf(JUSTIN, tmp_path / "j.urdf")
    rc, out, err = _cli(capsys, "robot", "import", u, "--coupling", c, "-o", tmp_path)
    assert rc == 2 and f"-o: '{tmp_path}' is a directory" in err and ".tmp" not in err
