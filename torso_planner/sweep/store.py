"""Incremental, resumable output of a sweep: one JSON line per finished run, on disk at once.

``SweepStore(out_dir)`` keeps ``runs.jsonl`` in ``out_dir``: every finished run is appended as one
line and flushed + fsynced before the next is accepted (the runs that arrived together in one
write and one fsync: ``append_many``), so killing the sweep (Ctrl-C, kill -9, a power cut) loses
at most the runs that were still executing. On restart, ``done_ids()`` lists the
runs already on disk, which the runner skips. A torn last line (a kill in the middle of a write) is
cut off when the store is opened. Any other line that is not a run record (not JSON, or JSON that
is not an object with a string ``run_id``, a boolean ``success`` and a string ``status``: a foreign
or hand-edited file) is skipped with a warning naming the file and the line; it stays in the file,
and its run, if it belongs to the sweep, is run again.

One sweep at a time writes to a directory (``torso_planner.sweep.lock``: the project's directory
lock): while another process holds it, a store repairs nothing and refuses to append
(``SweepLockedError``). ``SweepStore(out_dir, read_only=True)`` reads without creating, repairing
or locking anything (``--dry-run``). Runs that crashed, raised or timed out are recorded with that
status (``sweep_records.RUN_STATUSES``), never dropped, and are not retried on resume (delete
their lines to retry them). The records themselves (fields, statuses) are ``torso_planner.sweep.records``.

``write_csv`` writes the tidy table (one row per run, every parameter and metric, ``FIELDS``
order), ordered as the sweep lists its runs, atomically (``torso_planner.files.atomic_output``).
"""
from __future__ import annotations

import csv
import json
import logging
import math
import os
from pathlib import Path

from torso_planner.errors import InvalidInputError
from torso_planner.files import atomic_output

from torso_planner.sweep.lock import SweepLockedError, other_writer
from torso_planner.sweep.records import FIELDS, run_params_of

log = logging.getLogger(__name__)

_FIELD_SET = frozenset(FIELDS)

JSONL_NAME = "runs.jsonl"
CSV_NAME = "runs.csv"
MAX_LISTED_BAD_LINES = 5
"""Skipped lines listed one warning each when a store is opened; the rest are counted in one more warning."""


