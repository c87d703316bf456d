"""The local executor of a sweep: ``jobs`` worker children on this machine (default: all cores).

Each child (``torso_planner.sweep.worker``) runs one run at a time; the parent waits on all of them
with ``select``, bounded by the earliest per-run deadline, so a run past the timeout is killed
(recorded ``run_timeout``) while the others go on; a dead child's run is recorded ``crashed``.
A finished child gets the next pending run at once. Records go to ``sweep_run.execute``.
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


def local_records(pending: list[Run], jobs: int, timeout_s: float, worker_log=None) -> Iterator[dict]:
    """The records of ``pending`` as ``jobs`` local worker children finish them (an ``Executor``).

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
    try:
        for ch in children:            # start them all first: their imports run in parallel
            ch.start()
        for ch in children:
            ch.send(queue.popleft())
        while True:
            busy = [c for c in children if c.run is not None]
            if not busy:
                break
            wait = min(c.time_left(timeout_s) for c in busy) + 0.01
            ready, _, _ = select.select(busy, [], [], wait)
            finished = [(c, c.receive()) for c in ready]
            finished += [(c, c.kill_for_timeout(timeout_s)) for c in busy if c not in ready and c.timed_out(timeout_s)]
            for c, rec in finished:
                yield rec
                if queue:
                    c.send(queue.popleft())
    finally:
        for c in children:
            if c.run is not None:
                c.kill()
            else:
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
