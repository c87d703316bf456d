"""`torso execute` from the command line: exit codes, one-line errors, the files it writes read back."""
import json

import mujoco
import numpy as np
import pytest

from torso_planner.execute.files import EXTRA_COLUMNS, read_executed_csv
from torso_planner.cli.main import main
from torso_planner.tasks.lift import LiftTask, solve_lift
from torso_planner.verify.table import COLUMNS, TrajectoryTable


@pytest.fixture(scope="module")
def lift():
    """The nominal demo lift: 10 kg at 0.5 m, time-optimal at +-230 N m (peaks at 99.9 % of both limits)."""
    res = solve_lift(LiftTask(payload_kg=10.0, object_distance_m=0.5, robust=False))
    assert res.ok
    return res


@pytest.fixture(scope="module")
def lift_robust():
    """The same lift retimed robustly (the default: payload +-10 %, 5 N external force, 2 N m headroom)."""
    res = solve_lift(LiftTask(payload_kg=10.0, object_distance_m=0.5))
    assert res.ok
    return res


# ----------------------------------------------------------------- the CLI
def test_cli_within_tolerance_writes_files_that_read_back(lift_robust, tmp_path, capsys):
    src = lift_robust.table.write_csv(tmp_path / "trajectory.csv")
    out = tmp_path / "ex"
    assert main(["execute", str(src), "--out", str(out), "--payload-actual-kg", "11"]) == 0
    text = capsys.readouterr().out
    assert "WITHIN TOLERANCE" in text and "NOT WITHIN" not in text
    ex = read_executed_csv(out / "executed.csv")
    table = TrajectoryTable.read_csv(out / "executed.csv")
    assert len(table) == len(ex.table) == len(ex.extra["tau2_cmd_nm"]) > 3000
    assert set(EXTRA_COLUMNS) <= set(ex.extra)
    doc = json.loads((out / "execution.json").read_text())
    assert doc["status"] == "ok" and doc["metrics"]["ticks"] == len(table)
    assert doc["metrics"]["payload_actual_kg"] == 11.0 and doc["mismatch"]["payload_actual_kg"] == 11.0
    assert abs(table.payload_kg.max() - 11.0) < 1e-12
    assert np.allclose(table.tau[:, 0], ex.extra["tau2_cmd_nm"], atol=1e-5)        # nothing saturated
    assert abs(doc["metrics"]["max_tcp_error_m"] - np.max(np.hypot(*(table.tcp - np.column_stack(
        [ex.extra["x_plan_m"], ex.extra["z_plan_m"]])).T))) < 1e-6
    mujoco.MjModel.from_xml_string((out / "model.xml").read_text())
    assert (out / "execution.png").stat().st_size > 10_000
    assert not (out / "execution.gif").exists()


def test_cli_heavier_payload_exits_1_saying_saturated(lift, tmp_path, capsys):
    src = lift.table.write_csv(tmp_path / "trajectory.csv")
    rc = main(["execute", str(src), "--out", str(tmp_path / "ex"), "--payload-actual-kg", "12"])
    out = capsys.readouterr().out
    assert rc == 1
    assert "NOT WITHIN TOLERANCE (saturated)" in out and "motors saturated for" in out
    assert json.loads((tmp_path / "ex" / "execution.json").read_text())["status"] == "saturated"


def test_cli_gif_is_small(lift, tmp_path, capsys):
    from PIL import Image
    src = lift.table.take(slice(0, 1000)).write_csv(tmp_path / "short.csv")
    main(["execute", str(src), "--out", str(tmp_path / "ex"), "--gif", "--saturation-tol-ms", "50"])
    capsys.readouterr()
    im = Image.open(tmp_path / "ex" / "execution.gif")
    assert 2 <= im.n_frames <= 100 and im.info["duration"] == 50


def _bad_file(tmp_path, kind, lift):
    p = tmp_path / "bad.csv"
    if kind == "no_torque":
        lines = lift.table.take(slice(0, 50)).write_csv(tmp_path / "x.csv").read_text().splitlines()
        cut = len(",".join(COLUMNS[-2:])) + 1
        p.write_text("\n".join(line.rsplit(",", 2)[0] if i else line[:-cut] for i, line in enumerate(lines)) + "\n")
    elif kind == "binary":
        p.write_bytes(b"\x89PNG\r\n\x1a\n\x00\x00\xff\xfe")
    elif kind == "missing":
        return tmp_path / "does-not-exist.csv"
    return p


