"""The local pool sends runs in batches: a run past the timeout is killed alone (the rest of its batch is
run again and recorded), a child that dies mid-batch costs only the run it was executing, Ctrl-C stops
the children, and the records are those of the unbatched, in-process runs. No timing is asserted: the
slow run plans with RRTstar for 600 s per phase (it is always killed), the others take well under a
second."""
from __future__ import annotations

import json
import math
import os
import select
import signal
import subprocess
from collections import Counter, deque

import pytest

from torso_planner.sweep.engine import SweepSpec, load_spec
from torso_planner.sweep.local import MAX_BATCH, batch_size, refill, run_local
from torso_planner.sweep.progress import Progress
from torso_planner.sweep.records import METRIC_FIELDS, PARAM_FIELDS
from torso_planner.sweep.run_spec import Run
from torso_planner.sweep.store import SweepStore
from torso_planner.sweep.worker import WorkerChild, execute_run

TIMEOUT_S = 10.0
"""Run timeout of these tests [s]: the fast runs take well under a second (the first one in a fresh child
a few seconds more when numba compiles its kernels: ``_warm``), the slow one 1200 s."""


@pytest.fixture(scope="module")
def fast():
    return SweepSpec(name="t", payloads_kg=[0.0, 40.0], planners=["RRTConnect"], draws=4).runs()


@pytest.fixture(scope="module")
def slow():
    return SweepSpec(name="slow", payloads_kg=[0.0], planners=["RRTstar"], draws=1, time_limit_s=600.0,
                     allow_direct=False).runs()[0]


def _bad_run(like: Run) -> Run:
    """A run the child cannot even parse (its draw is not a number): the child dies on it."""
    return Run("bad0000000000000", 99, "not a number", 0, like.task)


def _warm(child: WorkerChild, run: Run) -> None:
    """Start the child and run one run in it, so that its first-run costs (numba kernels) are paid."""
    assert child.call(run, 3600.0)["status"] not in ("crashed", "run_timeout")


def _drive(child: WorkerChild, timeout_s: float) -> tuple[list[dict], list[Run]]:
    """Collect the child's records until it has no run in flight: (records, runs handed back)."""
    records, unfinished = [], []
    while child.runs:
        ready, _, _ = select.select([child], [], [], child.time_left(timeout_s) + 0.01)
        got = child.collect() if ready else child.expire(timeout_s)
        records += got.records
        unfinished += got.unfinished
    return records, unfinished


def _deterministic(rec: dict) -> dict:
    return {k: (None if isinstance(rec[k], float) and math.isnan(rec[k]) else rec[k])
            for k in PARAM_FIELDS + METRIC_FIELDS}


def _line_ids(store_dir) -> list[str]:
    return [json.loads(x)["run_id"] for x in (store_dir / "runs.jsonl").read_text().splitlines()]


# ---------------------------------------------------------------- one child, one batch
def test_a_timeout_in_a_batch_kills_only_that_run(fast, slow):
    child = WorkerChild(stderr=subprocess.DEVNULL)
    try:
        _warm(child, fast[3])
        child.send([fast[0], slow, fast[1], fast[2]])
        records, unfinished = _drive(child, TIMEOUT_S)
    finally:
        child.close()
    assert [r["run_id"] for r in records] == [fast[0].run_id, slow.run_id]
    assert records[0]["status"] != "run_timeout" and records[1]["status"] == "run_timeout"
    assert f"{TIMEOUT_S:g} s run timeout" in records[1]["reason"]
    assert unfinished == [fast[1], fast[2]]          # never started: handed back to be run again


def test_a_child_killed_mid_batch_costs_the_run_it_was_executing(fast, slow):
    child = WorkerChild(stderr=subprocess.DEVNULL)
    try:
        _warm(child, fast[3])
        child.send([fast[0], slow, fast[1]])
        first = child.receive()                        # now it plans the slow run (for 1200 s)
        os.kill(child.proc.pid, signal.SIGKILL)
        records, unfinished = _drive(child, 3600.0)
    finally:
        child.close()
    assert first["run_id"] == fast[0].run_id and first["status"] not in ("crashed", "run_timeout")
    assert [(r["run_id"], r["status"]) for r in records] == [(slow.run_id, "crashed")]
    assert "signal 9" in records[0]["reason"] and unfinished == [fast[1]]


