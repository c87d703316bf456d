"""Execute a sweep: local worker processes (default) or a Dask cluster, results stored as they finish.

Every run is executed in a *worker child*: a ``python -m benchmarks.sweep_run --child`` process
that reads one run (its ``LiftTask`` as JSON) per line on stdin, builds everything from the task
parameters (no OMPL object ever crosses a process boundary: none can be pickled), calls
``solve_lift`` and writes one record (JSON) per line back. The parent watches each child with the
per-run timeout: a child that runs too long is killed (recorded ``run_timeout``), one that dies is
recorded ``crashed`` (with its exit code), and a fresh child takes its place.

* ``run_local``: ``jobs`` children (default: all cores), a progress bar on stderr (runs done /
  total, success so far, rate, ETA), each record appended to the ``SweepStore`` the moment it
  arrives.
* ``run_dask``: the same runs as Dask tasks on an existing cluster (``tcp://HOST:PORT``) or a
  ``LocalCluster`` (``"local"``); each Dask worker thread keeps one worker child, so timeouts and
  crashes are handled the same way; results are gathered on the client with ``as_completed`` and
  stored as they complete. Dask is imported only here (``pip install 'torso-planner[dask]'``).

Records are equal between the two paths (and between repeats) except for ``TIMING_FIELDS``.
"""
from __future__ import annotations

import contextlib
import json
import logging
import math
import os
import select
import signal
import socket
import subprocess
import sys
import threading
import time
from collections import Counter, deque
from dataclasses import dataclass, field

from feasibility.errors import BackendError, InvalidInputError

from .sweep import Run
from .sweep_limits import MAX_JOBS, MAX_RUN_TIMEOUT_S
from .sweep_store import (STATUS_CRASHED, STATUS_ERROR, STATUS_RUN_TIMEOUT, SweepStore, empty_record,
                          failure_record)

log = logging.getLogger(__name__)

READY_LINE = '{"ready": true}'
"""What a worker child prints once its imports are done."""
STARTUP_TIMEOUT_S = 120.0
"""How long a worker child may take to import everything before it counts as crashed [s]."""
SWEEP_TABLE_RATE_HZ = 200.0
"""Sample rate of the (discarded) trajectory table of a sweep run [Hz]."""
CLEARANCE_SPACING_M = 0.01
"""Sample spacing for the path clearance [m] (the same as ``planner.tcp_plan``'s metric)."""


# ====================================================================== one run, in-process
def record_of(run: Run, result, wall_s: float) -> dict:
    """The table record of a finished ``solve_lift`` (see ``sweep_store.FIELDS``)."""
    import numpy as np
    from feasibility import Load, Workspace
    from feasibility.paths import min_clearance_along
    from planner.status import Status

    rec = empty_record(run)
    task = result.task
    ok = result.status is Status.OK
    rec.update(success=ok, status=str(result.status), reason=result.reason, wall_s=wall_s,
               worker=f"{socket.gethostname()}:{os.getpid()}")
    for k in ("grasp_s", "plan_s", "retime_s", "verify_s", "total_s"):
        rec[k] = float(result.timings.get(k, math.nan))
    if not ok:
        if not result.phases:
            rec["failed_phase"] = "grasp_search" if result.grasp is not None else "start"
        else:
            rec["failed_phase"] = result.phases[-1].name
    if result.grasp is not None:
        rec.update(grasp_x_m=float(result.grasp.tcp[0]), grasp_z_m=float(result.grasp.tcp[1]),
                   grasp_clearance_m=float(result.grasp.clearance_m))
    rec["n_validity_checks"] = int(sum(p.n_validity_checks for p in result.phases))
    rec["n_direct_phases"] = int(sum(bool(p.planner_direct) for p in result.phases if p.tcp_path is not None))
    ratios = [p.verify.tau_ratios for p in result.phases if p.verify is not None]
    if result.peak_tau_ratio is not None:
        rec["peak_tau2_ratio"], rec["peak_tau3_ratio"] = (float(v) for v in result.peak_tau_ratio)
    elif ratios:
        rec["peak_tau2_ratio"] = float(max(r[0] for r in ratios))
        rec["peak_tau3_ratio"] = float(max(r[1] for r in ratios))
    # clearance along the planned TCP paths, in the workspace of each phase's load case
    torso, margins = task.torso_model(), task.margins_obj()
    clr = []
    for p in result.phases:
        if p.tcp_path is None:
            continue
        load = Load.carried(torso, p.payload_kg)
        ws = Workspace(torso, load, torso.tau_limits_nm, margins)
        clr.append(min_clearance_along(ws, p.tcp_path, CLEARANCE_SPACING_M))
    if clr:
        rec["path_min_clearance_m"] = min(clr)
    cands = [v for v in (rec["path_min_clearance_m"], rec["grasp_clearance_m"]) if math.isfinite(v)]
    if cands:
        rec["min_clearance_m"] = min(cands)
    if ok:
        rec["tcp_path_length_m"] = float(sum(p.joint_path.length_m for p in result.phases if p.joint_path is not None))
        rec["duration_s"] = float(result.duration_s)
    return rec


