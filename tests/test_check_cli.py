"""`torso lift` and `torso check` from the command line: files, exit codes, rejection of edited files."""
import csv
import json

import numpy as np
import pytest

from torso_planner.cli.main import main
from torso_planner.verify.table import COLUMNS, TrajectoryTable


@pytest.fixture(scope="module")
def lift_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("lift")
    rc = main(["lift", "--payload-kg", "10", "--object-distance-m", "0.5", "--out", str(out), "--no-figures"])
    assert rc == 0
    return out


def _edit(src, dst, row, column, fn):
    rows = list(csv.reader(open(src)))
    j = rows[0].index(column)
    rows[row][j] = repr(float(fn(float(rows[row][j]))))
    with open(dst, "w", newline="") as fh:
        csv.writer(fh).writerows(rows)
    return dst


def test_lift_writes_csv_with_named_columns_and_sidecar(lift_dir):
    header = next(csv.reader(open(lift_dir / "trajectory.csv")))
    assert tuple(header) == COLUMNS
    side = json.loads((lift_dir / "trajectory.json").read_text())
    for key in ("model", "margins", "tau_limits_nm", "planner", "summary"):
        assert key in side
    assert side["planner"]["seed"] == 0 and side["summary"]["status"] == "ok"
    tab = TrajectoryTable.read_csv(lift_dir / "trajectory.csv")
    assert len(tab) == side["csv"]["rows"]


def test_check_accepts_the_planners_own_output(lift_dir, capsys, tmp_path):
    junit = tmp_path / "r.xml"
    assert main(["check", str(lift_dir / "trajectory.csv"), "--junit", str(junit)]) == 0
    assert "VALID" in capsys.readouterr().out
    assert 'failures="0"' in junit.read_text()


def test_check_rejects_a_pushed_torque(lift_dir, tmp_path, capsys):
    f = _edit(lift_dir / "trajectory.csv", tmp_path / "t.csv", 40, "tau2_nm", lambda v: -235.0)
    assert main(["check", str(f)]) == 1
    out = capsys.readouterr().out
    assert "tau2" in out and "INVALID" in out


def test_check_rejects_a_pushed_angle(lift_dir, tmp_path, capsys):
    f = _edit(lift_dir / "trajectory.csv", tmp_path / "q.csv", 60, "q2_rad", lambda v: np.radians(91.0))
    assert main(["check", str(f)]) == 1
    out = capsys.readouterr().out
    assert "q2" in out


def test_check_with_a_tighter_limit_fails_on_recomputed_torques(lift_dir, capsys):
    assert main(["check", str(lift_dir / "trajectory.csv"), "--tau-limit-nm", "200"]) == 1
    assert "torque_recomputed" in capsys.readouterr().out


def test_check_heavier_payload_override_fails(lift_dir, capsys):
    assert main(["check", str(lift_dir / "trajectory.csv"), "--payload-kg", "30"]) == 1


@pytest.mark.parametrize("mutate,msg", [
    (lambda rows: [r[:3] + r[4:] for r in rows], "missing column"),
    (lambda rows: rows[:1] + [rows[1][:5] + ["nan"] + rows[1][6:]] + rows[2:], "NaN"),
    (lambda rows: rows[:1] + [rows[2], rows[1]] + rows[3:], "not strictly increasing"),
    (lambda rows: rows[:1] + [rows[1][:6] + ["abc"] + rows[1][7:]] + rows[2:], "not a number"),
])
def test_check_malformed_files_exit_2_with_message(lift_dir, tmp_path, capsys, mutate, msg):
    rows = list(csv.reader(open(lift_dir / "trajectory.csv")))
    f = tmp_path / "bad.csv"
    with open(f, "w", newline="") as fh:
        csv.writer(fh).writerows(mutate(rows))
    assert main(["check", str(f)]) == 2
    assert msg in capsys.readouterr().err


def test_check_missing_file_exits_2(tmp_path, capsys):
    assert main(["check", str(tmp_path / "nope.csv")]) == 2
    assert "cannot read" in capsys.readouterr().err


def _suites(junit):
    """{file name: (tests, failures, errors)} of a JUnit report, parsed as a CI server reads it."""
    import xml.etree.ElementTree as ET
    return {s.get("name").removeprefix("torso check "): (int(s.get("tests")), int(s.get("failures")),
                                                          int(s.get("errors")))
            for s in ET.parse(junit).getroot().iter("testsuite")}