def test_a_child_that_dies_on_a_run_reports_the_runs_before_it(fast):
    bad = _bad_run(fast[0])
    child = WorkerChild(stderr=subprocess.DEVNULL)
    try:
        child.send([fast[0], fast[1], bad, fast[2], fast[3]])
        records, unfinished = _drive(child, 3600.0)
        assert child.proc is None
        child.send(fast[4])                            # the next batch starts a fresh child
        again = child.receive()
    finally:
        child.close()
    assert [r["run_id"] for r in records] == [fast[0].run_id, fast[1].run_id, bad.run_id]
    assert [r["status"] for r in records][2] == "crashed" and "exit code 1" in records[2]["reason"]
    assert unfinished == [fast[2], fast[3]] and again["run_id"] == fast[4].run_id


# ---------------------------------------------------------------- the pool
def test_the_pool_records_every_other_run_of_a_batch_with_a_timeout_and_a_crash(tmp_path, fast, slow):
    bad = _bad_run(fast[0])
    runs = [fast[0], slow, fast[1], fast[2], bad, *fast[3:]]
    with SweepStore(tmp_path) as st:
        summary = run_local(runs, st, jobs=1, timeout_s=TIMEOUT_S, worker_log=tmp_path / "workers.log")
    recs = {r["run_id"]: r for r in SweepStore(tmp_path).records()}
    assert sorted(_line_ids(tmp_path)) == sorted(r.run_id for r in runs)       # each run once
    assert recs[slow.run_id]["status"] == "run_timeout" and recs[bad.run_id]["status"] == "crashed"
    assert all(recs[r.run_id]["status"] in ("ok", "goal_unreachable") for r in fast)
    assert summary.n_executed == len(runs) and summary.statuses["run_timeout"] == 1
    reference = {r.run_id: _deterministic(execute_run(r)) for r in fast}
    assert {k: _deterministic(recs[k]) for k in reference} == reference


def test_batched_records_equal_the_unbatched_in_process_records(tmp_path):
    spec = load_spec("small")
    runs = spec.runs()
    with SweepStore(tmp_path) as st:
        summary = run_local(runs, st, jobs=2, timeout_s=60.0, worker_log=tmp_path / "workers.log")
    assert summary.n_executed == len(runs) and sorted(_line_ids(tmp_path)) == sorted(r.run_id for r in runs)
    got = [_deterministic(r) for r in SweepStore(tmp_path).records(runs)]            # in the sweep's order
    assert got == [_deterministic(execute_run(r)) for r in runs]


def test_ctrl_c_stops_the_children_and_keeps_what_is_stored(tmp_path, fast):
    class Interrupting(Progress):
        def update(self, record):
            super().update(record)
            self.worker = record["worker"]
            raise KeyboardInterrupt

    prog = Interrupting(len(fast), enabled=False)
    with SweepStore(tmp_path) as st, pytest.raises(KeyboardInterrupt):
        run_local(fast, st, jobs=2, timeout_s=60.0, progress=prog, worker_log=tmp_path / "workers.log")
    pid = int(prog.worker.rsplit(":", 1)[1])
    with pytest.raises(ProcessLookupError):             # stopped and reaped
        os.kill(pid, 0)
    assert 1 <= len(SweepStore(tmp_path).done_ids()) < len(fast)


# ---------------------------------------------------------------- the batching policy
class _FakeChild:
    def __init__(self, n_runs: int = 0):
        self.runs = deque(range(n_runs))
        self.sent: list[list] = []

    def send(self, runs):
        self.sent.append(list(runs))
        self.runs.extend(runs)


def test_batches_shrink_towards_the_end_and_only_idle_children_get_the_last_runs():
    assert batch_size(10_000, 2) == MAX_BATCH and batch_size(8, 2) == 2 and batch_size(3, 2) == 1
    queue, kids = deque(range(100)), [_FakeChild(), _FakeChild()]
    refill(kids, queue, 2)
    assert [len(k.sent[0]) for k in kids] == [MAX_BATCH, MAX_BATCH] and len(queue) == 100 - 2 * MAX_BATCH
    queue, kids = deque(range(1)), [_FakeChild(1), _FakeChild(0)]
    refill(kids, queue, 2)
    assert kids[0].sent == [] and kids[1].sent == [[0]]          # the busy child gets nothing more
    sizes, queue, kid = [], deque(range(50)), _FakeChild()
    while queue:
        kid.runs.clear()
        refill([kid], queue, 1)
        sizes.append(len(kid.sent[-1]))
    assert sizes == sorted(sizes, reverse=True) and sizes[-1] == 1 and sum(sizes) == 50
    assert Counter(x for s in kid.sent for x in s) == Counter(range(50))
