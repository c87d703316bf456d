"""`torso bench` against hostile input: corrupt stores, binary or wrong-typed specs, absurd durations,
--jobs 0 on Dask, two sweeps into one directory, a --dry-run that must not touch anything, path
names that escape, Dask's log noise, and the shipped specs as package data.

Every bad input must end as one line "torso bench: error: ..." with exit code 2 (never a traceback,
never a hang). Real runs use a 1 payload x 1 draw x 1 planner spec.
"""
from __future__ import annotations

import hashlib
import json
import logging
import os
import signal
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

from torso_planner.sweep.engine import SweepSpec, load_spec
from torso_planner.sweep.local import run_local
from torso_planner.sweep.store import SweepStore
from torso_planner.errors import InvalidInputError
from torso_planner.cli.main import main

ROOT = Path(__file__).resolve().parents[1]
TINY = '[sweep]\nname = "tiny"\npayloads_kg = [0.0]\nplanners = ["RRTConnect"]\ndraws = 1\n'


@pytest.fixture
def tiny(tmp_path) -> Path:
    f = tmp_path / "tiny.toml"
    f.write_text(TINY)
    return f


def _bench(capsys, *argv) -> tuple[int, str, str]:
    code = main(["bench", *map(str, argv)])
    out, err = capsys.readouterr()
    return code, out, err


def _error(capsys, *argv) -> str:
    """Run `torso bench ARGV`, expect exit 2 with one error line; return that line."""
    code, out, err = _bench(capsys, *argv)
    assert code == 2, (code, out, err)
    assert "Traceback" not in err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("torso bench: error: "), err
    return lines[0]


def _tree(path: Path) -> dict:
    """Every file and directory below path: {relative path: (kind, sha1 of contents, mtime_ns)}."""
    out = {}
    for p in sorted(path.rglob("*")):
        st = p.stat()
        digest = hashlib.sha1(p.read_bytes()).hexdigest() if p.is_file() else ""
        out[str(p.relative_to(path))] = (p.is_dir(), digest, st.st_mtime_ns)
    return out


def _record(run_id: str = "0123456789abcdef") -> str:
    return json.dumps({"run_id": run_id, "success": True, "status": "ok"})


# ---------------------------------------------------------------- 1: lines that are JSON but not run records
def test_store_skips_non_record_lines_with_file_and_line(tmp_path, caplog):
    (tmp_path / "runs.jsonl").write_text("\n".join(["5", "[1,2]", "{}", _record(), '{"run_id": 7}',
                                                    '{"run_id": "x", "success": 1, "status": "ok"}', "null"]) + "\n")
    with caplog.at_level(logging.WARNING, logger="torso_planner.sweep.store"):
        st = SweepStore(tmp_path, read_only=True)
    assert st.done_ids() == {"0123456789abcdef"} and st.n_skipped_lines == 6
    msgs = [r.getMessage() for r in caplog.records]
    path = str(tmp_path / "runs.jsonl")
    assert any(m.startswith(f"{path}:1:") and "JSON number" in m for m in msgs), msgs
    assert any(m.startswith(f"{path}:2:") and "JSON array" in m for m in msgs), msgs
    assert any(m.startswith(f"{path}:3:") and "no string run_id" in m for m in msgs), msgs
    assert any("skipped 6 lines" in m for m in msgs), msgs        # more than 5: the rest counted in one warning


