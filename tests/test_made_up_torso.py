"""A second, made-up torso (l2 != l3, asymmetric ranges and limits) from a robot file: the workspace
equals the joint-space truth, a lift verifies, and `torso check` re-verifies it against that robot."""
import json
import math

import numpy as np
import pytest

from torso_planner.model.load import Load
from torso_planner.model.margins import Margins
from torso_planner.workspace.workspace import Workspace
from torso_planner.workspace.joint_truth import joint_space_valid
from torso_planner.model.robot_file import load_robot

from robot_fixtures import MADE_UP_TOML, edit_file_copy, write_made_up


@pytest.fixture(scope="module")
def robot_file(tmp_path_factory):
    return write_made_up(tmp_path_factory.mktemp("robot"))


@pytest.mark.parametrize("payload,margins", [(0.0, "none"), (12.0, "none"), (25.0, "default"), (5.0, "default")])
def test_the_workspace_equals_the_joint_space_truth(robot_file, payload, margins):
    t = load_robot(robot_file)
    m = Margins.named(margins)
    load = Load.carried(t, payload)
    ws = Workspace(t, load, t.tau_limits_nm, m)
    rng = np.random.default_rng(7)
    pts = rng.uniform(-0.62, 0.62, (200_000, 2))
    truth = joint_space_valid(t, load, t.tau_limits_nm, m, pts)
    got = ws.valid(pts)
    if m.clearance_margin_m == 0.0:
        assert np.array_equal(got, truth)
    else:                          # the Cartesian clearance margin only removes points, near the arcs
        assert not (got & ~truth).any()
        assert (truth & ~got).mean() < 0.05
    assert truth.any() and (~truth).any()


@pytest.fixture(scope="module")
def lift_dir(robot_file, tmp_path_factory):
    from torso_planner.cli.main import main
    out = tmp_path_factory.mktemp("lift")
    rc = main(["lift", "--torso", str(robot_file), "--payload-kg", "5", "--object-distance-m", "0.45",
               "--no-figures", "--out", str(out)])
    assert rc == 0
    return out


def test_a_lift_of_the_made_up_torso_verifies_on_its_own_numbers(robot_file, lift_dir):
    from torso_planner.verify.check import check_file
    from torso_planner.verify.table import TrajectoryTable
    t = load_robot(robot_file)
    tab = TrajectoryTable.read_csv(lift_dir / "trajectory.csv")
    stand = t.fk(np.radians(t.stand_q_deg))
    assert np.allclose(tab.tcp[0], stand, atol=1e-6) and np.allclose(tab.tcp[-1], stand, atol=1e-6)
    assert (np.abs(tab.dq[:, :3]) <= np.array(t.speed_limits_rad_s) * (1 + 1e-6)).all()
    (a, b), (c, d) = t.tau_limits_nm
    assert a <= tab.tau[:, 0].min() and tab.tau[:, 0].max() <= b and c <= tab.tau[:, 1].min() <= tab.tau[:, 1].max() <= d
    assert t.within_joint_limits(tab.q[:, 1:3]).all()
    side = json.loads((lift_dir / "trajectory.json").read_text())
    assert load_robot(robot_file) == __import__("torso_planner.model.robot_file", fromlist=["x"]).torso_from_dict(side["robot"])
    res = check_file(lift_dir / "trajectory.csv")
    assert res.ok and res.basis.torso == t and "sidecar task.torso" in res.basis.torso_source


def _check(capsys, *args):
    from torso_planner.cli.main import main
    rc = main(["check", *map(str, args)])
    cap = capsys.readouterr()
    assert "Traceback" not in cap.err and "internal error" not in cap.err
    return rc, cap.out + cap.err


def _copy(lift_dir, tmp_path, side):
    (tmp_path / "trajectory.csv").write_text((lift_dir / "trajectory.csv").read_text())
    (tmp_path / "trajectory.json").write_text(json.dumps(side))
    return tmp_path / "trajectory.csv"


def test_torso_check_uses_the_robot_the_file_was_planned_for(lift_dir, capsys):
    rc, out = _check(capsys, lift_dir / "trajectory.csv")
    assert rc == 0 and "robot: made-up" in out and "tau2 [-215, 250] N m, tau3 [-190, 240] N m" in out
    assert "80, 110, 95 deg/s" in out
    rc, out = _check(capsys, lift_dir / "trajectory.csv", "--torso", "justin")     # another robot, chosen explicitly
    assert rc == 1 and "planned for a robot with l2_m = 0.34" in out


def test_a_sidecar_whose_robot_differs_from_the_robot_file_is_unreadable(lift_dir, tmp_path, capsys):
    side = json.loads((lift_dir / "trajectory.json").read_text())
    side["robot"]["geometry"]["l2_m"] = 0.30
    rc, out = _check(capsys, _copy(lift_dir, tmp_path, side))
    assert rc == 2 and "robot.l2_m: the trajectory was planned for a robot with l2_m = 0.3" in out


