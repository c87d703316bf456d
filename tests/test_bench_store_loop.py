"""torso_planner.sweep.run.execute is the one store loop of every executor: it stores each record the
moment it arrives, skips what is on disk, never starts an executor for nothing, and closes the
executor (its workers) when it stops early."""
from __future__ import annotations

import re
from pathlib import Path

import pytest

from torso_planner.sweep.engine import SweepSpec
from torso_planner.sweep.progress import Progress
from torso_planner.sweep.records import STATUS_ERROR, empty_record, failure_record
from torso_planner.sweep.run import execute
from torso_planner.sweep.store import SweepStore
from torso_planner.errors import InvalidInputError


@pytest.fixture(scope="module")
def runs():
    return SweepSpec(name="t", payloads_kg=[0.0, 5.0], planners=["RRTConnect"], draws=2).runs()


def _ok(run) -> dict:
    return dict(empty_record(run), success=True, status="ok")


class Executor:
    """A fake executor: yields one record per run (in reverse order), notes what it was given and its clean-up."""

    def __init__(self, make=_ok):
        self.make = make
        self.given = None
        self.closed = False

    def __call__(self, pending):
        self.given = list(pending)
        try:
            for r in reversed(self.given):
                yield self.make(r)
        finally:
            self.closed = True


def test_records_are_stored_as_they_arrive_and_resume_skips_them(tmp_path, runs):
    ex = Executor()
    with SweepStore(tmp_path) as store:
        s = execute(runs[:3], store, ex)
    assert ex.given == runs[:3] and ex.closed
    assert (s.n_total, s.n_skipped, s.n_executed, s.n_ok, s.statuses) == (3, 0, 3, 3, {"ok": 3})
    lines = (tmp_path / "runs.jsonl").read_text().splitlines()
    assert [re.search(r'"run_id": "(\w+)"', x).group(1) for x in lines] == [r.run_id for r in reversed(runs[:3])]
    ex2 = Executor(lambda r: failure_record(r, STATUS_ERROR, "boom"))
    with SweepStore(tmp_path) as store:
        s = execute(runs, store, ex2)
    assert ex2.given == runs[3:]                                      # only the pending run
    assert (s.n_skipped, s.n_executed, s.n_ok, s.statuses) == (3, 1, 0, {"error": 1})
    ex3 = Executor()
    with SweepStore(tmp_path) as store:
        s = execute(runs, store, ex3)
    assert ex3.given is None and (s.n_skipped, s.n_executed) == (4, 0)   # nothing pending: never started


def test_the_executor_is_closed_when_storing_fails_or_is_interrupted(tmp_path, runs):
    ex = Executor(lambda r: dict(_ok(r), colour="red"))
    with SweepStore(tmp_path / "a") as store, pytest.raises(InvalidInputError, match="unknown field"):
        execute(runs, store, ex)
    assert ex.closed

    class Interrupting(Progress):
        def update(self, record):
            super().update(record)
            raise KeyboardInterrupt

    ex = Executor()
    with SweepStore(tmp_path / "b") as store, pytest.raises(KeyboardInterrupt):
        execute(runs, store, ex, progress=Interrupting(len(runs), enabled=False))
    assert ex.closed and len(SweepStore(tmp_path / "b").done_ids()) == 1   # what was stored stays stored


def test_only_the_store_loop_appends_records():
    root = Path(__file__).resolve().parents[1] / "torso_planner" / "sweep"
    writers = sorted(f.name for f in root.rglob("*.py") if re.search(r"\bstore\.append(_many)?\(", f.read_text()))
    assert writers == ["run.py"]
