"""Record golden outputs of fixed-seed ``torso`` runs, normalized so that two recordings of the same
code are byte-identical (``tests/test_golden.py`` compares a fresh recording with ``expected/``).

Usage::

    python tests/golden/record.py OUTDIR              # normalized outputs -> OUTDIR
    python tests/golden/record.py OUTDIR --keep-raw RAW   # also keep the raw run directories in RAW
    python tests/golden/record.py OUTDIR --only lift-empty,capability

Every run goes through the command line only: the ``torso`` executable next to ``sys.executable``,
a subprocess whose working directory is a scratch directory, with a relative ``--out`` (so that no
absolute path reaches the outputs). For each run, ``OUTDIR/<run>/`` holds

* ``cli.txt``: the command, its exit code and its stdout with the timing figures masked
  (``MASKED``; stderr is not kept: warnings and log lines are not behaviour);
* the run's text outputs, normalized (images, GIFs, the sweep's SQLite database and the ``.lock``
  files, which hold a pid, are skipped):

  - JSON: the run-dependent keys removed (``DROP_KEYS`` anywhere, ``DROP_RECORD_KEYS`` in sweep
    records, ``DROP_SUMMARY_KEYS`` in a sweep's ``summary.json``, ``DROP_CAPABILITY_KEYS`` in
    capability.json), re-serialized with indent 1; everything else kept in its order and with its
    exact float repr;
  - sweep ``runs.jsonl``: each record normalized like JSON, the lines sorted by (index, run_id)
    (the workers append in completion order);
  - sweep ``runs.csv``: the columns of ``DROP_RECORD_KEYS`` removed;
  - OMPL ``*.log``: the host, date, platform, OMPL version and collection-time lines masked, and
    the timing run properties (``time``, ``plan time``, ...) masked in every run line;
  - anything else (trajectory CSV, scene TOML files, ...): byte for byte.

Which keys are run-dependent was found by diffing two raw recordings (``--keep-raw``) of the same
tree, leaf by leaf: exactly the wall-clock timings (``timings_s`` of trajectory.json and
execution.json; ``map_s``/``total_s`` of capability.json; ``session_wall_s``, ``outputs_s``,
``session.wall_s``, ``session.runs_per_s`` and ``scenes.phase_plan_ms`` of a sweep summary; the
``*_s`` timing fields and ``phase_plan_s`` of a sweep record) and a sweep record's ``worker``
(host:pid), plus the order of runs.jsonl. Also removed although constant on one machine: the
``environment`` block of trajectory.json (python version, machine) and, in the OMPL logs, the
host, date, platform line and OMPL version. Paths cannot differ: every run writes to a relative
``--out`` in a scratch directory (any absolute scratch path would read ``<WORK>``).

The subprocesses get a pinned environment (PYTHONHASHSEED=0, single-threaded BLAS, the Agg
matplotlib backend, TZ=UTC, LC_ALL=C.UTF-8); the outputs were also identical without it. The runs
that really plan with OMPL get a 10 s time limit (``TL``) so that a loaded machine cannot hit it.
"""
from __future__ import annotations

import argparse
import csv
import io
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

TORSO = Path(sys.executable).parent / "torso"
MASK = "MASKED"


@dataclass(frozen=True)
class Run:
    """One ``torso`` invocation: ``name`` is its output directory (relative to the scratch dir)."""
    name: str
    args: tuple[str, ...]
    has_out: bool = True          # "--out NAME" appended
    timeout_s: float = 120.0


INPUTS = ("moves.toml",)
"""Files next to this script that runs read (copied into the scratch directory first)."""
TL = "10"
"""OMPL time limit per phase [s] of the runs that really plan with OMPL (RRTConnect, KPIECE1: they stop at
the first exact solution, so the limit changes no output unless it is hit). The default 1 s is hit on a
loaded machine (a scene phase takes up to ~0.4 s here), which would make the recording depend on load."""