def test_check_many_files_reports_each_and_exits_with_the_worst(lift_dir, tmp_path, capsys):
    good = str(lift_dir / "trajectory.csv")
    forged = str(_edit(good, tmp_path / "t.csv", 40, "tau2_nm", lambda v: -235.0))
    junk = tmp_path / "junk.csv"
    junk.write_text("x\n1\n")
    missing = str(tmp_path / "nope.csv")
    junit = tmp_path / "r.xml"
    assert main(["check", good, forged, "--junit", str(junit)]) == 1          # one forged: not valid
    out = capsys.readouterr().out
    assert out.count("VALID: joint limits") == 1 and "INVALID" in out and "2 files: 1 valid, 1 not valid, 0 not checked" in out
    suites = _suites(junit)
    assert suites[good][1:] == (0, 0) and suites[forged][1] >= 1 and suites[forged][2] == 0
    assert main(["check", good, str(junk), forged, missing, good, "--junit", str(junit)]) == 2   # unreadable: the worst
    cap = capsys.readouterr()
    assert "5 files: 2 valid, 1 not valid, 2 not checked" in cap.out
    assert "missing column" in cap.err and "cannot read" in cap.err       # each error named, the others still checked
    suites = _suites(junit)
    assert suites[str(junk)] == (1, 0, 1) and suites[missing] == (1, 0, 1) and suites[good] == (10, 0, 0)
    assert main(["check", good, good]) == 0
    assert "2 files: 2 valid, 0 not valid, 0 not checked" in capsys.readouterr().out


def test_check_many_names_the_file_of_an_error_that_does_not(lift_dir, tmp_path, capsys):
    """An error that is not about the file's contents (a sidecar-less file asked for its scene from the
    sidecar's table, a directory) is prefixed with the file's path when several are checked."""
    from torso_planner.verify.junit import write_junit
    from torso_planner.verify.check import check_file
    good = str(lift_dir / "trajectory.csv")
    folder = tmp_path / "a-directory.csv"
    folder.mkdir()
    assert main(["check", good, str(folder)]) == 2
    err = capsys.readouterr().err
    assert f"torso check: error: {folder}" in err and err.count("torso check: error:") == 1
    one = write_junit(check_file(good), tmp_path / "one.xml", good)       # the one-file call still works
    assert _suites(one) == {good: (10, 0, 0)}


def test_check_of_one_unreadable_file_still_writes_its_junit_error(tmp_path, capsys):
    junit = tmp_path / "r.xml"
    assert main(["check", str(tmp_path / "nope.csv"), "--junit", str(junit)]) == 2
    assert "files:" not in capsys.readouterr().out        # no batch summary for one file
    assert _suites(junit) == {str(tmp_path / "nope.csv"): (1, 0, 1)}


def test_lift_json_summary_and_infeasible_exit_code(tmp_path, capsys):
    assert main(["lift", "--payload-kg", "40", "--json", "--no-figures", "--out", str(tmp_path)]) == 1
    s = json.loads(capsys.readouterr().out)
    assert s["status"] == "goal_unreachable" and "tau2" in s["reason"]


def test_lift_bad_input_exit_2(tmp_path, capsys):
    assert main(["lift", "--payload-kg", "-1", "--out", str(tmp_path)]) == 2
    assert "payload_kg" in capsys.readouterr().err


def test_lift_task_file_reproduces_the_sidecar_run_and_options_override(lift_dir, tmp_path, capsys):
    """`--task trajectory.json` re-runs the same task (identical CSV); an option overrides one field."""
    out = tmp_path / "again"
    assert main(["lift", "--task", str(lift_dir / "trajectory.json"), "--no-figures", "--out", str(out)]) == 0
    assert (out / "trajectory.csv").read_bytes() == (lift_dir / "trajectory.csv").read_bytes()
    toml = tmp_path / "t.toml"
    toml.write_text('payload_kg = 40.0\nobject_distance_m = 0.5\n')
    assert main(["lift", "--task", str(toml), "--json", "--no-figures", "--out", str(tmp_path / "x")]) == 1
    assert json.loads(capsys.readouterr().out.splitlines()[-1])["payload_kg"] == 40.0
    bad = tmp_path / "bad.json"
    bad.write_text('{"payload": 3}')
    assert main(["lift", "--task", str(bad), "--out", str(tmp_path / "y")]) == 2
    assert "unknown field" in capsys.readouterr().err


# ---------------------------------------------------------------- forged files that look self-consistent
from dataclasses import replace  # noqa: E402

from torso_planner.model.torso import Torso  # noqa: E402
from torso_planner.model.dynamics import TorsoDynamics  # noqa: E402
from torso_planner.verify.check import check_file, check_table  # noqa: E402


