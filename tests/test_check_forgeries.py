"""`torso check` never calls a forged or mismatched file VALID (issue: a validity check users can trust).

Every forgery is written to disk and checked through the CLI, as a user's CI would; the expected
outcome is INVALID (exit 1) or unreadable (exit 2) with a message naming what is wrong.
"""
import csv
import json

import numpy as np
import pytest

from torso_planner.cli.main import main
from torso_planner.verify.table import TrajectoryTable


def _lift(out, *args):
    rc = main(["lift", "--no-figures", "--out", str(out), *args])
    assert rc == 0
    return out


@pytest.fixture(scope="module")
def lifts(tmp_path_factory):
    base = tmp_path_factory.mktemp("forge")
    return {"10": _lift(base / "l10", "--payload-kg", "10", "--object-distance-m", "0.5"),
            "0": _lift(base / "l0", "--payload-kg", "0", "--object-distance-m", "0.5")}


def _rows(path):
    return list(csv.reader(open(path)))


def _write_rows(path, rows):
    with open(path, "w", newline="") as fh:
        csv.writer(fh).writerows(rows)
    return path


def _pair(tmp_path, csv_rows, sidecar: dict | str | None, name="trajectory"):
    f = _write_rows(tmp_path / f"{name}.csv", csv_rows)
    if sidecar is not None:
        (tmp_path / f"{name}.json").write_text(sidecar if isinstance(sidecar, str) else json.dumps(sidecar))
    return f


def _check(capsys, *args):
    rc = main(["check", *map(str, args)])
    cap = capsys.readouterr()
    assert "Traceback" not in cap.err and "internal error" not in cap.err
    return rc, cap.out + cap.err


def _relabel(rows, fn):
    j = rows[0].index("phase")
    out = [rows[0]]
    for r in rows[1:]:
        r = list(r)
        r[j] = fn(r[j])
        out.append(r)
    return out


def _set_column(rows, column, fn):
    j = rows[0].index(column)
    return [rows[0]] + [r[:j] + [fn(r)] + r[j + 1:] for r in rows[1:]]


@pytest.mark.parametrize("relabel", [lambda p: {"grasp": "Grasp", "lift": "Lift"}.get(p, p), lambda p: "approach"])
def test_a_0_kg_plan_beside_a_10_kg_sidecar_with_relabelled_phases_is_invalid(lifts, tmp_path, capsys, relabel):
    side = json.loads((lifts["10"] / "trajectory.json").read_text())
    rows = _relabel(_rows(lifts["0"] / "trajectory.csv"), relabel)
    side["csv"]["rows"] = len(rows) - 1          # even with a matching row count
    f = _pair(tmp_path, rows, side)
    rc, out = _check(capsys, f)
    assert rc == 1 and "INVALID" in out and "phase" in out


def test_a_0_kg_plan_with_the_right_labels_and_payload_column_fails_on_torque(lifts, tmp_path, capsys):
    """The 0 kg plan of the same task, payload column set to 10 kg: the recomputed torques exceed."""
    side = json.loads((lifts["10"] / "trajectory.json").read_text())
    rows = _rows(lifts["0"] / "trajectory.csv")
    rows = _set_column(rows, "payload_kg", lambda r: "0" if r[1] == "approach" else "10")
    side["csv"]["rows"] = len(rows) - 1
    side["summary"]["duration_s"] = float(rows[-1][0])
    rc, out = _check(capsys, _pair(tmp_path, rows, side))
    assert rc == 1 and "torque_recomputed" in out


@pytest.mark.parametrize("column,value", [("payload_kg", "1e308"), ("ddq2_rad_s2", "1e308"),
                                          ("ddq2_rad_s2", "-1e308"), ("dq3_rad_s", "1e300")])
def test_overflowing_cells_are_unreadable(lifts, tmp_path, capsys, column, value):
    rows = _rows(lifts["10"] / "trajectory.csv")
    j = rows[0].index(column)
    rows[100][j] = value
    rc, out = _check(capsys, _pair(tmp_path, rows, None), "--no-sidecar")
    assert rc == 2 and column in out and "magnitude" in out


def test_a_huge_but_representable_acceleration_is_invalid_not_valid(lifts, tmp_path, capsys):
    rows = _rows(lifts["10"] / "trajectory.csv")
    j = rows[0].index("ddq2_rad_s2")
    rows[100][j] = "1e11"
    rc, out = _check(capsys, _pair(tmp_path, rows, None), "--no-sidecar")
    assert rc == 1 and "INVALID" in out