RUNS: tuple[Run, ...] = (
    # the canonical empty-world lift, default (robust) retiming, CSV at the default 1 kHz
    Run("lift-empty", ("lift", "--object-distance-m", "0.5", "--payload-kg", "10", "--seed", "0",
                       "--no-figures")),
    # robust lift, other distance and payload (CSV at 250 Hz to keep the golden files small)
    Run("lift-robust-0.4m-15kg", ("lift", "--object-distance-m", "0.4", "--payload-kg", "15", "--seed", "0",
                                  "--robust", "default", "--rate-hz", "250", "--no-figures")),
    # the paper's exact region: no margins, nominal (non-robust) retiming
    Run("lift-margins-none", ("lift", "--object-distance-m", "0.4", "--payload-kg", "15", "--seed", "0",
                              "--margins", "none", "--robust", "none", "--rate-hz", "250", "--no-figures")),
    # always plan with OMPL (RRTConnect, seeded) instead of the straight TCP segment
    Run("lift-no-direct", ("lift", "--object-distance-m", "0.6", "--payload-kg", "8", "--seed", "7", "--no-direct",
                           "--time-limit-s", TL, "--rate-hz", "250", "--no-figures")),
    # a scene lift (collision re-check at every sample)
    Run("lift-scene-in-bin", ("lift", "--scene", "in-bin", "--payload-kg", "10", "--seed", "0",
                              "--time-limit-s", TL, "--rate-hz", "250", "--no-figures")),
    # pick and place
    Run("lift-place-table", ("lift", "--scene", "place-table", "--place", "on-table", "--payload-kg", "10",
                             "--seed", "0", "--time-limit-s", TL, "--rate-hz", "250", "--no-figures")),
    # a general move planned with OMPL among obstacles carrying 6 kg, and a task file of three moves
    Run("plan-move", ("plan", "--start", "0,0.59,0", "--goal", "0.3,0.35,40", "--payload-kg", "6", "--scene",
                      "under-table", "--no-direct", "--seed", "0", "--time-limit-s", TL, "--rate-hz", "250",
                      "--no-figures")),
    Run("plan-sequence", ("plan", "--task", "moves.toml", "--rate-hz", "250", "--no-figures")),   # INPUTS
    # re-verification of written trajectories (reads the files of the runs above)
    Run("check-lift-empty", ("check", "lift-empty/trajectory.csv"), has_out=False),
    Run("check-place-table", ("check", "lift-place-table/trajectory.csv"), has_out=False),
    Run("check-plan-sequence", ("check", "plan-sequence/trajectory.csv"), has_out=False),
    # MuJoCo execution of the robust lift with seeded mismatch (payload +10 %, noise, 2 ms delay)
    Run("execute-robust", ("execute", "lift-robust-0.4m-15kg/trajectory.csv", "--payload-actual-kg", "16.5",
                           "--noise-rad", "2e-5", "--noise-rad-s", "2e-3", "--delay-ms", "2", "--seed", "3",
                           "--control-rate-hz", "500", "--no-view")),
    # capability map on a coarse grid (50 mm), with planned confirmations every 200 mm
    Run("capability", ("capability", "--d-min-m", "0.3", "--d-max-m", "0.7", "--step-mm", "50",
                       "--confirm-step-mm", "200", "--jobs", "1", "--no-figures")),
    # the shipped small lift sweep (24 runs) and the small scene sweep (12 runs, OMPL always)
    Run("bench-small", ("bench", "small", "--jobs", "2", "--no-progress", "--no-plots")),
    Run("bench-scenes-small", ("bench", "scenes-small", "--time-limit-s", TL, "--jobs", "2", "--no-progress",
                               "--no-plots")),
)

# ---------------------------------------------------------------------------------------------
# what is run-dependent (found by diffing two raw recordings of the same tree)

DROP_KEYS = frozenset({
    "timings_s",        # trajectory.json summary, execution.json: wall-clock seconds per stage
    "environment",      # trajectory.json: python version, machine
})
"""Keys removed wherever they occur in a JSON output."""

DROP_RECORD_KEYS = frozenset({
    "grasp_s", "plan_s", "retime_s", "verify_s", "total_s", "wall_s",   # timings
    "phase_plan_s",     # a JSON string of per-phase planning times
    "worker",           # "host:pid" of the worker that ran the record
})
"""Keys of a sweep record (runs.jsonl line, runs.csv column) removed."""

