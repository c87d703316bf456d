"""`torso execute` against bad input: every value, file and model MuJoCo rejects ends as one line
"torso execute: error: ..." naming the value, with exit code 2 and no traceback."""
from __future__ import annotations

import csv
from dataclasses import replace

import pytest

import torso_planner.execute.simulate as simulate
from torso_planner.execute.mjcf import build_mjcf
from torso_planner.execute.plant import TorsoPlant
from torso_planner.model.torso import Torso
from torso_planner.errors import BackendError, InvalidInputError
from torso_planner.cli.main import main
from torso_planner.tasks.lift import LiftTask, solve_lift


@pytest.fixture(scope="module")
def short_csv(tmp_path_factory):
    res = solve_lift(LiftTask(payload_kg=10.0, object_distance_m=0.5))
    assert res.ok
    return res.table.take(slice(0, 120)).write_csv(tmp_path_factory.mktemp("bad") / "t.csv")


def _one_error_line(capsys, argv) -> str:
    code = main(["execute", *map(str, argv)])
    out, err = capsys.readouterr()
    assert code == 2, (code, out[-500:], err)
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("torso execute: error: "), err
    assert "Traceback" not in err
    return lines[0]


@pytest.mark.parametrize("args, needles", [
    (["--seed", "-1"], ["--seed", "-1"]),
    (["--control-rate-hz", "3000"], ["--control-rate-hz", "whole number of physics steps"]),
    (["--control-rate-hz", "nan"], ["--control-rate-hz", "nan"]),
    (["--hold-s", "-1"], ["--hold-s", "-1"]),
    (["--tau1-limit-nm", "nan"], ["--tau1-limit-nm", "nan"]),
    (["--tau1-limit-nm", "-5"], ["--tau1-limit-nm", "-5"]),
    (["--friction-viscous", "nan"], ["--friction-viscous", "nan"]),
    (["--friction-coulomb", "1", "-1", "1"], ["--friction-coulomb[1]", "-1"]),
    (["--payload-actual-kg", "inf"], ["--payload-actual-kg", "inf"]),
    (["--noise-rad", "1"], ["--noise-rad", "0.5"]),
    (["--delay-ms", "200"], ["--delay-ms", "0.2"]),
    (["--saturation-tol-ms", "-1"], ["--saturation-tol-ms"]),
    (["--table1-tol-deg", "nan"], ["--table1-tol-deg", "nan"]),
    (["--damping-ratio", "nan"], ["--damping-ratio", "nan"]),
])
def test_bad_values_name_the_flag_and_the_value(short_csv, tmp_path, capsys, args, needles):
    line = _one_error_line(capsys, [short_csv, "--out", tmp_path / "ex", *args])
    for n in needles:
        assert n in line, line
    assert not (tmp_path / "ex" / "execution.json").exists()


def _edited(src, tmp_path, column: str, row: int, value: str):
    rows = list(csv.reader(open(src, newline="")))
    rows[row][rows[0].index(column)] = value
    p = tmp_path / f"bad_{column}.csv"
    with open(p, "w", newline="") as fh:
        csv.writer(fh).writerows(rows)
    return p


@pytest.mark.parametrize("column, value", [("tau2_nm", "nan"), ("tau3_nm", "inf"), ("q2_rad", "1e400"),
                                           ("payload_kg", "-1")])
def test_bad_cells_name_the_line_and_column(short_csv, tmp_path, capsys, column, value):
    p = _edited(short_csv, tmp_path, column, 7, value)
    line = _one_error_line(capsys, [p, "--out", tmp_path / "ex"])
    assert str(p) in line and column in line and value in line, line
    assert ("line 8" if value != "-1" else "sample 7") in line, line


def test_a_file_with_only_a_header_or_nothing(short_csv, tmp_path, capsys):
    header = open(short_csv).readline()
    (tmp_path / "h.csv").write_text(header)
    (tmp_path / "e.csv").write_text("")
    assert "needs at least 2 samples" in _one_error_line(capsys, [tmp_path / "h.csv", "--out", tmp_path / "ex"])
    assert "empty" in _one_error_line(capsys, [tmp_path / "e.csv", "--out", tmp_path / "ex"])


def test_a_torso_mujoco_cannot_model_is_named_before_compiling():
    with pytest.raises(InvalidInputError, match=r"upper_body_mass_kg: 0 kg .*positive mass"):
        build_mjcf(replace(Torso.justin(), upper_body_mass_kg=0.0))
    with pytest.raises(InvalidInputError, match=r"upper_body_izz_kgm2: 0 kg m\^2"):
        build_mjcf(Torso.justin(), upper_body_izz_kgm2=0.0)


def test_an_mjcf_mujoco_rejects_is_one_line_with_the_offending_element():
    xml = build_mjcf(replace(Torso.justin(), upper_body_mass_kg=1e-300))
    with pytest.raises(BackendError) as info:
        TorsoPlant(xml)
    msg = str(info.value)
    assert "\n" not in msg and "does not compile" in msg and "mjMINVAL" in msg
    assert 'name="chest"' in msg and 'mass="1e-300"' in msg


def test_cli_an_mjcf_mujoco_rejects_exits_2(short_csv, tmp_path, capsys, monkeypatch):
    """A generated model MuJoCo refuses (a geom of zero length, injected into the real generator's output)."""
    real = simulate.build_mjcf

    def broken(torso, **kw):
        return real(torso, **kw).replace('fromto="0 0 0 0 0 0.3"', 'fromto="0 0 0 0 0 0"', 1)

    monkeypatch.setattr(simulate, "build_mjcf", broken)
    line = _one_error_line(capsys, [short_csv, "--out", tmp_path / "ex"])
    assert "mujoco: the generated MJCF does not compile" in line and 'fromto="0 0 0 0 0 0"' in line, line