def test_payload_flag_out_of_range_is_bad_input(lifts, capsys):
    for v in ("1e308", "-1", "nan", "inf"):
        rc, out = _check(capsys, lifts["10"] / "trajectory.csv", "--payload-kg", v)
        assert rc == 2 and "--payload-kg" in out


def test_an_explicit_torso_wins_over_the_sidecar(lifts, capsys):
    rc, out = _check(capsys, lifts["10"] / "trajectory.csv", "--torso", "justin-conservative")
    assert rc == 1 and "[-140, 140]" in out and "(--torso)" in out
    assert "looser than the robot's" in out                 # the sidecar's 230 N m are not applied


def test_a_sidecar_cannot_loosen_the_robots_limits(lifts, tmp_path, capsys):
    """A 12 kg claim on the 10 kg plan exceeds 230 N m; a sidecar with +-1e9 N m must not hide that."""
    side = json.loads((lifts["10"] / "trajectory.json").read_text())
    side["tau_limits_nm"] = [[-1e9, 1e9], [-1e9, 1e9]]
    side["task"]["payload_kg"] = 12.0
    rows = _set_column(_rows(lifts["10"] / "trajectory.csv"), "payload_kg",
                       lambda r: "0" if r[1] == "approach" else "12")
    f = _pair(tmp_path, rows, side)
    rc, out = _check(capsys, f)
    assert rc == 1 and "torque_recomputed" in out
    assert "looser than the robot's" in out and "tau2 [-230, 230]" in out
    rc, out = _check(capsys, f, "--tau-limit-nm", "1e4")    # an explicit flag is applied as given
    assert "tau2 [-10000, 10000]" in out and "(--tau-limit-nm)" in out


@pytest.mark.parametrize("edit", [
    lambda s: s["task"].__setitem__("payload_kg", None),
    lambda s: s["task"].__setitem__("payload_kg", float("nan")),
    lambda s: s["task"].__setitem__("payload_kg", "10"),
    lambda s: s["task"].__setitem__("payload_kg", True),
    lambda s: s.__setitem__("task", [1, 2]),
    lambda s: s.__setitem__("task", None),
    lambda s: s.__setitem__("tau_limits_nm", "230"),
    lambda s: s.__setitem__("tau_limits_nm", [[0, 230], [-230, 230]]),
    lambda s: s.__setitem__("tau_limits_nm", [[-230, 230]]),
    lambda s: s["task"].__setitem__("accel_limit_rad_s2", "fast"),
    lambda s: s["task"].__setitem__("torso", "atlas"),
    lambda s: s["csv"].__setitem__("rows", "3589"),
    lambda s: s.__setitem__("summary", None),
])
def test_wrong_typed_sidecars_are_unreadable(lifts, tmp_path, capsys, edit):
    side = json.loads((lifts["10"] / "trajectory.json").read_text())
    edit(side)
    f = _pair(tmp_path, _rows(lifts["10"] / "trajectory.csv"), json.dumps(side))
    rc, out = _check(capsys, f)
    assert rc == 2 and "trajectory.json" in out


@pytest.mark.parametrize("text", ["[1, 2]", "5", "null", "{", "\x00\x01binary"])
def test_a_sidecar_that_is_not_an_object_is_unreadable(lifts, tmp_path, capsys, text):
    f = _pair(tmp_path, _rows(lifts["10"] / "trajectory.csv"), text)
    rc, out = _check(capsys, f)
    assert rc == 2 and "sidecar" in out


def test_a_file_cut_after_its_approach_is_invalid(lifts, tmp_path, capsys):
    rows = _rows(lifts["10"] / "trajectory.csv")
    approach = [r for r in rows[1:] if r[1] == "approach"]
    f = _pair(tmp_path, [rows[0]] + approach, (lifts["10"] / "trajectory.json").read_text())
    rc, out = _check(capsys, f)
    assert rc == 1 and "rows" in out and "missing grasp, lift" in out