DROP_SUMMARY_KEYS = {
    # sweep summary.json: session wall time, throughput, output-writing time, per-phase plan times
    (): frozenset({"session_wall_s", "outputs_s"}),
    ("session",): frozenset({"wall_s", "runs_per_s"}),
    ("scenes",): frozenset({"phase_plan_ms"}),
}
"""Keys removed from a sweep's summary.json at a given path of parent keys."""

DROP_CAPABILITY_KEYS = frozenset({"map_s", "total_s"})
"""Top-level keys of capability.json removed (wall-clock seconds)."""

SKIP_SUFFIXES = (".png", ".gif", ".jpg", ".jpeg", ".svg", ".pdf", ".mp4", ".db", ".sqlite", ".npz", ".npy")
SKIP_NAMES = frozenset({".lock"})

OMPL_TIMING_PROPERTIES = frozenset({"time REAL", "plan time REAL", "retime time REAL", "verify time REAL",
                                    "grasp time REAL", "wall time REAL"})
"""Run properties of the OMPL logs that are wall-clock times (benchmarks/ompl_log.py RUN_PROPERTIES)."""

# ---------------------------------------------------------------------------------------------
# stdout masking

_NUM = r"[-+]?\d+(?:\.\d+)?"


def mask_stdout(text: str) -> str:
    """Mask the timing figures of a command's stdout (everything else is kept verbatim)."""
    out = []
    in_plan_times = False
    for line in text.splitlines():
        if in_plan_times and not line.startswith("  "):
            in_plan_times = False
        if line.startswith("timings:"):
            # "timings: grasp 5.8 ms, plan 1.1 ms, ..., total 519.1 ms"
            line = re.sub(rf"{_NUM} ms\b", f"{MASK} ms", line)
        elif " this session ran " in line:
            # "sweep small: ...; this session ran 24 (0 resumed) in 6.9 s = 3.5 runs/s on local x2"
            line = re.sub(rf"\bin {_NUM} s = {_NUM} runs/s", f"in {MASK} s = {MASK} runs/s", line)
        elif line.startswith("executed ") and re.search(rf" in {_NUM} s$", line):
            # execute: "executed X.csv: 2043 ticks, 4.084 s on justin (...) in 0.31 s"
            line = re.sub(rf" in {_NUM} s$", f" in {MASK} s", line)
        elif re.search(r"\bmap in .* s\b", line) and "distances" in line:
            # capability: "9 distances 0.3-0.7 m, 3 settings: map in 2.6 s, 5.4 s with the planned confirmations"
            line = re.sub(rf"map in {_NUM} s, {_NUM} s with", f"map in {MASK} s, {MASK} s with", line)
            line = re.sub(rf"map in {_NUM} s\b", f"map in {MASK} s", line)
        elif in_plan_times:
            # "  in-bin: RRTConnect 8.0 / 196.9 (n=4); KPIECE1 5.9 / 10.1 (n=4)"
            line = re.sub(rf"{_NUM} / {_NUM}", f"{MASK} / {MASK}", line)
        if line.startswith("plan time per motion phase"):
            in_plan_times = True
        out.append(line)
    return "\n".join(out) + ("\n" if text.endswith("\n") else "")


# ---------------------------------------------------------------------------------------------
# normalizers

def _drop(obj, keys=DROP_KEYS):
    """``obj`` without the keys ``keys`` at any depth (dict order kept)."""
    if isinstance(obj, dict):
        return {k: _drop(v, keys) for k, v in obj.items() if k not in keys}
    if isinstance(obj, list):
        return [_drop(v, keys) for v in obj]
    return obj


def _dumps(obj) -> str:
    return json.dumps(obj, indent=1, ensure_ascii=False, allow_nan=True) + "\n"


def _record(rec: dict) -> dict:
    return _drop({k: v for k, v in rec.items() if k not in DROP_RECORD_KEYS})


