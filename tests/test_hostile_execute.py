"""`torso execute` against hostile input: a file is held to its robot before anything is simulated
(D8), the robot is the one the sidecar records and an explicit ``--torso`` must fit the file (D11),
only the control rates the simulator can run are accepted, at once (D12), and a payload ramp in
the file is followed tick by tick in MuJoCo."""
from __future__ import annotations

import csv
import json
import math
import time
from dataclasses import replace

import mujoco
import numpy as np
import pytest

import torso_planner.cli.execute as cli_execute
import torso_planner.execute.simulate as simulate
from torso_planner.cli.main import main
from torso_planner.errors import InvalidInputError
from torso_planner.execute.files import read_executed_csv, recorded_robot
from torso_planner.execute.mismatch import MAX_PAYLOAD_KG
from torso_planner.execute.mjcf import PAYLOAD_BODY, build_mjcf
from torso_planner.execute.reference import table_problem, tcp_mismatch
from torso_planner.execute.simulate import control_substeps, execute
from torso_planner.model.dynamics import TorsoDynamics
from torso_planner.model.torso import Torso
from torso_planner.verify import check_basis
from torso_planner.verify.sidecar import sidecar_path
from torso_planner.verify.table import TrajectoryTable

STAND = (math.radians(-10.0), math.radians(20.0))
"""(q2, q3) of the hand-made tables: Justin's standing pose (low torques)."""


def _at_rest(torso: Torso, t: np.ndarray, payload: np.ndarray, phase) -> TrajectoryTable:
    """A table at rest in the standing pose with the given payload per sample (torques: its gravity)."""
    q = np.zeros((len(t), 4))
    q[:, 1:3] = STAND
    q[:, 3] = -sum(STAND)
    tau = np.array([TorsoDynamics(torso, float(m)).gravity(q[k, :3])[1:] for k, m in enumerate(payload)])
    return TrajectoryTable(t_s=np.asarray(t, dtype=float), phase=np.asarray(phase, dtype=object),
                           payload_kg=np.asarray(payload, dtype=float), tcp=torso.fk(q[:, 1:3]), q=q,
                           dq=np.zeros_like(q), ddq=np.zeros_like(q), tau=tau)


def _one_error_line(capsys, argv) -> str:
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    assert code == 2, (code, out[-500:], err)
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("torso execute: error: "), err
    assert "Traceback" not in err
    return lines[0]


def _edited(src, dst, edits):
    """Copy the CSV ``src`` to ``dst`` with {(row, column): text} replaced (row 1 = the first sample)."""
    rows = list(csv.reader(open(src, newline="")))
    for (row, column), text in edits.items():
        rows[row][rows[0].index(column)] = text
    with open(dst, "w", newline="") as fh:
        csv.writer(fh).writerows(rows)
    return dst


@pytest.fixture
def no_simulation(monkeypatch):
    """Fail the test if the CLI gets as far as simulating."""
    def refuse(*args, **kwargs):
        raise AssertionError("the file was simulated before it was refused")
    monkeypatch.setattr(cli_execute, "execute", refuse)
    monkeypatch.setattr(simulate, "TorsoPlant", refuse)


@pytest.fixture(scope="module")
def rest_csv(tmp_path_factory):
    """1 s at rest in the standing pose, 10 kg from the grasp on (100 Hz), justin, no sidecar."""
    torso = Torso.justin()
    t = np.arange(101) * 0.01
    table = _at_rest(torso, t, np.where(t >= 0.2, 10.0, 0.0), np.where(t >= 0.2, "grasp", "approach"))
    return table.write_csv(tmp_path_factory.mktemp("rest") / "rest.csv")