def test_resume_with_non_record_lines_runs_and_keeps_them(tmp_path, tiny, capsys, caplog):
    out = tmp_path / "out"
    out.mkdir()
    junk = "5\n[1,2]\n{}\n"
    (out / "runs.jsonl").write_text(junk + '{"run_id": "ab')          # + a torn last line (kill -9 mid-write)
    code, stdout, _ = _bench(capsys, tiny, "--out", out, "--dry-run")
    assert code == 0 and "1 runs, 0 already" in stdout
    code, stdout, err = _bench(capsys, tiny, "--out", out, "--no-plots", "--no-logs", "--no-progress", "--jobs", "1")
    assert code == 0, err
    assert "1/1 runs on disk" in stdout
    lines = (out / "runs.jsonl").read_text().splitlines()
    assert lines[:3] == ["5", "[1,2]", "{}"] and len(lines) == 4     # torn line cut, junk kept, the run appended
    assert json.loads(lines[3])["status"] == "ok"
    assert any("runs.jsonl:3: skipping a line" in r.getMessage() for r in caplog.records)


def test_store_keeps_a_whole_last_record_without_newline_and_foreign_tails(tmp_path):
    (tmp_path / "runs.jsonl").write_text(_record("aaaaaaaaaaaaaaaa") + "\n" + _record("bbbbbbbbbbbbbbbb"))
    st = SweepStore(tmp_path)
    assert st.done_ids() == {"aaaaaaaaaaaaaaaa", "bbbbbbbbbbbbbbbb"}
    assert (tmp_path / "runs.jsonl").read_text().endswith("}\n")
    (tmp_path / "runs.jsonl").write_text("something else")            # not ours: terminated, not destroyed
    SweepStore(tmp_path)
    assert (tmp_path / "runs.jsonl").read_text() == "something else\n"


# ---------------------------------------------------------------- 2: binary and wrong-typed spec files
def test_binary_spec_file_is_refused(tmp_path, capsys):
    f = tmp_path / "bin.toml"
    f.write_bytes(b"\x89PNG\r\n\x1a\n\xff\xfe\x00\x01" * 20)
    line = _error(capsys, f, "--dry-run", "--out", tmp_path / "o")
    assert "spec:" in line and "not a TOML text file" in line and str(f) in line


@pytest.mark.parametrize("entry, key", [
    ("planners = 5", "planners"),
    ("planners = [[\"RRTConnect\"]]", "planners"),
    ("margins = [1]", "margins"),
    ("payloads_kg = true", "payloads_kg"),
    ("payloads_kg = {a = 1}", "payloads_kg"),
    ("tau_limits_nm = {a = 1}", "tau_limits_nm"),
    ("distances_m = [true]", "distances_m"),
    ("distance_range_m = [1]", "distance_range_m"),
    ("azimuth_range_deg = \"wide\"", "azimuth_range_deg"),
    ("draws = \"many\"", "draws"),
    ("seed = 1979-05-27", "seed"),
    ("time_limit_s = true", "time_limit_s"),
    ("run_timeout_s = [30]", "run_timeout_s"),
    ("gridpoints = 2.5", "gridpoints"),
    ("name = 5", "name"),
    ("positions = [\"grid\"]", "positions"),
    ("paired = 1", "paired"),
    ("allow_direct = \"no\"", "allow_direct"),
])
def test_wrong_typed_spec_values_name_the_key(tmp_path, capsys, entry, key):
    f = tmp_path / "s.toml"
    f.write_text(f"[sweep]\n{entry}\n")
    line = _error(capsys, f, "--dry-run", "--out", tmp_path / "o")
    assert f"error: {key}: " in line, line


def test_spec_file_edge_cases(tmp_path, capsys):
    assert "not a regular file" in _error(capsys, tmp_path, "--dry-run")           # a directory
    assert "no such file: nosuch; shipped specs: default, execute, scenes, scenes-objectives, scenes-small, small" in _error(capsys, "nosuch", "--dry-run")
    f = tmp_path / "two.toml"
    f.write_text("draws = 5\n[sweep]\nname = \"x\"\n")                              # a key outside [sweep]
    assert "unknown top-level key(s) draws" in _error(capsys, f, "--dry-run")
    big = tmp_path / "big.toml"
    big.write_bytes(b"# x\n" * (1 << 19))
    assert "bytes" in _error(capsys, big, "--dry-run")
    with pytest.raises(InvalidInputError, match="planners: expected a list of strings"):
        SweepSpec(planners=5)