def _clean(value):
    """JSON-safe scalar: NaN/inf -> None (read back as NaN)."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


_JSON_KIND = {int: "number", float: "number", str: "string", list: "array", bool: "boolean", type(None): "null"}


def _not_a_record(obj) -> str | None:
    """Why a parsed JSON line is not a run record (None if it is one)."""
    if not isinstance(obj, dict):
        return f"not a run record (a JSON {_JSON_KIND.get(type(obj), type(obj).__name__)}, not an object)"
    rid = obj.get("run_id")
    if not isinstance(rid, str) or not rid:
        return "not a run record (no string run_id)"
    if not isinstance(obj.get("success"), bool):
        return f"not a run record (run {rid}: success is not true/false)"
    if not isinstance(obj.get("status"), str):
        return f"not a run record (run {rid}: status is not a string)"
    return None


_RECORD_START = b'{"run_id": '
"""How every line written by ``SweepStore.append`` starts (a torn write is a prefix of such a line)."""


def _parse_line(line: bytes):
    """(record, None) or (None, why it is skipped)."""
    try:
        obj = json.loads(line)
    except (ValueError, RecursionError) as exc:     # JSONDecodeError, UnicodeDecodeError, nesting too deep
        return None, f"not JSON ({type(exc).__name__})"
    why = _not_a_record(obj)
    return (None, why) if why else (obj, None)


def _restore(rec: dict) -> dict:
    out = dict.fromkeys(FIELDS, math.nan)
    out.update({k: (math.nan if v is None else v) for k, v in rec.items()})
    return out


class SweepStore:
    """Append-only run records in ``out_dir/runs.jsonl`` (see the module docstring).

    Args:
        out_dir: directory (created, unless ``read_only``).
        fsync: fsync after every record (default True; False only for throwaway output).
        read_only: only read: create nothing, repair nothing, ``append`` refuses (e.g. ``--dry-run``,
            or a look at a sweep that is running).
    """

    def __init__(self, out_dir, *, fsync: bool = True, read_only: bool = False):
        self.out_dir = Path(out_dir)
        self.read_only = bool(read_only)
        if not self.read_only:
            self.out_dir.mkdir(parents=True, exist_ok=True)
        self.path = self.out_dir / JSONL_NAME
        self.fsync = bool(fsync)
        self._records: dict[str, dict] = {}
        self.n_skipped_lines = 0
        self._fh = None
        self._repair_and_load()

    # ------------------------------------------------------------ reading
    def _repair_and_load(self) -> None:
        if not self.path.is_file():
            return
        data = self.path.read_bytes()
        good_end = data.rfind(b"\n") + 1          # everything after the last newline is a torn write
        tail = data[good_end:]
        may_write = not self.read_only and other_writer(self.out_dir) is None
        if tail:
            rec, _ = _parse_line(tail)
            ours = tail.startswith(_RECORD_START) or _RECORD_START.startswith(tail)
            if rec is not None or not ours:
                # a whole record whose newline is missing, or a foreign line: keep it (as a line of its own)
                data += b"\n"
                if may_write:
                    with open(self.path, "ab") as fh:
                        fh.write(b"\n")
                        fh.flush()
                        os.fsync(fh.fileno())
            elif may_write:
                log.warning("%s: cutting off a torn last line (%d bytes)", self.path, len(tail))
                with open(self.path, "r+b") as fh:
                    fh.truncate(good_end)
                    fh.flush()
                    os.fsync(fh.fileno())
                data = data[:good_end]
            else:
                data = data[:good_end]             # ignore it in memory; the writer may still be writing it
        for n, line in enumerate(data.splitlines(), 1):
            if not line.strip():
                continue
            rec, why = _parse_line(line)
            if rec is None:
                self.n_skipped_lines += 1
                if self.n_skipped_lines <= MAX_LISTED_BAD_LINES:
                    log.warning("%s:%d: skipping a line: %s", self.path, n, why)
                continue
            self._records[rec["run_id"]] = _restore(rec)
        if self.n_skipped_lines > MAX_LISTED_BAD_LINES:
            log.warning("%s: skipped %d lines that are not run records in all (the first %d are listed above); "
                        "they stay in the file and are ignored", self.path, self.n_skipped_lines,
                        MAX_LISTED_BAD_LINES)

    def done_ids(self) -> set[str]:
        """Ids of the runs on disk (any status)."""
        return set(self._records)

    def records(self, runs=None) -> list[dict]:
        """Records in the order of ``runs`` (those on disk only), or in file order if None."""
        if runs is None:
            return list(self._records.values())
        # the run's parameters (e.g. its index) come from the current spec, the metrics from disk
        return [dict(self._records[r.run_id], **run_params_of(r)) for r in runs if r.run_id in self._records]

    def __len__(self) -> int:
        return len(self._records)

    # ------------------------------------------------------------ writing
    def append(self, record: dict) -> None:
        """Write one finished run (flush + fsync before returning). A run id already on disk is ignored."""
        self.append_many([record])

    def append_many(self, records) -> None:
        """Write finished runs with one write, one flush and one fsync (records that arrived together).

        A run id already on disk (or twice in ``records``) is written once. A record with no run id or an
        unknown field raises ``InvalidInputError`` after the records before it are written."""
        if self.read_only:
            raise InvalidInputError("store", f"{self.path} was opened read-only")
        lines: dict[str, str] = {}
        try:
            for record in records:
                rid = record.get("run_id")
                if not rid:
                    raise InvalidInputError("record", f"has no run_id: {sorted(record)[:5]}...")
                if rid in self._records or rid in lines:
                    log.warning("run %s is already on disk; not writing it twice", rid)
                    continue
                unknown = record.keys() - _FIELD_SET
                if unknown:
                    raise InvalidInputError("record", f"unknown field(s) {', '.join(sorted(unknown))}")
                lines[rid] = json.dumps({k: _clean(record.get(k, math.nan)) for k in FIELDS}, allow_nan=False) + "\n"
        finally:
            if lines:
                self._write("".join(lines.values()))
                for rid, line in lines.items():
                    self._records[rid] = _restore(json.loads(line))

    def _write(self, text: str) -> None:
        if self._fh is None:
            other = other_writer(self.out_dir)
            if other is not None:
                raise SweepLockedError(self.out_dir, other)
            self._fh = open(self.path, "a", encoding="utf-8")
        self._fh.write(text)
        self._fh.flush()
        if self.fsync:
            os.fsync(self._fh.fileno())

    def close(self) -> None:
        if self._fh is not None:
            self._fh.close()
            self._fh = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def write_csv(self, runs=None, path=None) -> Path:
        """The tidy table (``FIELDS`` columns; NaN as empty cells), in the order of ``runs``; written atomically."""
        path = Path(path) if path is not None else self.out_dir / CSV_NAME
        with atomic_output(path) as tmp, open(tmp, "w", newline="", encoding="utf-8") as fh:
            w = csv.DictWriter(fh, fieldnames=FIELDS)
            w.writeheader()
            for rec in self.records(runs):
                w.writerow({k: ("" if isinstance(v, float) and not math.isfinite(v) else v)
                            for k, v in ((k, rec.get(k, math.nan)) for k in FIELDS)})
        return path


def read_csv(path) -> list[dict]:
    """Rows of a table written by ``write_csv`` (strings; empty cells for missing values)."""
    with open(path, newline="", encoding="utf-8") as fh:
        return list(csv.DictReader(fh))