# ------------------------------------------------------------ D8: the file's columns, before simulating
@pytest.mark.parametrize("edits, needles", [
    ({(30, "payload_kg"): "1e9"}, ["row 30 ", "t = 0.29 s", "payload_kg", "1e+09 kg", "above 1000 kg"]),
    ({(50, "payload_kg"): "1000.5"}, ["row 50 ", "payload_kg", "1000.5 kg"]),
    ({(12, "q1_rad"): "3.9"}, ["row 12 ", "t = 0.11 s", "q1_rad", "223.454 deg", "[-140, 200] deg", "justin"]),
    ({(40, "dq2_rad_s"): "100"}, ["row 40 ", "dq2_rad_s", "100 rad/s", "2 x the q2 speed limit"]),
    ({(60, "dq3_rad_s"): "-5", (20, "payload_kg"): "-0"}, ["row 60 ", "dq3_rad_s", "-5 rad/s"]),
    ({(70, "payload_kg"): "2e3", (80, "q1_rad"): "-3"}, ["row 70 ", "payload_kg"]),   # the first bad row is named
])
def test_implausible_cells_are_refused_before_simulating(rest_csv, tmp_path, capsys, no_simulation, edits, needles):
    p = _edited(rest_csv, tmp_path / "bad.csv", edits)
    t0 = time.perf_counter()
    line = _one_error_line(capsys, ["execute", p, "--out", tmp_path / "ex"])
    assert time.perf_counter() - t0 < 5.0
    assert str(p) in line, line
    for n in needles:
        assert n in line, line
    assert not (tmp_path / "ex").exists()


def test_a_joint_range_names_the_robot_and_allows_a_small_tolerance():
    torso = Torso.justin()
    table = _at_rest(torso, np.arange(5) * 0.01, np.zeros(5), ["approach"] * 5)
    hi = torso.q1_range_rad[1]
    q = table.q.copy()
    q[3, 0] = hi + math.radians(0.3)          # rounding: accepted
    assert table_problem(replace(table, q=q), torso) is None
    q[3, 0] = hi + math.radians(2.0)
    assert table_problem(replace(table, q=q), torso) == (
        "row 4 (t = 0.03 s), column q1_rad: 202.000 deg is outside the q1 range [-140, 200] deg of the robot "
        "justin by 2.000 deg (at most 0.5 deg accepted)")
    # q2 + q3 below Table I (with a consistent TCP, so the kinematics agree)
    q = table.q.copy()
    q[2, 1:3] = (math.radians(-30.0), math.radians(20.0))
    bad = replace(table, q=q, tcp=torso.fk(q[:, 1:3]))
    with pytest.raises(InvalidInputError, match=r"row 3 \(t = 0.02 s\), column q2_rad \+ q3_rad: -10.000 deg is "
                                                r"outside the q2 \+ q3 range \[0, 135\] deg"):
        execute(bad, torso)


def test_the_library_refuses_a_huge_payload_before_building_the_model(monkeypatch):
    torso = Torso.justin()
    table = _at_rest(torso, np.arange(20) * 0.01, np.full(20, 10.0), ["grasp"] * 20)
    table = replace(table, payload_kg=np.where(np.arange(20) >= 7, 1e9, 10.0))
    monkeypatch.setattr(simulate, "TorsoPlant", lambda *a, **k: pytest.fail("simulated"))
    with pytest.raises(InvalidInputError, match=r"table: row 8 \(t = 0.07 s\), column payload_kg: 1e\+09 kg is "
                                                r"above 1000 kg"):
        execute(table, torso)
    tau = table.tau.copy()
    tau[5, 1] = np.nan
    with pytest.raises(InvalidInputError, match=r"row 6 \(t = 0.05 s\), column tau3_nm: nan N m is not a finite"):
        execute(replace(table, payload_kg=np.full(20, 10.0), tau=tau), torso)


def test_the_payload_bound_is_the_planners():
    assert MAX_PAYLOAD_KG == check_basis.MAX_PAYLOAD_KG


