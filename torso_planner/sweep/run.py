"""Execute a sweep: the one loop that stores every record the moment an executor delivers it.

An executor turns the runs not yet on disk into a stream of records, in the order they finish:
``sweep_local.run_local`` (worker children on this machine) and ``sweep_dask.run_dask`` (a Dask
cluster). Both hand that stream to ``execute``, the only place where records are appended to the
``SweepStore`` (flushed and fsynced before the next ones; the records that arrived together with
one write and one fsync), shown on the progress bar and counted
into the session's ``RunSummary``. Runs already in the store are skipped (a resumed sweep), and an
executor is not started at all when nothing is pending.

Records are equal between executors (and between repeats) except for ``sweep_records.TIMING_FIELDS``.
"""
from __future__ import annotations

import logging
import math
import os
import time
from collections import Counter
from dataclasses import dataclass
from typing import Callable, Iterator

from torso_planner.sweep.run_spec import Run
from torso_planner.sweep.spec_keys import check_int
from torso_planner.sweep.limits import MAX_JOBS
from torso_planner.sweep.progress import Progress
from torso_planner.sweep.store import SweepStore

log = logging.getLogger(__name__)

Executor = Callable[[list[Run]], Iterator[dict | list[dict]]]
"""An executor: the pending runs -> a generator of their records as they finish (one each, any order),
each yielded alone or in a list of the records that arrived together (stored with one fsync).

``execute`` closes the generator when it stops early (Ctrl-C, an error while storing), so the
executor's ``finally`` blocks stop its workers."""


@dataclass(frozen=True)
class RunSummary:
    """What a session did: runs in the sweep, skipped (already on disk), executed, wall time [s], statuses."""

    n_total: int
    n_skipped: int
    n_executed: int
    n_ok: int
    wall_s: float
    statuses: dict

    @property
    def runs_per_s(self) -> float:
        return self.n_executed / self.wall_s if self.wall_s > 0 else math.nan

    def as_dict(self) -> dict:
        return dict(n_total=self.n_total, n_skipped=self.n_skipped, n_executed=self.n_executed, n_ok=self.n_ok,
                    wall_s=round(self.wall_s, 3), runs_per_s=round(self.runs_per_s, 2), statuses=self.statuses)


def pending_runs(runs, store: SweepStore) -> list[Run]:
    """The runs whose ids are not in ``store`` yet, in sweep order."""
    done = store.done_ids()
    return [r for r in runs if r.run_id not in done]


def check_jobs(jobs, argument: str = "jobs") -> int:
    """The number of workers: ``jobs`` (a positive integer, at most ``MAX_JOBS``), or all cores if None."""
    return (os.cpu_count() or 1) if jobs is None else check_int(jobs, argument, MAX_JOBS)


def execute(runs, store: SweepStore, executor: Executor, *, progress: Progress | bool = False) -> RunSummary:
    """Run the runs not yet in ``store`` with ``executor``, storing each record as it arrives.

    Args:
        runs: the sweep's runs (``SweepSpec.runs()``).
        store: where each record goes the moment it arrives.
        executor: see ``Executor``; called only if a run is pending.
        progress: a ``Progress`` (or True for one on stderr; False for none).

    Ctrl-C (KeyboardInterrupt) stops the executor and re-raises; everything stored stays stored.
    """
    runs = list(runs)
    pending = pending_runs(runs, store)
    skipped = len(runs) - len(pending)
    prog = progress if isinstance(progress, Progress) else Progress(len(runs), skipped, enabled=bool(progress))
    t0 = time.monotonic()
    counts: Counter = Counter()
    n_ok = 0
    if pending:
        stream = executor(pending)
        try:
            for item in stream:
                batch = item if isinstance(item, list) else [item]
                store.append_many(batch)
                for rec in batch:
                    prog.update(rec)
                    counts[rec["status"]] += 1
                    n_ok += bool(rec["success"])
        finally:
            close = getattr(stream, "close", None)
            if close is not None:
                close()
    prog.show(final=True)
    return RunSummary(len(runs), skipped, sum(counts.values()), n_ok, time.monotonic() - t0, dict(counts))