def execute_run(run: Run) -> dict:
    """Solve one run in this process and return its record; an exception becomes an ``error`` record."""
    from planner.lift import solve_lift

    t0 = time.perf_counter()
    try:
        # A sweep keeps no trajectory files, so the table is assembled at 200 Hz (each phase is still
        # verified at 1 kHz inside solve_lift; the 200 Hz table gets the same final check as `torso check`).
        result = solve_lift(run.lift_task(), export_rate_hz=SWEEP_TABLE_RATE_HZ)
        return record_of(run, result, time.perf_counter() - t0)
    except Exception as exc:  # noqa: BLE001 -- any exception is a bug in a run; record it, keep sweeping
        log.exception("run %s raised", run.run_id)
        return failure_record(run, STATUS_ERROR, f"{type(exc).__name__}: {exc}", wall_s=time.perf_counter() - t0,
                              worker=f"{socket.gethostname()}:{os.getpid()}")


def _child_main() -> int:
    """Worker child loop: one run per stdin line -> one record per line on the original stdout."""
    proto = os.fdopen(os.dup(1), "w", buffering=1, encoding="utf-8")
    os.dup2(2, 1)                      # anything else printing to stdout (OMPL's info output) goes to stderr
    sys.stdout = sys.stderr
    logging.basicConfig(level=logging.WARNING, format=f"worker {os.getpid()} %(levelname)s %(name)s: %(message)s")
    logging.getLogger("toppra").setLevel(logging.ERROR)
    from ompl import util as ou
    ou.setLogLevel(ou.LOG_ERROR)
    import planner.lift  # noqa: F401 -- import before the first run so the first run's time is not the import
    proto.write(READY_LINE + "\n")    # the parent starts a run's clock only after this
    proto.flush()
    for line in sys.stdin:
        if not line.strip():
            continue
        run = Run.from_dict(json.loads(line))
        proto.write(json.dumps(execute_run(run)) + "\n")
        proto.flush()
    return 0