# ---------------------------------------------------------------- 3: bounded durations
@pytest.mark.parametrize("flag, value, bound", [
    ("--run-timeout-s", "1e308", "86400"), ("--run-timeout-s", "86400.5", "86400"), ("--run-timeout-s", "0", "86400"),
    ("--run-timeout-s", "nan", "86400"), ("--time-limit-s", "1e10", "3600"), ("--time-limit-s", "inf", "3600"),
    ("--time-limit-s", "-1", "3600"),
])
def test_duration_flags_are_bounded(tmp_path, tiny, capsys, flag, value, bound):
    line = _error(capsys, tiny, "--dry-run", "--out", tmp_path / "o", flag, value)
    assert f"error: {flag}: must be in (0, {bound}] s" in line, line


def test_duration_bounds_are_inclusive_and_documented(tmp_path, tiny, capsys):
    code, out, _ = _bench(capsys, tiny, "--dry-run", "--out", tmp_path / "o", "--time-limit-s", "3600",
                          "--run-timeout-s", "86400")
    assert code == 0 and "1 runs" in out
    f = tmp_path / "t.toml"
    f.write_text(TINY + "time_limit_s = 1e10\n")
    assert "error: time_limit_s: must be in (0, 3600] s" in _error(capsys, f, "--dry-run")
    with pytest.raises(SystemExit):
        main(["bench", "--help"])
    help_text = " ".join(capsys.readouterr().out.split())
    assert "in (0, 3600]" in help_text and "in (0, 86400]" in help_text
    import torso_planner.sweep.engine as sweep_mod
    assert "(0, 3600]" in sweep_mod.__doc__ and "(0, 86400]" in sweep_mod.__doc__
    runs = SweepSpec(name="t", payloads_kg=[0.0], planners=["RRTConnect"], draws=1).runs()
    with pytest.raises(InvalidInputError, match="timeout_s"):
        run_local(runs, SweepStore(tmp_path / "lib"), jobs=1, timeout_s=1e308)


# ---------------------------------------------------------------- 4: --jobs 0 with Dask
@pytest.mark.parametrize("jobs", ["0", "-2", "100000"])
def test_dask_jobs_out_of_range_is_refused_at_once(tmp_path, jobs):
    out = tmp_path / "o"
    proc = subprocess.run([sys.executable, "-m", "torso_planner.cli.main", "bench", "small", "--dask", "local", "--jobs", jobs,
                           "--out", str(out), "--no-progress"], capture_output=True, text=True, timeout=60, cwd=ROOT)
    assert proc.returncode == 2, proc.stderr[-2000:]
    assert proc.stderr.strip() == f"torso bench: error: --jobs: expected a positive integer (at most 1024), got {jobs}"
    assert not out.exists()


# ---------------------------------------------------------------- 5: one writer per directory; --dry-run touches nothing
def _hold(out: Path, code: str) -> subprocess.Popen:
    """A process that runs ``code`` (which takes a lock on ``out``), prints 'locked' and waits for stdin."""
    proc = subprocess.Popen([sys.executable, "-c", f"import sys\nfrom pathlib import Path\nout = Path({str(out)!r})\n"
                             f"{code}\n    print('locked', flush=True)\n    sys.stdin.read()"],
                            stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True, cwd=ROOT)
    assert proc.stdout.readline().strip() == "locked"
    return proc