def _retau(tab, payload_of_row):
    """Recompute the tau columns so that only the physics (not the column comparison) can catch a forgery."""
    torso = Torso.justin()
    tau = np.empty_like(tab.tau)
    for m in np.unique(payload_of_row):
        sel = payload_of_row == m
        tau[sel] = TorsoDynamics(torso, float(m)).inverse_dynamics(tab.q[sel, :3], tab.dq[sel, :3], tab.ddq[sel, :3])[:, 1:]
    return replace(tab, tau=tau)


@pytest.fixture(scope="module")
def table(lift_dir):
    return TrajectoryTable.read_csv(lift_dir / "trajectory.csv")


def test_heavier_payload_with_shrunk_accelerations_is_caught(table):
    """13 kg instead of 10 exceeds the torque limit (the lift is robust to 9-11 kg plus a 5 N push and
    2 N m headroom); shrinking ddq (and re-deriving tau) must not hide it."""
    pay = np.where(table.payload_kg > 0, 13.0, 0.0)
    honest = _retau(replace(table, payload_kg=pay), pay)
    r = check_table(honest, Torso.justin())
    assert not r.ok and r.checks["torque_recomputed"] > 0
    forged = _retau(replace(table, payload_kg=pay, ddq=table.ddq * 0.9), pay)
    r = check_table(forged, Torso.justin())
    assert not r.ok and r.checks["kinematic_consistency"] > 0


def test_sparse_or_gapped_files_are_rejected(table):
    r = check_table(table.take(slice(None, None, 20)), Torso.justin())
    assert not r.ok and any(v.constraint == "sampling" for v in r.violations)


def test_payload_column_must_match_the_task_in_the_sidecar(lift_dir, tmp_path):
    tab = TrajectoryTable.read_csv(lift_dir / "trajectory.csv")
    pay = np.zeros(len(tab))
    forged = _retau(replace(tab, payload_kg=pay), pay)
    forged.write_csv(tmp_path / "trajectory.csv")
    (tmp_path / "trajectory.json").write_text((lift_dir / "trajectory.json").read_text())
    r = check_file(tmp_path / "trajectory.csv")
    assert not r.ok and r.checks["payload"] > 0
    assert check_file(tmp_path / "trajectory.csv", use_sidecar=False).ok      # without the sidecar it is consistent


def test_sidecar_torque_limits_are_used(lift_dir, tmp_path):
    import json
    side = json.loads((lift_dir / "trajectory.json").read_text())
    side["tau_limits_nm"] = [[-200.0, 200.0], [-200.0, 200.0]]
    (tmp_path / "trajectory.json").write_text(json.dumps(side))
    (tmp_path / "trajectory.csv").write_bytes((lift_dir / "trajectory.csv").read_bytes())
    r = check_file(tmp_path / "trajectory.csv")
    assert not r.ok and r.checks["torque_recomputed"] > 0


def test_too_fast_file_is_a_speed_violation_and_truncated_file_not_at_rest(table):
    k = 2.0                                                  # the same path twice as fast
    fast = replace(table, t_s=table.t_s / k, dq=table.dq * k, ddq=table.ddq * k * k)
    fast = _retau(fast, fast.payload_kg)
    r = check_table(fast, Torso.justin(), min_rate_hz=50.0)
    assert not r.ok and r.checks["speed_limits"] > 0
    n = len(table) // 3
    cut = table.take(slice(0, n))
    r = check_table(cut, Torso.justin())
    assert not r.ok and any(v.constraint == "rest at the end" for v in r.violations)


def test_tcp_columns_must_match_fk(table):
    bad = replace(table, tcp=table.tcp + np.array([0.01, 0.0]))
    r = check_table(bad, Torso.justin())
    assert not r.ok and any(v.constraint == "tcp columns" for v in r.violations)


def test_a_100_hz_export_of_a_good_lift_passes_with_a_note(tmp_path, capsys):
    """Coarse files cannot prove their ddq columns, but a correct planner output must not be rejected."""
    out = tmp_path / "l100"
    assert main(["lift", "--payload-kg", "5", "--object-distance-m", "0.4", "--rate-hz", "100", "--no-figures",
                 "--out", str(out)]) == 0
    capsys.readouterr()
    assert main(["check", str(out / "trajectory.csv")]) == 0
    assert "note: sampled at 100 Hz" in capsys.readouterr().out


def test_default_export_is_dense_enough_to_catch_slightly_shrunk_accelerations(table):
    assert np.diff(table.t_s).max() <= 1e-3 + 1e-9
    forged = _retau(replace(table, ddq=table.ddq * 0.95), table.payload_kg)
    r = check_table(forged, Torso.justin())
    assert not r.ok and r.checks["kinematic_consistency"] > 0 and not r.notes