@pytest.mark.parametrize("args, needle", [
    (["--payload-actual-kg", "nan"], "--payload-actual-kg"),
    (["--payload-actual-kg", "-2"], "--payload-actual-kg"),
    (["--friction-viscous", "-1"], "--friction-viscous"),
    (["--friction-coulomb", "1", "2"], "--friction-coulomb"),
    (["--noise-rad", "nan"], "--noise-rad"),
    (["--noise-rad-s", "-0.1"], "--noise-rad-s"),
    (["--delay-ms", "-1"], "--delay-ms"),
    (["--delay-ms", "inf"], "--delay-ms"),
    (["--tcp-tol-mm", "nan"], "--tcp-tol-mm"),
    (["--bandwidth-hz", "0"], "--bandwidth-hz"),
    (["--torso", "robby"], "robby"),
])
def test_cli_bad_values_exit_2_with_one_line(lift, tmp_path, capsys, args, needle):
    src = lift.table.take(slice(0, 50)).write_csv(tmp_path / "t.csv")
    assert main(["execute", str(src), "--out", str(tmp_path / "ex")] + args) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("torso execute: error: ") and needle in err[0]
    assert "Traceback" not in err[0]


@pytest.mark.parametrize("kind, needle", [("no_torque", "tau2_nm"), ("binary", "bad.csv"), ("missing", "does-not-exist")])
def test_cli_bad_files_exit_2_with_one_line(lift, tmp_path, capsys, kind, needle):
    p = _bad_file(tmp_path, kind, lift)
    assert main(["execute", str(p), "--out", str(tmp_path / "ex")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("torso execute: error: ") and needle in err[0]


def test_cli_friction_flags_reach_the_model(lift, tmp_path, capsys):
    src = lift.table.take(slice(0, 300)).write_csv(tmp_path / "t.csv")
    out = tmp_path / "ex"
    main(["execute", str(src), "--out", str(out), "--friction-viscous", "1", "2", "3", "--friction-coulomb", "0.5",
          "--delay-ms", "2", "--noise-rad", "1e-5", "--seed", "4"])
    assert "delay 2 ms (4 steps); seed 4" in capsys.readouterr().out
    m = mujoco.MjModel.from_xml_string((out / "model.xml").read_text())
    assert np.allclose(m.dof_damping, [1, 2, 3, 0]) and np.allclose(m.dof_frictionloss, [0.5, 0.5, 0.5, 0])
    doc = json.loads((out / "execution.json").read_text())
    assert doc["mismatch"]["friction_viscous_nms_rad"] == [1.0, 2.0, 3.0] and doc["mismatch"]["seed"] == 4


def test_cli_torso_file_is_the_model_mujoco_runs(lift, tmp_path, capsys):
    """--torso FILE (torso_planner.cli.robot_arg): the MJCF is generated from the file's robot, its mass and inertia."""
    from pathlib import Path

    import torso_planner.model
    text = (Path(torso_planner.model.__file__).parent / "robots" / "justin.toml").read_text()
    assert 'name = "justin"' in text and "upper_body_weight_n = 470.0" in text and "upper_body_izz_kgm2 = 1.5" in text
    robot = tmp_path / "heavy.toml"
    robot.write_text(text.replace('name = "justin"', 'name = "heavy"', 1)
                     .replace("upper_body_weight_n = 470.0", "upper_body_weight_n = 520.0")
                     .replace("upper_body_izz_kgm2 = 1.5", "upper_body_izz_kgm2 = 2.25"))
    src = lift.table.take(slice(0, 300)).write_csv(tmp_path / "t.csv")
    out = tmp_path / "ex"
    assert main(["execute", str(src), "--out", str(out), "--torso", str(robot)]) in (0, 1)
    capsys.readouterr()
    m = mujoco.MjModel.from_xml_string((out / "model.xml").read_text())
    chest = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "chest")
    assert m.body_mass[chest] == pytest.approx(520.0 / 9.81, rel=1e-3)
    assert np.allclose(m.body_inertia[chest], 2.25)
    assert json.loads((out / "execution.json").read_text())["torso"] == "heavy"