def test_a_stale_sidecar_of_a_failed_run_is_invalid(lifts, tmp_path, capsys):
    side = json.loads((lifts["10"] / "trajectory.json").read_text())
    side["summary"]["status"] = "goal_unreachable"
    f = _pair(tmp_path, _rows(lifts["10"] / "trajectory.csv"), side)
    rc, out = _check(capsys, f)
    assert rc == 1 and "goal_unreachable" in out


def test_a_failed_lift_removes_the_previous_success_outputs(tmp_path, capsys):
    out = tmp_path / "o"
    assert main(["lift", "--payload-kg", "5", "--out", str(out)]) == 0
    assert (out / "trajectory.csv").exists() and (out / "torques.png").exists()
    assert main(["lift", "--payload-kg", "40", "--out", str(out)]) == 1
    assert not (out / "trajectory.csv").exists() and not (out / "torques.png").exists()
    assert json.loads((out / "trajectory.json").read_text())["summary"]["status"] == "goal_unreachable"
    capsys.readouterr()


def test_a_second_writer_into_the_same_out_is_refused(tmp_path, capsys):
    from torso_planner.files import locked_directory
    out = tmp_path / "busy"
    out.mkdir()
    with locked_directory(out, "a test"):
        import subprocess
        import sys
        p = subprocess.run([sys.executable, "-m", "torso_planner.cli.main", "lift", "--payload-kg", "5", "--no-figures",
                            "--out", str(out)], capture_output=True, text=True, timeout=120)
    assert p.returncode == 2 and "another process is writing" in p.stderr and "Traceback" not in p.stderr
    assert not (out / "trajectory.csv").exists()


@pytest.mark.parametrize("text,msg", [
    ('t_s,phase\n"0.0,approach\n', "missing column"),
    (None, "line"),                                         # an unterminated quote in a data row
    ("x" * (140 * 1024), "not a valid CSV"),                 # a 140 KiB field
])
def test_malformed_csv_is_unreadable_with_one_line(lifts, tmp_path, capsys, text, msg):
    f = tmp_path / "bad.csv"
    if text is None:
        raw = (lifts["10"] / "trajectory.csv").read_text().splitlines()
        raw[5] = raw[5].replace("approach", '"approach', 1)
        text = "\n".join(raw[:8]) + "\n"
    elif text.startswith("x"):
        head = (lifts["10"] / "trajectory.csv").read_text().splitlines()[0]
        text = head + "\n" + text + "\n"
    f.write_text(text)
    rc, out = _check(capsys, f)
    assert rc == 2 and msg in out and len([ln for ln in out.splitlines() if ln.strip()]) == 1


def test_a_bom_prefixed_csv_is_read(lifts, tmp_path, capsys):
    f = tmp_path / "bom.csv"
    f.write_bytes(b"\xef\xbb\xbf" + (lifts["10"] / "trajectory.csv").read_bytes())
    rc, out = _check(capsys, f, "--no-sidecar")
    assert rc == 0, out


def test_rounded_time_stamps_are_accepted_and_rounding_is_recorded(lifts, tmp_path, capsys):
    """The file's own rounding is part of the tolerance: t rounded to 6 decimals (1 us) still passes."""
    rows = _rows(lifts["10"] / "trajectory.csv")
    rows = _set_column(rows, "t_s", lambda r: f"{float(r[0]):.6f}")
    f = _pair(tmp_path, rows, (lifts["10"] / "trajectory.json").read_text())
    rc, out = _check(capsys, f)
    assert rc == 0, out
    tab = TrajectoryTable.read_csv(f)
    assert np.allclose(tab.rounding.t_s, 5e-7)


def test_shrunk_accelerations_are_caught_even_with_rounded_times(lifts, tmp_path, capsys):
    rows = _rows(lifts["10"] / "trajectory.csv")
    rows = _set_column(rows, "t_s", lambda r: f"{float(r[0]):.6f}")
    for c in ("ddq1_rad_s2", "ddq2_rad_s2", "ddq3_rad_s2", "ddq4_rad_s2"):
        rows = _set_column(rows, c, lambda r, j=rows[0].index(c): repr(0.97 * float(r[j])))
    f = _pair(tmp_path, rows, None)
    rc, out = _check(capsys, f, "--no-sidecar")
    assert rc == 1 and "kinematic_consistency=" in out


