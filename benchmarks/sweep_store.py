"""Incremental, resumable output of a sweep: one JSON line per finished run, on disk at once.

``SweepStore(out_dir)`` keeps ``runs.jsonl`` in ``out_dir``: every finished run is appended as one
line and flushed + fsynced before the next is accepted, so killing the sweep (Ctrl-C, kill -9, a
power cut) loses at most the runs that were still executing. On restart, ``done_ids()`` lists the
runs already on disk, which the runner skips. A torn last line (a kill in the middle of a write) is
cut off when the store is opened. Runs that crashed, raised or timed out are recorded with that
status (``STATUS_CRASHED``, ``STATUS_ERROR``, ``STATUS_RUN_TIMEOUT``), never dropped, and are not
retried on resume (delete their lines to retry them).

``write_csv`` writes the tidy table (one row per run, every parameter and metric, ``FIELDS``
order), ordered as the sweep lists its runs.
"""
from __future__ import annotations

import csv
import json
import logging
import math
import os
from pathlib import Path

from feasibility.errors import InvalidInputError

log = logging.getLogger(__name__)

STATUS_CRASHED = "crashed"          # the worker process died during the run (segfault, killed, OOM)
STATUS_ERROR = "error"              # solve_lift raised (a bug: expected failures are statuses)
STATUS_RUN_TIMEOUT = "run_timeout"  # the run exceeded the sweep's per-run timeout and was killed
RUN_STATUSES = (STATUS_CRASHED, STATUS_ERROR, STATUS_RUN_TIMEOUT)

PARAM_FIELDS = ("run_id", "index", "draw", "repetition", "payload_kg", "object_distance_m", "object_azimuth_deg",
                "planner", "margins", "tau_limit_nm", "seed", "time_limit_s", "gridpoints")
"""Sweep parameters of a run (the task fields that a sweep varies, and the run's labels)."""

METRIC_FIELDS = ("success", "status", "reason", "failed_phase",
                 "grasp_x_m", "grasp_z_m", "grasp_clearance_m", "path_min_clearance_m", "min_clearance_m",
                 "tcp_path_length_m", "duration_s", "peak_tau2_ratio", "peak_tau3_ratio",
                 "n_validity_checks", "n_direct_phases")
"""Deterministic outcome of a run: equal for equal tasks on any machine (up to float printing)."""

TIMING_FIELDS = ("grasp_s", "plan_s", "retime_s", "verify_s", "total_s", "wall_s", "worker")
"""Wall-clock timings [s] (``total_s``: solve_lift's own; ``wall_s``: around it in the worker) and
the worker that ran it; they differ between repeats."""

FIELDS = PARAM_FIELDS + METRIC_FIELDS + TIMING_FIELDS
"""Columns of the tidy table, in order."""

JSONL_NAME = "runs.jsonl"
CSV_NAME = "runs.csv"


def params_of(run) -> dict:
    """The ``PARAM_FIELDS`` of a ``benchmarks.sweep.Run``."""
    t = run.task
    return {"run_id": run.run_id, "index": run.index, "draw": run.draw, "repetition": run.repetition,
            "payload_kg": t["payload_kg"], "object_distance_m": t["object_distance_m"],
            "object_azimuth_deg": t["object_azimuth_deg"], "planner": t["planner"],
            "margins": t["margins"] if isinstance(t["margins"], str) else "custom",
            "tau_limit_nm": t["tau_limit_nm"], "seed": t["seed"], "time_limit_s": t["time_limit_s"],
            "gridpoints": t["gridpoints"]}


def empty_record(run) -> dict:
    """A record with the run's parameters and every metric missing (NaN / empty)."""
    rec = dict.fromkeys(FIELDS, math.nan)
    rec.update(params_of(run))
    rec.update(success=False, status="", reason="", failed_phase="", n_validity_checks=0, n_direct_phases=0,
               worker="")
    return rec


def failure_record(run, status: str, reason: str, *, wall_s: float = math.nan, worker: str = "") -> dict:
    """The record of a run that crashed, raised or timed out (``RUN_STATUSES``)."""
    if status not in RUN_STATUSES:
        raise InvalidInputError("status", f"expected one of {', '.join(RUN_STATUSES)}, got {status!r}")
    rec = empty_record(run)
    rec.update(status=status, reason=reason, wall_s=wall_s, worker=worker)
    return rec