def normalize_json(rel: Path, text: str) -> str:
    obj = json.loads(text)
    if rel.name == "summary.json" and isinstance(obj, dict) and "spec_hash" in obj:
        for path, keys in DROP_SUMMARY_KEYS.items():
            node = obj
            for p in path:
                node = node.get(p) if isinstance(node, dict) else None
            if isinstance(node, dict):
                for k in keys:
                    node.pop(k, None)
    if rel.name == "capability.json" and isinstance(obj, dict):
        for k in DROP_CAPABILITY_KEYS:
            obj.pop(k, None)
    return _dumps(_drop(obj))


def normalize_jsonl(text: str) -> str:
    recs = [_record(json.loads(line)) for line in text.splitlines() if line.strip()]
    recs.sort(key=lambda r: (int(r.get("index", 0)), str(r.get("run_id", ""))))
    return "".join(json.dumps(r, ensure_ascii=False, allow_nan=True) + "\n" for r in recs)


def normalize_runs_csv(text: str) -> str:
    rows = list(csv.reader(io.StringIO(text, newline="")))
    if not rows:
        return text
    keep = [i for i, h in enumerate(rows[0]) if h not in DROP_RECORD_KEYS]
    buf = io.StringIO(newline="")
    w = csv.writer(buf, lineterminator="\r\n" if "\r\n" in text else "\n")    # the file's own line ends
    for row in rows:
        w.writerow([row[i] if i < len(row) else "" for i in keep])
    return buf.getvalue()


def normalize_ompl_log(text: str) -> str:
    """Mask the run-dependent parts of an OMPL benchmark log (grammar: benchmarks/ompl_log.py)."""
    lines = text.split("\n")
    out = []
    props: list[str] = []
    reading_props = 0
    block = 0          # index of the current <<<| ... |>>> block
    in_block = False
    for line in lines:
        if line.startswith("OMPL version "):
            line = f"OMPL version {MASK}"
        elif line.startswith("Running on "):
            line = f"Running on {MASK}"
        elif line.startswith("Starting at "):
            line = f"Starting at {MASK}"
        elif line == "<<<|":
            in_block = True
            block += 1
        elif line == "|>>>":
            in_block = False
        elif in_block and block == 2:
            # the platform block: "Linux-...; x86_64; 2 cores"
            line = MASK
        elif line.endswith(" seconds spent to collect the data"):
            line = f"{MASK} seconds spent to collect the data"
        elif reading_props:
            props.append(line)
            reading_props -= 1
        elif re.fullmatch(r"\d+ properties for each run", line):
            reading_props = int(line.split()[0])
            props = []
        elif props and line.endswith("; "):
            vals = line.split("; ")[:-1]
            if len(vals) == len(props):
                vals = [MASK if p in OMPL_TIMING_PROPERTIES else v for p, v in zip(props, vals)]
                line = "".join(v + "; " for v in vals)
        out.append(line)
    return "\n".join(out)


def normalize_file(src: Path, rel: Path, work: Path) -> bytes | None:
    """The normalized bytes of one output file, or None to skip it."""
    if rel.name in SKIP_NAMES or rel.suffix.lower() in SKIP_SUFFIXES:
        return None
    data = src.read_bytes()
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError:
        return None                        # binary: not a golden text output
    if str(work) in text:
        text = text.replace(str(work), "<WORK>")
    if rel.suffix == ".json":
        text = normalize_json(rel, text)
    elif rel.suffix == ".jsonl":
        text = normalize_jsonl(text)
    elif rel.name == "runs.csv":
        text = normalize_runs_csv(text)
    elif rel.suffix == ".log" and rel.parent.name == "ompl":
        text = normalize_ompl_log(text)
    return text.encode("utf-8")


# ---------------------------------------------------------------------------------------------

def _env() -> dict:
    env = dict(os.environ)
    env.update(PYTHONHASHSEED="0", OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1", MKL_NUM_THREADS="1",
               NUMEXPR_NUM_THREADS="1", MPLBACKEND="Agg", TZ="UTC", LC_ALL="C.UTF-8")
    return env