# ====================================================================== one worker child, from the parent
class WorkerChild:
    """A worker child process driven one run at a time (see the module docstring).

    Args:
        stderr: file object for the child's stderr (None: inherit).
    """

    def __init__(self, stderr=None):
        self.stderr = stderr
        self.proc: subprocess.Popen | None = None
        self.run: Run | None = None
        self.started_at = 0.0
        self._ready = False

    def start(self) -> None:
        """Start the child if it is not running (it imports OMPL, Pinocchio, TOPP-RA: about 1.5 s)."""
        if self.proc is None or self.proc.poll() is not None:
            self._spawn()
            self._ready = False

    def _wait_ready(self) -> None:
        """Wait for the child's ready line, so that start-up never counts against a run's timeout.

        A child that does not get ready within STARTUP_TIMEOUT_S is killed; its run is then
        recorded as crashed by ``receive``.
        """
        if self._ready:
            return
        r, _, _ = select.select([self.proc.stdout], [], [], STARTUP_TIMEOUT_S)
        line = self.proc.stdout.readline() if r else ""
        self._ready = line.strip() == READY_LINE
        if not self._ready and self.proc.poll() is None:
            self.proc.kill()

    def _spawn(self) -> None:
        env = dict(os.environ, OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1", MKL_NUM_THREADS="1",
                   TORSO_FEASIBILITY_THREADS="1", PYTHONUNBUFFERED="1")   # one core per worker process
        # its own session: a Ctrl-C in the terminal reaches only the parent, which stops the children itself
        # (no KeyboardInterrupt tracebacks from every child); a child whose parent died exits at EOF on stdin
        self.proc = subprocess.Popen([sys.executable, "-m", "benchmarks.sweep_run", "--child"],
                                     stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=self.stderr,
                                     text=True, encoding="utf-8", bufsize=1, env=env, start_new_session=True)

    def send(self, run: Run) -> None:
        self.start()
        self._wait_ready()
        self.run = run
        self.started_at = time.monotonic()
        try:
            self.proc.stdin.write(json.dumps(run.to_dict()) + "\n")
            self.proc.stdin.flush()
        except (BrokenPipeError, OSError):
            pass                           # it died before reading; receive() reports it as crashed

    def fileno(self) -> int:
        return self.proc.stdout.fileno()

    def receive(self) -> dict:
        """The record of the run in flight (the child's stdout is readable or closed)."""
        run, wall = self.run, time.monotonic() - self.started_at
        self.run = None
        line = self.proc.stdout.readline()
        if line:
            return json.loads(line)
        try:
            code = self.proc.wait(timeout=5.0)
        except subprocess.TimeoutExpired:
            self.kill()
            code = self.proc.returncode
        self.proc = None
        how = f"killed by signal {-code}" if code is not None and code < 0 else f"exit code {code}"
        return failure_record(run, STATUS_CRASHED, f"the worker process died during the run ({how})", wall_s=wall)

    def timed_out(self, timeout_s: float) -> bool:
        return self.run is not None and time.monotonic() - self.started_at > timeout_s

    def time_left(self, timeout_s: float) -> float:
        return max(0.0, timeout_s - (time.monotonic() - self.started_at))

    def kill_for_timeout(self, timeout_s: float) -> dict:
        run, wall = self.run, time.monotonic() - self.started_at
        self.run = None
        self.kill()
        return failure_record(run, STATUS_RUN_TIMEOUT, f"the run took longer than the {timeout_s:g} s run timeout "
                              "and was killed", wall_s=wall)

    def call(self, run: Run, timeout_s: float) -> dict:
        """Run one task and wait for it (timeout -> ``run_timeout`` record)."""
        self.send(run)
        ready, _, _ = select.select([self], [], [], timeout_s)
        return self.receive() if ready else self.kill_for_timeout(timeout_s)

    def kill(self) -> None:
        if self.proc is not None:
            if self.proc.poll() is None:
                self.proc.kill()
            self.proc.wait()
            for f in (self.proc.stdin, self.proc.stdout):
                try:
                    f.close()
                except OSError:
                    pass
            self.proc = None

    def close(self) -> None:
        """Ask the child to exit (EOF on its stdin), kill it if it does not within 5 s."""
        if self.proc is None:
            return
        try:
            self.proc.stdin.close()
            self.proc.wait(timeout=5.0)
        except (OSError, subprocess.TimeoutExpired):
            pass
        self.kill()