def _clean(value):
    """JSON-safe scalar: NaN/inf -> None (read back as NaN)."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def _restore(rec: dict) -> dict:
    out = dict.fromkeys(FIELDS, math.nan)
    out.update({k: (math.nan if v is None else v) for k, v in rec.items()})
    return out


class SweepStore:
    """Append-only run records in ``out_dir/runs.jsonl`` (see the module docstring).

    Args:
        out_dir: directory (created).
        fsync: fsync after every record (default True; False only for throwaway output).
    """

    def __init__(self, out_dir, *, fsync: bool = True):
        self.out_dir = Path(out_dir)
        self.out_dir.mkdir(parents=True, exist_ok=True)
        self.path = self.out_dir / JSONL_NAME
        self.fsync = bool(fsync)
        self._records: dict[str, dict] = {}
        self._repair_and_load()
        self._fh = None

    # ------------------------------------------------------------ reading
    def _repair_and_load(self) -> None:
        if not self.path.exists():
            return
        data = self.path.read_bytes()
        good_end = data.rfind(b"\n") + 1          # everything after the last newline is a torn write
        if good_end < len(data):
            log.warning("%s: cutting off a torn last line (%d bytes)", self.path, len(data) - good_end)
            with open(self.path, "r+b") as fh:
                fh.truncate(good_end)
                fh.flush()
                os.fsync(fh.fileno())
        for n, line in enumerate(data[:good_end].splitlines(), 1):
            if not line.strip():
                continue
            try:
                rec = json.loads(line)
            except json.JSONDecodeError:
                log.warning("%s:%d: skipping an unreadable line", self.path, n)
                continue
            self._records[rec["run_id"]] = _restore(rec)

    def done_ids(self) -> set[str]:
        """Ids of the runs on disk (any status)."""
        return set(self._records)

    def records(self, runs=None) -> list[dict]:
        """Records in the order of ``runs`` (those on disk only), or in file order if None."""
        if runs is None:
            return list(self._records.values())
        # the run's parameters (e.g. its index) come from the current spec, the metrics from disk
        return [dict(self._records[r.run_id], **params_of(r)) for r in runs if r.run_id in self._records]

    def __len__(self) -> int:
        return len(self._records)

    # ------------------------------------------------------------ writing
    def append(self, record: dict) -> None:
        """Write one finished run (flush + fsync before returning). A run id already on disk is ignored."""
        rid = record.get("run_id")
        if not rid:
            raise InvalidInputError("record", f"has no run_id: {sorted(record)[:5]}...")
        if rid in self._records:
            log.warning("run %s is already on disk; not writing it twice", rid)
            return
        unknown = set(record) - set(FIELDS)
        if unknown:
            raise InvalidInputError("record", f"unknown field(s) {', '.join(sorted(unknown))}")
        line = json.dumps({k: _clean(record.get(k, math.nan)) for k in FIELDS}, allow_nan=False) + "\n"
        if self._fh is None:
            self._fh = open(self.path, "a", encoding="utf-8")
        self._fh.write(line)
        self._fh.flush()
        if self.fsync:
            os.fsync(self._fh.fileno())
        self._records[rid] = _restore(json.loads(line))

    def close(self) -> None:
        if self._fh is not None:
            self._fh.close()
            self._fh = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def write_csv(self, runs=None, path=None) -> Path:
        """The tidy table (``FIELDS`` columns; NaN as empty cells), in the order of ``runs``."""
        path = Path(path) if path is not None else self.out_dir / CSV_NAME
        tmp = path.with_suffix(path.suffix + ".tmp")
        with open(tmp, "w", newline="", encoding="utf-8") as fh:
            w = csv.DictWriter(fh, fieldnames=FIELDS)
            w.writeheader()
            for rec in self.records(runs):
                w.writerow({k: ("" if isinstance(v, float) and not math.isfinite(v) else v)
                            for k, v in ((k, rec.get(k, math.nan)) for k in FIELDS)})
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
        return path


def read_csv(path) -> list[dict]:
    """Rows of a table written by ``write_csv`` (strings; empty cells for missing values)."""
    with open(path, newline="", encoding="utf-8") as fh:
        return list(csv.DictReader(fh))