def run_one(run: Run, work: Path, outdir: Path) -> float:
    cmd = [str(TORSO), *run.args] + (["--out", run.name] if run.has_out else [])
    t0 = time.perf_counter()
    try:
        proc = subprocess.run(cmd, cwd=work, env=_env(), capture_output=True, text=True, timeout=run.timeout_s)
        rc, stdout = proc.returncode, proc.stdout
    except subprocess.TimeoutExpired as e:
        rc = "timeout"
        stdout = e.stdout.decode() if isinstance(e.stdout, bytes) else (e.stdout or "")
        proc = None
    dt = time.perf_counter() - t0
    dest = outdir / run.name
    dest.mkdir(parents=True, exist_ok=True)
    stdout = stdout.replace(str(work), "<WORK>")
    shown = " ".join(["torso", *run.args] + (["--out", run.name] if run.has_out else []))
    (dest / "cli.txt").write_text(f"$ {shown}\nexit code: {rc}\n--- stdout ---\n{mask_stdout(stdout)}",
                                  encoding="utf-8")
    if proc is not None and proc.returncode != 0 and proc.stderr:
        print(f"  [{run.name}] stderr (not recorded):\n{proc.stderr[-2000:]}", file=sys.stderr)
    src_root = work / run.name
    if run.has_out and src_root.is_dir():
        for src in sorted(p for p in src_root.rglob("*") if p.is_file()):
            rel = src.relative_to(src_root)
            data = normalize_file(src, rel, work)
            if data is None:
                continue
            target = dest / rel
            target.parent.mkdir(parents=True, exist_ok=True)
            target.write_bytes(data)
    return dt


def _fresh_dir(path: Path) -> None:
    """Create ``path`` empty; an existing directory is emptied only when it holds nothing but run
    directories of a previous recording (never an arbitrary directory)."""
    if path.exists():
        names = {r.name for r in RUNS}
        if not path.is_dir() or any(p.name not in names or not p.is_dir() for p in path.iterdir()):
            raise ValueError(f"{path} exists and is not a previous recording (only run directories "
                             f"{sorted(names)}); remove it or choose another directory")
        for p in path.iterdir():
            shutil.rmtree(p)
    path.mkdir(parents=True, exist_ok=True)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("outdir", type=Path, help="directory for the normalized outputs (emptied first)")
    ap.add_argument("--keep-raw", type=Path, default=None,
                    help="run in this directory and keep the raw outputs (default: a temporary directory)")
    ap.add_argument("--only", default=None, help="comma-separated run names (default: all)")
    args = ap.parse_args(argv)
    if not TORSO.exists():
        print(f"record.py: no torso executable at {TORSO}", file=sys.stderr)
        return 2
    runs = RUNS
    if args.only:
        names = set(args.only.split(","))
        unknown = names - {r.name for r in RUNS}
        if unknown:
            print(f"record.py: unknown runs {sorted(unknown)}; known: {[r.name for r in RUNS]}", file=sys.stderr)
            return 2
        runs = tuple(r for r in RUNS if r.name in names)
    outdir = args.outdir.resolve()
    try:
        _fresh_dir(outdir)
        if args.keep_raw is not None:
            work = args.keep_raw.resolve()
            _fresh_dir(work)
    except ValueError as e:
        print(f"record.py: {e}", file=sys.stderr)
        return 2
    if args.keep_raw is not None:
        tmp = None
    else:
        tmp = tempfile.TemporaryDirectory(prefix="torso-golden-")
        work = Path(tmp.name).resolve()
    t_all = time.perf_counter()
    work.mkdir(parents=True, exist_ok=True)
    for name in INPUTS:                    # input files the runs name relative to the scratch directory
        shutil.copy(Path(__file__).resolve().parent / name, work / name)
    try:
        for run in runs:
            dt = run_one(run, work, outdir)
            print(f"{run.name}: {dt:.1f} s", file=sys.stderr)
    finally:
        if tmp is not None:
            tmp.cleanup()
    print(f"recorded {len(runs)} runs into {outdir} in {time.perf_counter() - t_all:.1f} s", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