def test_second_sweep_into_the_same_directory_is_refused(tmp_path, tiny, capsys):
    from torso_planner.sweep.lock import LOCK_NAME, LockHolder, SweepLockedError, hold, holder
    out = tmp_path / "out"
    other = _hold(out, "from torso_planner.sweep.lock import hold\nwith hold(out, 'tiny'):")
    try:
        line = _error(capsys, tiny, "--out", out, "--no-progress", "--jobs", "1")
        assert f"another sweep is writing to {out} (pid {other.pid}); wait for it to finish" in line, line
        assert sorted(p.name for p in out.iterdir()) == [LOCK_NAME]      # nothing was run or written
        code, stdout, err = _bench(capsys, tiny, "--out", out, "--dry-run")  # a dry run still reports, and says so
        assert code == 0 and f"(pid {other.pid})" in err
        assert holder(out) == LockHolder(other.pid, "sweep tiny")
        with pytest.raises(SweepLockedError) as info:
            SweepStore(out).append({"run_id": "x"})                     # a library writer is refused too
        assert info.value.pid == other.pid and info.value.owner == "sweep tiny"
    finally:
        os.kill(other.pid, signal.SIGKILL)                               # a killed holder leaves no stale lock
        other.wait()
    assert holder(out) is None
    with hold(out, "again") as d:
        assert d == out and holder(out) == LockHolder(os.getpid(), "sweep again") and holder(out).is_this_process
        assert (out / LOCK_NAME).read_text().strip() == f"pid {os.getpid()}: sweep again"
        SweepStore(out).append(dict(_empty_record(), run_id="y"))        # the holder itself may write


def _empty_record() -> dict:
    from torso_planner.sweep.records import empty_record
    run = SweepSpec(name="t", payloads_kg=[0.0], planners=["RRTConnect"], draws=1).runs()[0]
    return empty_record(run)


def test_a_sweep_and_torso_lift_share_one_lock(tmp_path, tiny, capsys):
    """The sweep's lock is the project's (torso_planner.files.locked_directory): a lift into the same
    directory blocks a sweep, and a sweep blocks a lift."""
    from torso_planner.files import OutputBusyError, locked_directory
    out = tmp_path / "shared"
    out.mkdir()
    lift = _hold(out, "from torso_planner.files import locked_directory\nwith locked_directory(out, 'torso lift'):")
    try:
        line = _error(capsys, tiny, "--out", out, "--no-progress", "--jobs", "1")
        assert f"another process is writing to {out} (pid {lift.pid}: torso lift)" in line, line
    finally:
        os.kill(lift.pid, signal.SIGKILL)
        lift.wait()
    sweep = _hold(out, "from torso_planner.sweep.lock import hold\nwith hold(out, 'tiny'):")
    try:
        with pytest.raises(OutputBusyError, match=f"pid {sweep.pid}: sweep tiny"):
            with locked_directory(out, "torso lift"):
                pass
    finally:
        os.kill(sweep.pid, signal.SIGKILL)
        sweep.wait()


def test_out_that_is_a_file_is_one_error_line(tmp_path, tiny, capsys):
    f = tmp_path / "a_file"
    f.write_text("x")
    line = _error(capsys, tiny, "--out", f, "--no-progress", "--jobs", "1")
    assert "--out: " in line and "exists and is not a directory" in line, line
    assert f.read_text() == "x"


def test_dry_run_creates_and_changes_nothing(tmp_path, tiny, capsys, monkeypatch):
    out = tmp_path / "out"
    out.mkdir()
    (out / "runs.jsonl").write_text(_record() + "\n" + '{"run_id": "torn')
    before = _tree(tmp_path)
    code, stdout, _ = _bench(capsys, tiny, "--out", out, "--dry-run")
    assert code == 0 and "1 runs, 0 already" in stdout
    assert _tree(tmp_path) == before
    monkeypatch.chdir(tmp_path)                                          # default --out: out/sweep/<name>
    code, stdout, _ = _bench(capsys, tiny, "--dry-run")
    code2, _, _ = _bench(capsys, tiny, "--dry-run", "--out", tmp_path / "new" / "dir")
    assert code == code2 == 0 and _tree(tmp_path) == before