# ------------------------------------------------------------ D11: the robot of the sidecar
@pytest.fixture(scope="module")
def other_lift(tmp_path_factory):
    """A lift planned with ``--torso other.toml``: Justin with 0.28 m links (0.3 m), 5 kg at 0.5 m."""
    d = tmp_path_factory.mktemp("other")
    assert main(["robot", "export", "justin", "--toml", str(d / "j.toml")]) == 0
    text = (d / "j.toml").read_text()
    assert 'name = "justin"' in text and "l2_m = 0.3\n" in text and "l3_m = 0.3\n" in text
    robot = d / "other.toml"
    robot.write_text(text.replace('name = "justin"', 'name = "other"').replace("l2_m = 0.3\n", "l2_m = 0.28\n")
                     .replace("l3_m = 0.3\n", "l3_m = 0.28\n"))
    code = main(["lift", "--object-distance-m", "0.5", "--payload-kg", "5", "--seed", "0", "--torso", str(robot),
                 "--rate-hz", "250", "--no-figures", "--out", str(d / "lift")])
    assert code == 0 and (d / "lift" / "trajectory.csv").is_file()
    return robot, d / "lift" / "trajectory.csv"


def test_without_torso_the_sidecars_robot_is_executed(other_lift, tmp_path, capsys):
    robot, traj = other_lift
    right = main(["execute", str(traj), "--out", str(tmp_path / "right"), "--torso", str(robot)])
    capsys.readouterr()
    code = main(["execute", str(traj), "--out", str(tmp_path / "ex")])
    out = capsys.readouterr().out
    assert code == right == 0, out
    assert " on other (MuJoCo" in out
    doc = json.loads((tmp_path / "ex" / "execution.json").read_text())
    assert doc["torso"] == "other" and doc["metrics"]["max_tcp_error_m"] < 1e-3
    assert (tmp_path / "ex" / "model.xml").read_text() == (tmp_path / "right" / "model.xml").read_text()
    torso, side = recorded_robot(traj)
    assert side == sidecar_path(traj) and (torso.name, torso.l2_m, torso.l3_m) == ("other", 0.28, 0.28)


def test_an_explicit_torso_that_contradicts_the_file_is_refused(other_lift, tmp_path, capsys, no_simulation):
    _, traj = other_lift
    line = _one_error_line(capsys, ["execute", traj, "--out", tmp_path / "ex", "--torso", "justin"])
    assert line.startswith(f"torso execute: error: --torso: justin (robot 'justin') does not fit {traj}: the "
                           f"file's TCP (x_m, z_m) is "), line
    mm = float(line.split(" is ", 1)[1].split(" mm ", 1)[0])
    assert 30.0 < mm < 60.0, line                     # 2 x 20 mm shorter links
    assert "from the forward kinematics of the robot justin at row " in line and "(at most 1 mm accepted)" in line
    assert f"its sidecar {sidecar_path(traj)} records the robot 'other': run without --torso to use it" in line
    assert not (tmp_path / "ex").exists()


def test_a_file_without_its_sidecar_or_with_anothers_is_refused(other_lift, tmp_path, capsys):
    robot, traj = other_lift
    alone = tmp_path / "alone.csv"
    alone.write_bytes(traj.read_bytes())
    line = _one_error_line(capsys, ["execute", alone, "--out", tmp_path / "ex"])
    assert f"{alone}: the file's TCP (x_m, z_m) is " in line and "of the robot justin" in line
    assert "no sidecar" in line and "--torso FILE|NAME" in line
    # the right robot given explicitly: it runs (the check is not the sidecar's)
    capsys.readouterr()
    assert main(["execute", str(alone), "--out", str(tmp_path / "ok"), "--torso", str(robot)]) == 0
    capsys.readouterr()
    # a justin file next to the other robot's sidecar
    table = TrajectoryTable.read_csv(traj)
    swapped = replace(table, tcp=Torso.justin().fk(table.q[:, 1:3])).write_csv(tmp_path / "swapped.csv")
    sidecar_path(swapped).write_bytes(sidecar_path(traj).read_bytes())
    line = _one_error_line(capsys, ["execute", swapped, "--out", tmp_path / "ex"])
    assert "of the robot other at row" in line and "does not belong to this sidecar" in line, line
    assert not (tmp_path / "ex").exists()