def test_a_sidecar_robot_cannot_loosen_the_robot_files_limits(lift_dir, tmp_path, capsys):
    side = json.loads((lift_dir / "trajectory.json").read_text())
    side["robot"]["joints"]["speed_limits_deg_s"] = [800.0, 800.0, 800.0]
    side["robot"]["actuators"]["tau2_limits_nm"] = [-1e5, 1e5]
    side["tau_limits_nm"] = [[-1e5, 1e5], [-1e5, 1e5]]
    rc, out = _check(capsys, _copy(lift_dir, tmp_path, side))
    assert rc == 0 and "looser than the robot's" in out and "80, 110, 95 deg/s" in out and "tau2 [-215, 250]" in out
    side["robot"]["joints"]["speed_limits_deg_s"] = [80.0, 20.0, 95.0]       # stricter: applied, and the plan fails it
    rc, out = _check(capsys, _copy(lift_dir, tmp_path, side))
    assert rc == 1 and "80, 20, 95 deg/s" in out


def test_a_sidecar_with_a_broken_robot_table_is_unreadable(lift_dir, tmp_path, capsys):
    side = json.loads((lift_dir / "trajectory.json").read_text())
    side["robot"]["geometry"]["l9_m"] = 1.0
    rc, out = _check(capsys, _copy(lift_dir, tmp_path, side))
    assert rc == 2 and "trajectory.json" in out and "geometry.l9_m: unknown key" in out


def test_a_robot_file_changed_after_planning_is_caught(robot_file, lift_dir, tmp_path, capsys):
    side = json.loads((lift_dir / "trajectory.json").read_text())
    moved = tmp_path / "robot.toml"
    moved.write_text(edit_file_copy(MADE_UP_TOML, "upper_body_weight_n", "430.0"))
    side["task"]["torso"] = str(moved)
    rc, out = _check(capsys, _copy(lift_dir, tmp_path, side))
    assert rc == 2 and "robot.upper_body_mass_kg" in out
    side["task"]["torso"] = str(tmp_path / "gone.toml")
    rc, out = _check(capsys, _copy(lift_dir, tmp_path, side))
    assert rc == 2 and "gone.toml': neither a shipped robot" in out


def test_every_sub_command_takes_the_robot_file(robot_file, tmp_path, capsys):
    from torso_planner.cli.main import main
    assert main(["workspace", "--torso", str(robot_file), "--payload-kg", "5", "--out", str(tmp_path / "w.png")]) == 0
    out = capsys.readouterr().out
    assert "F = 449 N" in out and "tau2 [-215, 250] N m, tau3 [-190, 240] N m" in out
    argv = ["capability", "--d-min-m", "0.4", "--d-max-m", "0.45", "--step-mm", "50", "--confirm-step-mm", "0",
            "--settings", "none", "--no-certify", "--no-figures", "--json"]
    assert main(argv + ["--torso", str(robot_file), "--out", str(tmp_path / "c1")]) == 0
    mine = json.loads(capsys.readouterr().out)
    assert main(argv + ["--out", str(tmp_path / "c2")]) == 0
    justin = json.loads(capsys.readouterr().out)
    assert mine["robot"] == "made-up" and justin["robot"] == "justin"
    assert mine["settings"][0]["max_payload_kg"] != justin["settings"][0]["max_payload_kg"]
    assert main(["control", "exp2", "--torso", str(robot_file), "--duration", "0.02", "--out", str(tmp_path / "k")]) == 0
    setup = json.loads((tmp_path / "k" / "exp2_metrics.json").read_text())["setup"]
    assert math.isclose(setup["F_load_n"], 400.0) and setup["tau_limits_nm"] == [[-215.0, 250.0], [-190.0, 240.0]]
    capsys.readouterr()


def test_a_lift_planned_with_a_relative_robot_path_is_checked_from_another_directory(robot_file, tmp_path,
                                                                                      monkeypatch, capsys):
    """The sidecar records the robot file as given (relative); from elsewhere the check needs --torso,
    and says so, instead of failing while parsing the task."""
    from torso_planner.cli.main import main
    work = tmp_path / "work"
    work.mkdir()
    (work / "bot.toml").write_text(robot_file.read_text())
    monkeypatch.chdir(work)
    assert main(["lift", "--torso", "bot.toml", "--payload-kg", "5", "--object-distance-m", "0.45",
                 "--no-figures", "--out", "out"]) == 0
    capsys.readouterr()
    monkeypatch.chdir(tmp_path)
    rc, out = _check(capsys, "work/out/trajectory.csv")
    assert rc == 2 and "'bot.toml'" in out and "give --torso FILE|NAME" in out
    rc, out = _check(capsys, "work/out/trajectory.csv", "--torso", "work/bot.toml")
    assert rc == 0 and "VALID" in out and "robot: made-up" in out