# ---------------------------------------------------------------- 6: names that escape
@pytest.mark.parametrize("name", ["../../escape", "..", ".", "a/b", "", "with space", "x" * 101, "naïve"])
def test_unsafe_sweep_names_are_refused(tmp_path, tiny, capsys, monkeypatch, name):
    work = tmp_path / "a" / "b"
    work.mkdir(parents=True)
    monkeypatch.chdir(work)
    line = _error(capsys, tiny, "--dry-run", "--name", name)
    assert "error: --name: expected 1-100 letters, digits" in line, line
    f = tmp_path / "n.toml"
    f.write_text(f"[sweep]\nname = {json.dumps(name)}\n")
    assert "error: name: expected 1-100 letters" in _error(capsys, f, "--dry-run")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a", "n.toml", "tiny.toml"] and not list(work.iterdir())


def test_safe_names_and_file_stems(tmp_path, capsys):
    f = tmp_path / "bad stem.toml"
    f.write_text('[sweep]\nplanners = ["RRTConnect"]\n')
    assert "the file name 'bad stem' is not a valid sweep name" in _error(capsys, f, "--dry-run")
    code, out, _ = _bench(capsys, f, "--dry-run", "--name", "Run-1.v2_x", "--out", tmp_path / "o")
    assert code == 0 and out.startswith("sweep Run-1.v2_x:")


# ---------------------------------------------------------------- 7: Dask's log lines stay hidden
def test_dask_sweep_prints_no_log_noise_or_warnings(tmp_path, tiny):
    pytest.importorskip("distributed")
    out = tmp_path / "o"
    proc = subprocess.run([sys.executable, "-m", "torso_planner.cli.main", "bench", str(tiny), "--dask", "local", "--jobs", "1",
                           "--out", str(out), "--no-progress", "--no-plots", "--no-logs"],
                          capture_output=True, text=True, timeout=120, cwd=ROOT)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert proc.stderr == "", proc.stderr[-3000:]              # no INFO lines, no RuntimeWarning, nothing
    assert "1/1 runs on disk" in proc.stdout


def test_quiet_distributed_respects_verbose():
    from torso_planner.sweep.dask import quiet_distributed
    dlog, root = logging.getLogger("distributed"), logging.getLogger()
    old_d, old_root = dlog.level, root.level
    try:
        dlog.setLevel(logging.INFO)
        root.setLevel(logging.WARNING)
        with quiet_distributed():
            assert dlog.level == logging.WARNING
        assert dlog.level == logging.INFO
        root.setLevel(logging.INFO)                             # torso -v
        with quiet_distributed():
            assert dlog.level == logging.INFO
    finally:
        dlog.setLevel(old_d)
        root.setLevel(old_root)


# ---------------------------------------------------------------- 8: shipped specs are package data
def test_shipped_specs_are_package_data(tmp_path, monkeypatch):
    from torso_planner.sweep.spec_file import shipped_specs
    cfg = tomllib.loads((ROOT / "pyproject.toml").read_text())
    assert "sweeps/*.toml" in cfg["tool"]["setuptools"]["package-data"]["torso_planner.sweep"]
    assert {"default", "small"} <= set(shipped_specs())
    monkeypatch.chdir(tmp_path)
    (tmp_path / "small").mkdir()                                # a directory of that name does not shadow it
    assert load_spec("small").name == "small" and len(load_spec("default").runs()) == 3400


# ---------------------------------------------------------------- figures of a sweep where nothing was planned
def test_plots_of_an_all_failed_sweep(tmp_path):
    from torso_planner.sweep.plots import plot_all
    nan = float("nan")
    recs = [dict(run_id=f"r{i}", planner="RRTConnect", margins="default", tau_limit_nm=230.0, payload_kg=40.0,
                 success=False, status="no_grasp", plan_s=nan, total_s=nan, duration_s=nan, grasp_x_m=nan,
                 grasp_z_m=nan) for i in range(2)]
    files = plot_all(recs, tmp_path)
    assert all(Path(p).stat().st_size > 1000 for p in files.values())
