"""The Dask executor of a sweep: the runs as Dask tasks on a cluster, records gathered as they complete.

The cluster is an existing one (``tcp://HOST:PORT``) or a ``LocalCluster`` of ``jobs``
single-threaded worker processes (``"local"``, closed at the end). Each Dask worker thread keeps
one worker child (``torso_planner.sweep.worker``), so timeouts and crashes are handled as in the local
pool; a task that Dask itself loses (``KilledWorker`` and friends) is recorded ``crashed``. Results
are gathered on the client with ``as_completed`` and go to ``sweep_run.execute``. Dask is imported
only here (``pip install 'torso-planner[dask]'``); its INFO log lines stay hidden unless the root
logger shows INFO (``-v``).
"""
from __future__ import annotations

import contextlib
import logging
import signal
import threading
from typing import Iterator

from torso_planner.errors import BackendError, InvalidInputError

from torso_planner.sweep.run_spec import Run
from torso_planner.sweep.spec_keys import check_duration
from torso_planner.sweep.limits import MAX_RUN_TIMEOUT_S
from torso_planner.sweep.progress import Progress
from torso_planner.sweep.records import STATUS_CRASHED, failure_record
from torso_planner.sweep.run import RunSummary, check_jobs, execute
from torso_planner.sweep.store import SweepStore
from torso_planner.sweep.worker import WorkerChild

SCHEDULER_SCHEMES = ("tcp://", "tls://", "inproc://", "ws://", "wss://")
"""Address schemes of a Dask scheduler that are accepted."""
CONNECT_TIMEOUT_S = 30
"""How long the client tries to reach an existing scheduler [s]."""

_LOCAL = threading.local()


def dask_execute(run_dict: dict, timeout_s: float) -> dict:
    """Dask task: run one task in this worker thread's own worker child (timeouts/crashes recorded)."""
    child = getattr(_LOCAL, "child", None)
    if child is None:
        child = _LOCAL.child = WorkerChild()
    return child.call(Run.from_dict(run_dict), timeout_s)


@contextlib.contextmanager
def _sigint_ignored_by_children():
    """Processes started inside inherit SIGINT ignored (Python keeps an inherited SIG_IGN), so a Ctrl-C
    reaches only this process, which then closes the cluster in order. Main thread only (else a no-op)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    old = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, old)


@contextlib.contextmanager
def quiet_distributed():
    """Dask's own INFO lines (scheduler, nanny, connections) stay hidden unless the root logger shows INFO (-v)."""
    dlog = logging.getLogger("distributed")
    old = dlog.level
    if logging.getLogger().getEffectiveLevel() > logging.INFO:
        dlog.setLevel(logging.WARNING)
    try:
        yield
    finally:
        dlog.setLevel(old)


def dask_records(pending: list[Run], scheduler: str, n_local: int, timeout_s: float) -> Iterator[dict]:
    """The records of ``pending`` as the cluster completes them (an ``Executor``).

    Args:
        pending: runs to execute (at least one).
        scheduler: ``"local"`` or a scheduler address (checked by ``run_dask``).
        n_local: workers of a LocalCluster (no more than runs are started).
        timeout_s: per-run timeout [s].

    The client (and a LocalCluster) are closed when the generator ends or is closed.
    """
    from distributed import Client, LocalCluster, as_completed

    with quiet_distributed():
        cluster = None
        if scheduler == "local":
            # no more workers than runs; dashboard on a free port (":8787" warns when another cluster has it)
            with _sigint_ignored_by_children():
                cluster = LocalCluster(n_workers=min(n_local, len(pending)), threads_per_worker=1, processes=True,
                                       dashboard_address=":0")
            client = Client(cluster)
        else:
            try:
                client = Client(scheduler, timeout=CONNECT_TIMEOUT_S)
            except (OSError, TimeoutError) as exc:
                raise BackendError("dask", f"cannot connect to the scheduler {scheduler}: {exc}") from exc
        try:
            by_key = {}
            futures = []
            for r in pending:
                fut = client.submit(dask_execute, r.to_dict(), timeout_s, key=f"lift-{r.run_id}", pure=False)
                by_key[fut.key] = r
                futures.append(fut)
            for fut in as_completed(futures):
                run = by_key[fut.key]
                try:
                    rec = fut.result()
                except Exception as exc:  # noqa: BLE001 -- KilledWorker and friends: the run is recorded, not dropped
                    rec = failure_record(run, STATUS_CRASHED, f"dask: {type(exc).__name__}: {exc}")
                yield rec
                fut.release()
        finally:
            client.close()
            if cluster is not None:
                cluster.close()


def run_dask(runs, store: SweepStore, *, scheduler: str = "local", jobs: int | None = None, timeout_s: float = 30.0,
             progress: Progress | bool = False) -> RunSummary:
    """Execute the runs not yet in ``store`` on a Dask cluster, storing results as they complete.

    Args:
        scheduler: ``"local"`` (start a ``LocalCluster`` of ``jobs`` single-threaded worker processes,
            closed at the end) or a scheduler address ``tcp://HOST:PORT`` of an existing cluster.
        jobs, timeout_s, progress: as ``sweep_local.run_local`` (``jobs`` only sizes the LocalCluster).

    No cluster is started (or connected to) when every run is already in ``store``.
    """
    timeout_s = check_duration(timeout_s, "timeout_s", MAX_RUN_TIMEOUT_S)
    n_local = check_jobs(jobs)
    if scheduler != "local" and not (isinstance(scheduler, str) and scheduler.startswith(SCHEDULER_SCHEMES)):
        raise InvalidInputError("scheduler", f"expected 'local' or an address like tcp://HOST:8786, got {scheduler!r}")
    try:
        import distributed  # noqa: F401 -- fail here, before anything runs, when Dask is missing
    except ImportError as exc:
        raise InvalidInputError("dask", "the Dask path needs dask[distributed]: pip install 'torso-planner[dask]'") from exc
    return execute(runs, store, lambda pending: dask_records(pending, scheduler, n_local, timeout_s),
                   progress=progress)