def _zero_acceleration_forgery(rows, spelling):
    """Every ddq cell written as ``spelling`` (a zero) and the torque columns recomputed for ddq = 0:
    the inertial torque hidden, the file otherwise self-consistent."""
    from torso_planner.model.dynamics import TorsoDynamics
    from torso_planner.model.torso import Torso
    head, body = rows[0], rows[1:]
    col = {c: j for j, c in enumerate(head)}
    q = np.array([[float(r[col[f"q{j}_rad"]]) for j in (1, 2, 3)] for r in body])
    dq = np.array([[float(r[col[f"dq{j}_rad_s"]]) for j in (1, 2, 3)] for r in body])
    m = np.array([float(r[col["payload_kg"]]) for r in body])
    tau = np.empty((len(body), 3))
    for kg in np.unique(m):
        k = m == kg
        tau[k] = TorsoDynamics(Torso.justin(), float(kg)).inverse_dynamics(q[k], dq[k], np.zeros((k.sum(), 3)))
    for r, t in zip(body, tau):
        for j in (1, 2, 3, 4):
            r[col[f"ddq{j}_rad_s2"]] = spelling
        r[col["tau2_nm"]], r[col["tau3_nm"]] = f"{t[1]:.6f}", f"{t[2]:.6f}"
    return [head] + body


@pytest.mark.parametrize("spelling, named", [("0e3", "consistency dq vs ddq"), ("0.0", "precision ddq1")])
def test_zero_accelerations_that_claim_a_coarse_rounding_are_invalid(lifts, tmp_path, capsys, spelling, named):
    """A review's forgery: "0e3" read as +-500 rad/s^2 made the consistency check blind, and torso check
    said VALID. Now a zero without fraction digits is exact, and a cell coarser than the finest precision
    checked ("0.0": +-0.05) is a violation of its own."""
    rows = _zero_acceleration_forgery(_rows(lifts["10"] / "trajectory.csv"), spelling)
    f = _pair(tmp_path, rows, (lifts["10"] / "trajectory.json").read_text())
    rc, out = _check(capsys, f)
    assert rc == 1 and "INVALID" in out and named in out, out


def test_an_easier_problem_does_not_fail(tmp_path, capsys):
    """At +-1e4 N m the retimer is speed-limited and starts with a burst of acceleration: the
    exported file must still verify (the rest-boundary sample keeps the acceleration jump visible)."""
    out = tmp_path / "easy"
    assert main(["lift", "--tau-limit-nm", "1e4", "--no-figures", "--out", str(out)]) == 0
    rc, text = _check(capsys, out / "trajectory.csv", "--tau-limit-nm", "1e4")
    assert rc == 0, text


@pytest.mark.parametrize("flag,value", [("--grasp-dwell-s", None), ("--time-limit-s", "1e10"),
                                        ("--rate-hz", "1e6"), ("--payload-kg", "1e308"), ("--gridpoints", "10000000")])
def test_lift_bounds_are_bad_input_with_the_bound(tmp_path, capsys, flag, value):
    if value is None:
        (tmp_path / "t.json").write_text('{"grasp_dwell_s": 1e6}')
        args = ["--task", str(tmp_path / "t.json")]
    else:
        args = [flag, value]
    assert main(["lift", *args, "--no-figures", "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "must be" in err and len(err.strip().splitlines()) == 1


def test_an_inline_robot_table_named_justin_cannot_loosen_justins_limits(tmp_path, capsys):
    """A task may carry its robot as a table; one that carries a shipped robot's name is held to that
    robot, so a table 'justin' with +-300 N m does not make a 300 N m trajectory valid for Justin."""
    from torso_planner.model.torso import Torso
    from torso_planner.model.robot_file import torso_to_dict
    from torso_planner.tasks.export import export_result
    from torso_planner.tasks.lift import LiftTask, solve_lift
    strong = torso_to_dict(Torso.justin(300.0))
    for name, want in (("justin", 1), ("strong-justin", 0)):
        strong["name"] = name
        res = solve_lift(LiftTask(torso=dict(strong), payload_kg=20.0, object_distance_m=0.45))
        assert res.ok, res.reason
        assert np.abs(res.table.tau).max() > 235.0            # uses the extra torque
        out = tmp_path / name
        export_result(res, out, figures_too=False)
        rc, text = _check(capsys, out / "trajectory.csv")
        assert rc == want, text
        if name == "justin":
            assert "shipped robot 'justin'" in text and "looser than robot justin" in text
        else:
            assert "the sidecar task's own robot table" in text
