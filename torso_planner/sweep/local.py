"""The local executor of a sweep: ``jobs`` worker children on this machine (default: all cores).

Each child (``torso_planner.sweep.worker``) gets the pending runs in batches (``batch_size`` runs per
message) and reports every run the moment it is done; a child gets its next batch while it still has
``LOW_WATER`` runs to go, so it never waits for the parent (a run that fails in a few ms pays neither
a pipe round trip nor the parent's store write). Near the end the batches shrink to one run and only
idle children get work, so that the children finish together. The parent waits on all of them with
``select``, bounded by the earliest per-run deadline: a run past the timeout is killed with its child
(recorded ``run_timeout``), a dead child's run is recorded ``crashed``, and in both cases the runs of
its batches that had not started go back to the front of the queue (the next batch starts a fresh
child). Records go to ``sweep_run.execute``, everything that arrived together as one list (stored
with one write and one fsync).
"""
from __future__ import annotations

import select
from collections import deque
from typing import Iterator

from torso_planner.sweep.run_spec import Run
from torso_planner.sweep.spec_keys import check_duration
from torso_planner.sweep.limits import MAX_RUN_TIMEOUT_S
from torso_planner.sweep.progress import Progress
from torso_planner.sweep.run import RunSummary, check_jobs, execute
from torso_planner.sweep.store import SweepStore
from torso_planner.sweep.worker import WorkerChild

MAX_BATCH = 16
"""Most runs in one message to a child."""
LOW_WATER = 4
"""A child gets its next batch when it has at most this many runs to go (the one executing included)."""


def batch_size(n_queued: int, jobs: int) -> int:
    """Runs in the next batch: a share of the queue small enough for the children to end together, 1..MAX_BATCH."""
    return max(1, min(MAX_BATCH, n_queued // (2 * jobs)))


def refill(children: list[WorkerChild], queue: deque, jobs: int) -> None:
    """Send a batch from ``queue`` to each child that is low on runs (only idle ones once few are queued)."""
    for c in children:
        low = min(LOW_WATER, len(queue) // jobs)
        if queue and len(c.runs) <= low:
            c.send([queue.popleft() for _ in range(min(batch_size(len(queue), jobs), len(queue)))])


def _wait(busy: list[WorkerChild], timeout_s: float) -> list[WorkerChild]:
    """Wait (at most until the earliest run deadline) for output of ``busy``; write queued input as pipes take it."""
    writers = {c.proc.stdin.fileno(): c for c in busy if c.wants_write}
    wait = min(c.time_left(timeout_s) for c in busy) + 0.01
    readable, writable, _ = select.select(busy, list(writers), [], wait)
    for fd in writable:
        writers[fd].flush_input()
    return readable


def local_records(pending: list[Run], jobs: int, timeout_s: float, worker_log=None) -> Iterator[list[dict]]:
    """The records of ``pending`` as ``jobs`` local worker children finish them (an ``Executor``: it yields
    lists, the records that arrived together).

    Args:
        pending: runs to execute (at least one).
        jobs: number of worker children (>= 1; no more than runs).
        timeout_s: per-run timeout [s].
        worker_log: path of a file for the children's stderr (appended; None: inherit).

    The children are stopped when the generator ends or is closed.
    """
    queue = deque(pending)
    errf = open(worker_log, "a", encoding="utf-8") if worker_log is not None else None
    children = [WorkerChild(stderr=errf) for _ in range(min(int(jobs), len(queue)))]
    n = len(children)
    try:
        for ch in children:            # start them all first: their imports run in parallel
            ch.start()
        refill(children, queue, n)
        while True:
            busy = [c for c in children if c.runs]
            if not busy:
                break
            readable = _wait(busy, timeout_s)
            delivered = []
            for c in busy:
                if c in readable or c.timed_out(timeout_s):
                    got = c.collect() if c in readable else c.expire(timeout_s)
                    delivered += got.records
                    queue.extendleft(reversed(got.unfinished))
            refill(children, queue, n)     # before the parent stores: the children go on meanwhile
            if delivered:
                yield delivered
    finally:
        for c in children:
            if c.runs:
                c.kill()
            else:
                c.close_input()        # all asked first: they exit in parallel
        for c in children:
            c.close()
        if errf is not None:
            errf.close()


def run_local(runs, store: SweepStore, *, jobs: int | None = None, timeout_s: float = 30.0,
              progress: Progress | bool = False, worker_log=None) -> RunSummary:
    """Execute the runs not yet in ``store`` on ``jobs`` local worker children (default: all cores).

    ``runs``, ``store``, ``progress``: as ``sweep_run.execute``; ``jobs``: 1..``MAX_JOBS``; ``timeout_s``
    [s]: in (0, ``MAX_RUN_TIMEOUT_S``]; ``worker_log``: as ``local_records``. Ctrl-C (KeyboardInterrupt)
    kills the children and re-raises; everything stored stays stored.
    """
    timeout_s = check_duration(timeout_s, "timeout_s", MAX_RUN_TIMEOUT_S)
    jobs = check_jobs(jobs)
    return execute(runs, store, lambda pending: local_records(pending, jobs, timeout_s, worker_log), progress=progress)