def test_an_unreadable_sidecar_is_named(rest_csv, tmp_path, capsys, no_simulation):
    p = tmp_path / "t.csv"
    p.write_bytes(rest_csv.read_bytes())
    sidecar_path(p).write_text('{"robot": {"geometry": {"l2_m": -1}}}')
    line = _one_error_line(capsys, ["execute", p, "--out", tmp_path / "ex"])
    assert str(sidecar_path(p)) in line and "the recorded robot is not valid" in line, line


# ------------------------------------------------------------ D12: the control rate, up front
@pytest.mark.parametrize("rate, nearest", [("20000", "2000"), ("3000", "2000"), ("300", "333.333 and 285.714"),
                                           ("800", "1000 and 666.667"), ("5", "10"), ("1999", "2000 and 1000")])
def test_a_rate_the_simulator_cannot_run_is_refused_at_once(tmp_path, capsys, rate, nearest):
    t0 = time.perf_counter()
    line = _one_error_line(capsys, ["execute", tmp_path / "not-read.csv", "--out", tmp_path / "ex",
                                    "--control-rate-hz", rate])
    assert time.perf_counter() - t0 < 2.0
    assert line.startswith(f"torso execute: error: --control-rate-hz: {rate} Hz: the control period "), line
    assert ("must be a whole number of physics steps of 0.5 ms, so the accepted rates are 2000 Hz / n for "
            "n = 1..200: 2000, 1000, 666.667, 500, 400, ..., 10.0503, 10 Hz") in line
    assert line.endswith(f"(nearest: {nearest} Hz)"), line


def test_the_library_refuses_the_rate_before_resampling(monkeypatch):
    torso = Torso.justin()
    table = _at_rest(torso, np.arange(5) * 0.01, np.zeros(5), ["approach"] * 5)
    monkeypatch.setattr(simulate, "build_reference", lambda *a, **k: pytest.fail("resampled"))
    with pytest.raises(InvalidInputError, match=r"control_rate_hz: 20000 Hz: .* whole number of physics steps"):
        execute(table, torso, control_rate_hz=20000.0)


def test_every_divisor_of_the_physics_rate_is_accepted():
    assert control_substeps(1000.0) == (2, 1000.0) and control_substeps(10.0) == (200, 10.0)
    assert control_substeps(2000.0) == (1, 2000.0)
    n, rate = control_substeps(666.667)                 # 2000 / 3, as typed
    assert n == 3 and rate == pytest.approx(2000.0 / 3.0, rel=1e-15)
    for bad in (9.9, 1500.0, 2001.0):
        with pytest.raises(InvalidInputError, match="control_rate_hz"):
            control_substeps(bad)