# ====================================================================== progress
@dataclass
class Progress:
    """Progress bar on a stream: runs done / total, success so far, rate, ETA (printed by the CLI only)."""

    total: int
    resumed: int = 0
    stream: object = None
    enabled: bool = True
    interval_s: float = 0.25
    done: int = 0
    ok: int = 0
    statuses: Counter = field(default_factory=Counter)
    t0: float = field(default_factory=time.monotonic)
    _last: float = 0.0
    _shown: int = -1

    def update(self, record: dict) -> None:
        self.done += 1
        self.ok += bool(record.get("success"))
        self.statuses[record.get("status", "")] += 1
        now = time.monotonic()
        if now - self._last >= self.interval_s or self.resumed + self.done == self.total:
            self._last = now
            self.show()

    def _tty(self) -> bool:
        return bool(getattr(self.stream or sys.stderr, "isatty", lambda: False)())

    def line(self) -> str:
        n = self.resumed + self.done
        el = time.monotonic() - self.t0
        rate = self.done / el if el > 0 else 0.0
        left = self.total - n
        eta = left / rate if rate > 0 else math.inf
        width = 30
        fill = int(width * n / self.total) if self.total else width
        pct = 100.0 * self.ok / self.done if self.done else 0.0
        eta_s = "--:--" if not math.isfinite(eta) else f"{int(eta // 60)}:{int(eta % 60):02d}"
        extra = f" ({self.resumed} resumed)" if self.resumed else ""
        return (f"sweep [{'#' * fill}{'.' * (width - fill)}] {n}/{self.total}{extra} ok {pct:.1f}% "
                f"| {rate:.1f} runs/s | ETA {eta_s}")

    def show(self, final: bool = False) -> None:
        if not self.enabled or (final and self._shown == self.done and not self._tty()):
            return
        self._shown = self.done
        stream = self.stream or sys.stderr
        tty = self._tty()
        if tty:
            stream.write("\r" + self.line() + ("\n" if final else ""))
        elif final or self.done % max(1, self.total // 20) == 0:
            stream.write(self.line() + "\n")
        stream.flush()


@dataclass(frozen=True)
class RunSummary:
    """What a session did: runs in the sweep, skipped (already on disk), executed, wall time, statuses."""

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


def _pending(runs, store: SweepStore) -> list[Run]:
    done = store.done_ids()
    return [r for r in runs if r.run_id not in done]


def _check_timeout(timeout_s) -> float:
    try:
        t = float(timeout_s)
    except (TypeError, ValueError):
        t = math.nan
    if isinstance(timeout_s, bool) or not (0 < t <= MAX_RUN_TIMEOUT_S):
        raise InvalidInputError("timeout_s", f"must be in (0, {MAX_RUN_TIMEOUT_S:g}] s, got {timeout_s!r}")
    return t


def check_jobs(jobs, argument: str = "jobs") -> int:
    """The number of workers: ``jobs`` (a positive integer, at most ``MAX_JOBS``), or all cores if None."""
    if jobs is None:
        return os.cpu_count() or 1
    try:
        ok = not isinstance(jobs, bool) and int(jobs) == jobs and 1 <= int(jobs) <= MAX_JOBS
    except (TypeError, ValueError, OverflowError):
        ok = False
    if not ok:
        raise InvalidInputError(argument, f"expected a positive integer (at most {MAX_JOBS}), got {jobs!r}")
    return int(jobs)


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
def _quiet_distributed():
    """Dask's own INFO lines (scheduler, nanny, connections) stay hidden unless the root logger shows INFO (-v)."""
    dlog = logging.getLogger("distributed")
    old = dlog.level
    if logging.getLogger().getEffectiveLevel() > logging.INFO:
        dlog.setLevel(logging.WARNING)
    try:
        yield
    finally:
        dlog.setLevel(old)


# ====================================================================== local pool
def run_local(runs, store: SweepStore, *, jobs: int | None = None, timeout_s: float = 30.0,
              progress: Progress | bool = False, worker_log=None) -> RunSummary:
    """Execute the runs not yet in ``store`` on ``jobs`` local worker children (default: all cores).

    Args:
        runs: the sweep's runs (``SweepSpec.runs()``).
        store: where each record goes the moment it arrives.
        jobs: number of worker children (>= 1).
        timeout_s: per-run timeout [s].
        progress: a ``Progress`` (or True for one on stderr; False for none).
        worker_log: path of a file for the children's stderr (None: inherit).

    Ctrl-C (KeyboardInterrupt) kills the children and re-raises; everything stored stays stored.
    """
    timeout_s = _check_timeout(timeout_s)
    jobs = check_jobs(jobs)
    runs = list(runs)
    queue = deque(_pending(runs, store))
    skipped = len(runs) - len(queue)
    prog = progress if isinstance(progress, Progress) else Progress(len(runs), skipped, enabled=bool(progress))
    t0 = time.monotonic()
    counts: Counter = Counter()
    n_ok = 0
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
                store.append(rec)
                prog.update(rec)
                counts[rec["status"]] += 1
                n_ok += bool(rec["success"])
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
    prog.show(final=True)
    return RunSummary(len(runs), skipped, sum(counts.values()), n_ok, time.monotonic() - t0, dict(counts))


# ====================================================================== Dask
_LOCAL = threading.local()


def dask_execute(run_dict: dict, timeout_s: float) -> dict:
    """Dask task: run one task in this worker thread's own worker child (timeouts/crashes recorded)."""
    child = getattr(_LOCAL, "child", None)
    if child is None:
        child = _LOCAL.child = WorkerChild()
    return child.call(Run.from_dict(run_dict), timeout_s)


def run_dask(runs, store: SweepStore, *, scheduler: str = "local", jobs: int | None = None, timeout_s: float = 30.0,
             progress: Progress | bool = False) -> RunSummary:
    """Execute the runs not yet in ``store`` on a Dask cluster, storing results as they complete.

    Args:
        scheduler: ``"local"`` (start a ``LocalCluster`` of ``jobs`` single-threaded worker processes,
            closed at the end) or a scheduler address ``tcp://HOST:PORT`` of an existing cluster.
        jobs, timeout_s, progress: as ``run_local`` (``jobs`` only sizes the LocalCluster).
    """
    timeout_s = _check_timeout(timeout_s)
    n_local = check_jobs(jobs)
    local = scheduler == "local"
    if not local and not (isinstance(scheduler, str)
                          and scheduler.startswith(("tcp://", "tls://", "inproc://", "ws://", "wss://"))):
        raise InvalidInputError("scheduler", f"expected 'local' or an address like tcp://HOST:8786, got {scheduler!r}")
    try:
        from distributed import Client, LocalCluster, as_completed
    except ImportError as exc:
        raise InvalidInputError("dask", "the Dask path needs dask[distributed]: pip install 'torso-planner[dask]'") from exc
    runs = list(runs)
    pending = _pending(runs, store)
    skipped = len(runs) - len(pending)
    prog = progress if isinstance(progress, Progress) else Progress(len(runs), skipped, enabled=bool(progress))
    t0 = time.monotonic()
    counts: Counter = Counter()
    n_ok = 0
    if not pending:                    # nothing to do: no cluster to start (or to connect to)
        prog.show(final=True)
        return RunSummary(len(runs), skipped, 0, 0, time.monotonic() - t0, {})
    with _quiet_distributed():
        cluster = None
        if local:
            # no more workers than runs; dashboard on a free port (":8787" warns when another cluster has it)
            with _sigint_ignored_by_children():
                cluster = LocalCluster(n_workers=min(n_local, len(pending)), threads_per_worker=1, processes=True,
                                       dashboard_address=":0")
            client = Client(cluster)
        else:
            try:
                client = Client(scheduler, timeout=30)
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
                store.append(rec)
                prog.update(rec)
                counts[rec["status"]] += 1
                n_ok += bool(rec["success"])
                fut.release()
        finally:
            client.close()
            if cluster is not None:
                cluster.close()
    prog.show(final=True)
    return RunSummary(len(runs), skipped, sum(counts.values()), n_ok, time.monotonic() - t0, dict(counts))


if __name__ == "__main__":
    if sys.argv[1:] == ["--child"]:
        sys.exit(_child_main())
    print("usage: python -m benchmarks.sweep_run --child   (internal: a sweep worker; see benchmarks.sweep_cli)",
          file=sys.stderr)
    sys.exit(2)