def test_the_help_says_which_rates_work(capsys):
    with pytest.raises(SystemExit):
        main(["execute", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert "2000 / n Hz for n = 1..200" in text and "whole number n of the 0.5 ms physics steps" in text


def test_a_third_of_the_physics_rate_runs(rest_csv, tmp_path, capsys):
    assert main(["execute", str(rest_csv), "--out", str(tmp_path / "ex"), "--control-rate-hz", "666.667"]) == 0
    assert "controller 666.667 Hz" in capsys.readouterr().out
    ex = read_executed_csv(tmp_path / "ex" / "executed.csv").table
    assert np.allclose(np.diff(ex.t_s), 0.0015, atol=2e-9)


# ------------------------------------------------------------ the payload column, sample by sample
def _mass_per_step(monkeypatch):
    """Record MuJoCo's payload mass at every physics step."""
    seen, real = [], mujoco.mj_step

    def step(model, data, *args):
        seen.append(float(model.body_mass[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, PAYLOAD_BODY)]))
        return real(model, data, *args)
    monkeypatch.setattr(mujoco, "mj_step", step)
    return seen


def test_a_payload_ramp_is_followed_tick_by_tick(tmp_path, capsys, monkeypatch):
    """0 -> 10 kg linearly over 0.5 s at rest, written every 50 ms: MuJoCo carries the ramp, not steps."""
    torso = Torso.justin()
    t = np.arange(15) * 0.05                               # 0 .. 0.7 s
    ramp = lambda s: 10.0 * np.clip(np.asarray(s) / 0.5, 0.0, 1.0)  # noqa: E731
    src = _at_rest(torso, t, ramp(t), ["grasp"] * len(t)).write_csv(tmp_path / "ramp.csv")
    seen = _mass_per_step(monkeypatch)
    assert main(["execute", str(src), "--out", str(tmp_path / "ex")]) == 0, capsys.readouterr()
    capsys.readouterr()
    ex = read_executed_csv(tmp_path / "ex" / "executed.csv").table
    period = 1e-3
    slope = 10.0 / 0.5
    assert np.abs(ex.payload_kg - ramp(ex.t_s)).max() <= slope * period       # within one control period
    assert len(np.unique(np.round(ex.payload_kg, 9))) > 400                   # a ramp, not 11 steps
    assert ex.payload_kg[250] == pytest.approx(5.0, abs=1e-9)
    steps = np.asarray(seen).reshape(len(ex), 2)                              # 2 physics steps per tick
    assert np.array_equal(steps[:, 0], steps[:, 1])
    assert np.allclose(steps[:, 0], ex.payload_kg, rtol=0, atol=1e-9)         # MuJoCo's mass = the column


def test_a_ramp_is_scaled_to_the_actual_payload_and_a_phase_change_still_steps(monkeypatch):
    torso = Torso.justin()
    t = np.arange(15) * 0.05
    pay = np.where(t < 0.1, 0.0, 10.0 * np.clip((t - 0.1) / 0.5, 0.0, 1.0))
    pay[2] = 2.0                                            # the grasp: the load steps to 2 kg at t = 0.1 s
    pay = np.maximum(pay, np.where(t >= 0.1, 2.0, 0.0))
    phase = np.where(t < 0.1, "approach", "grasp")
    seen = _mass_per_step(monkeypatch)
    ex = execute(_at_rest(torso, t, pay, phase), torso, payload_actual_kg=12.0)
    planned = np.interp(ex.t_s, t, pay)
    planned[ex.t_s < 0.1] = 0.0                             # held across the change of phase, not interpolated
    assert np.allclose(ex.payload_kg, 1.2 * planned, rtol=0, atol=1e-9)
    assert ex.payload_kg[99] == 0.0 and ex.payload_kg[100] == pytest.approx(2.4)
    assert np.allclose(np.asarray(seen)[::2], ex.payload_kg, rtol=0, atol=1e-9)


def test_tcp_mismatch_is_none_for_the_robots_own_kinematics():
    torso = Torso.justin()
    table = _at_rest(torso, np.arange(3) * 0.01, np.zeros(3), ["approach"] * 3)
    assert tcp_mismatch(table, torso) is None
    assert tcp_mismatch(table, replace(torso, name="long", l3_m=0.302)) is not None
    assert tcp_mismatch(table, replace(torso, name="close", l3_m=0.3009)) is None


@pytest.mark.parametrize("name", ['a"b<c>&d', "x--y", "&amp;", "justin"])
def test_mjcf_escapes_the_robot_name(name):
    """Any robot name gives an MJCF MuJoCo parses, whose model name is the robot's name unchanged."""
    xml = build_mjcf(replace(Torso.justin(), name=name))
    model = mujoco.MjModel.from_xml_string(xml)
    assert bytes(model.names).split(b"\x00")[0].decode() == name
