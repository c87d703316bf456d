"""The worker protocol of a sweep: runs in a child process, a batch of runs per line in, a record per line out.

Every run is executed in a *worker child*: a ``python -m torso_planner.sweep.worker --child``
process. Once its imports are done it prints ``READY_LINE``; then it reads one *batch* per line on
stdin (a JSON array of ``Run.to_dict()``: the ``LiftTask`` as plain data, since no OMPL object can
be pickled or cross a process boundary), and for each run in order builds everything from the task
parameters, calls ``solve_lift`` (then, for a run with an execution draw, executes the lift in
MuJoCo: ``torso_planner.sweep.execute``) and writes the run's record (``torso_planner.sweep.records``)
as one JSON line ``{"done_at": <time.monotonic()>, "record": {...}}`` the moment it is finished (a run
of a few ms waits neither for a pipe round trip nor for the parent). Anything else the child prints to
stdout (OMPL's info output) goes to its stderr. EOF on stdin ends it (a child whose parent died exits),
without the interpreter's tear-down (``os._exit``), which would only free memory.

What a child reuses between runs is what is immutable and keyed by value: the robot of a task's
``torso`` name (``robot_of``: resolved once per process instead of a file lookup per call), and the
caches of ``torso_planner.workspace.cache`` (workspaces, Pinocchio models) that ``solve_lift`` and the
records use. What depends on the run (the task, its OMPL problem and seed) is built per run.

``WorkerChild`` is the parent's side: it starts the child (one core: OMP/BLAS/feasibility threads
set to 1), waits for the ready line (start-up never counts against a run's timeout), sends batches
(``send``; written without blocking: ``flush_input``) and collects the records as they come
(``collect``). The clock of each run starts when the child finished the run before it (the child's
``done_at``; ``time.monotonic`` is one clock for all processes of the machine), or when the batch
was sent to an idle child. A run that takes longer than the per-run timeout is killed with its
child and recorded ``run_timeout`` (``expire``), a child that dies is recorded ``crashed`` for the
run it was executing (with its exit code or signal); in both cases the runs of its batches that had
not started come back as ``Delivery.unfinished`` for the caller to run again, and the next ``send``
starts a fresh child.
"""
from __future__ import annotations

import functools
import gc
import json
import logging
import os
import select
import subprocess
import sys
import time
from collections import deque
from typing import NamedTuple

from ompl import util as ou

from torso_planner.model.torso import Torso
from torso_planner.sweep.run_spec import Run
from torso_planner.sweep.records import STATUS_CRASHED, STATUS_ERROR, STATUS_RUN_TIMEOUT, failure_record, record_of, worker_name
from torso_planner.tasks.lift import LiftTask, solve_lift
from torso_planner.sweep.execute import execution_fields

log = logging.getLogger(__name__)

CHILD_MODULE = "torso_planner.sweep.worker"
"""The module a worker child runs (``python -m CHILD_MODULE --child``)."""
READY_LINE = '{"ready": true}'
"""What a worker child prints once its imports are done."""
STARTUP_TIMEOUT_S = 120.0
"""How long a worker child may take to import everything before it counts as crashed [s]."""
SWEEP_TABLE_RATE_HZ = 200.0
"""Sample rate of the (discarded) trajectory table of a sweep run [Hz]."""
CHILD_ENV = {"OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1",
             "TORSO_FEASIBILITY_THREADS": "1", "PYTHONUNBUFFERED": "1"}
"""Environment of a worker child on top of the parent's: one core per worker process."""
READ_CHUNK = 1 << 20
"""Bytes read from a child's stdout at a time."""


# ====================================================================== the child's side
@functools.lru_cache(maxsize=8)
def robot_of(name: str) -> Torso:
    """The robot of a task's ``torso`` name or file, resolved once per process (``Torso.load`` looks
    the file up on every call; a sweep's runs all name the same robot)."""
    return Torso.load(name)


def lift_task_of(run: Run) -> LiftTask:
    """``run.lift_task()``, with a robot given by name taken from ``robot_of`` (the same ``Torso``
    object that ``Torso.load`` returns: the task solves the same)."""
    d = run.task
    if isinstance(d.get("torso"), str):
        d = dict(d, torso=robot_of(d["torso"]))
    return LiftTask.from_dict(d)


def solve_run(run: Run):
    """``solve_lift`` of one run, as every sweep solves it (returns the ``LiftResult``).

    A sweep keeps no trajectory files, so the table is assembled at ``SWEEP_TABLE_RATE_HZ`` (each
    phase is still verified at 1 kHz inside solve_lift; the table gets the same final check as
    ``torso check``).
    """
    return solve_lift(lift_task_of(run), export_rate_hz=SWEEP_TABLE_RATE_HZ)


def execute_run(run: Run) -> dict:
    """Solve one run in this process (and, with an execution draw, execute the lift in MuJoCo:
    ``torso_planner.sweep.execute``) and return its record; an exception becomes an ``error`` record."""
    t0 = time.perf_counter()
    try:
        result = solve_run(run)
        fields = execution_fields(run, result) if run.execution is not None else {}
        return dict(record_of(run, result, time.perf_counter() - t0), **fields)
    except Exception as exc:  # noqa: BLE001 -- any exception is a bug in a run; record it, keep sweeping
        log.exception("run %s raised", run.run_id)
        return failure_record(run, STATUS_ERROR, f"{type(exc).__name__}: {exc}", wall_s=time.perf_counter() - t0,
                              worker=worker_name())


def child_main() -> int:
    """Worker child loop: one batch of runs per stdin line -> one record per run on the original stdout."""
    proto = os.fdopen(os.dup(1), "w", buffering=1, encoding="utf-8")
    os.dup2(2, 1)                      # anything else printing to stdout (OMPL's info output) goes to stderr
    sys.stdout = sys.stderr
    logging.basicConfig(level=logging.WARNING, format=f"worker {os.getpid()} %(levelname)s %(name)s: %(message)s")
    logging.getLogger("toppra").setLevel(logging.ERROR)
    ou.setLogLevel(ou.LOG_ERROR)
    gc.collect()
    gc.freeze()    # the imported modules out of the cyclic GC: its full passes over them (30-70 ms,
    #                measured by benchmarks.bench_scene_plan) would land inside runs
    proto.write(READY_LINE + "\n")    # the parent starts a run's clock only after this
    proto.flush()
    for line in sys.stdin:
        if not line.strip():
            continue
        batch = json.loads(line)
        for d in batch if isinstance(batch, list) else [batch]:
            rec = execute_run(Run.from_dict(d))
            proto.write(json.dumps({"done_at": time.monotonic(), "record": rec}) + "\n")
            proto.flush()
    # EOF: leave at once. The interpreter's tear-down (unfreezing and collecting the imported
    # modules, then finalizing them: most of a second) would only free memory, and a frozen
    # nanobind object that is not collected is reported leaked at exit.
    proto.flush()
    sys.stderr.flush()
    os._exit(0)


# ====================================================================== the parent's side
class Delivery(NamedTuple):
    """What a child gave back: the records of finished runs (in order; a ``crashed`` or ``run_timeout``
    one for the run it was executing when it died or was killed) and the runs it had been sent but
    never started (to be run again)."""

    records: list
    unfinished: list


class WorkerChild:
    """A worker child process driven by batches of runs (see the module docstring).

    Args:
        stderr: file object for the child's stderr (None: inherit).

    ``runs`` are the runs sent and not yet reported, in order; the first is executing (``run``)
    since ``started_at`` (``time.monotonic``).
    """

    def __init__(self, stderr=None):
        self.stderr = stderr
        self.proc: subprocess.Popen | None = None
        self.runs: deque[Run] = deque()
        self._sent_at: deque[float] = deque()   # when each of ``runs`` was sent
        self.started_at = 0.0
        self._ready = False
        self._inbuf = bytearray()           # bytes read from the child, not yet a whole line
        self._outbuf = bytearray()          # bytes for the child's stdin, not yet written
        self._stash: deque[dict] = deque()  # records collected by ``receive`` beyond the one it returns

    @property
    def run(self) -> Run | None:
        """The run the child is executing (None: idle)."""
        return self.runs[0] if self.runs else None

    def start(self) -> None:
        """Start the child if it is not running (it imports OMPL, Pinocchio, TOPP-RA: about 1.5 s).

        A child that died with runs in flight is left for ``collect`` to report (its runs are not
        handed to a new child)."""
        if self.proc is not None and self.proc.poll() is not None and not self.runs:
            self._release()
        if self.proc is None:
            self._spawn()
            self._ready = False

    def _spawn(self) -> None:
        env = dict(os.environ, **CHILD_ENV)   # one core per worker process
        # its own session: a Ctrl-C in the terminal reaches only the parent, which stops the children itself
        # (no KeyboardInterrupt tracebacks from every child); a child whose parent died exits at EOF on stdin
        self.proc = subprocess.Popen([sys.executable, "-m", CHILD_MODULE, "--child"],
                                     stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=self.stderr,
                                     bufsize=0, env=env, start_new_session=True)
        os.set_blocking(self.proc.stdin.fileno(), False)   # the parent never waits for a busy child to read
        self._inbuf.clear()
        self._outbuf.clear()

    def _wait_ready(self) -> None:
        """Wait for the child's ready line, so that start-up never counts against a run's timeout.

        A child that does not get ready within STARTUP_TIMEOUT_S is killed; its runs are then
        recorded (the first as crashed) by ``collect``.
        """
        if self._ready:
            return
        deadline = time.monotonic() + STARTUP_TIMEOUT_S
        while b"\n" not in self._inbuf:
            r, _, _ = select.select([self.proc.stdout], [], [], max(0.0, deadline - time.monotonic()))
            chunk = os.read(self.proc.stdout.fileno(), READ_CHUNK) if r else b""
            if not chunk:
                break
            self._inbuf += chunk
        line, sep, rest = bytes(self._inbuf).partition(b"\n")
        self._ready = bool(sep) and line.strip() == READY_LINE.encode()
        self._inbuf[:] = rest
        if not self._ready and self.proc.poll() is None:
            self.proc.kill()

    def send(self, runs) -> None:
        """Queue a run or a list of runs on the child (one line; started first if not running)."""
        runs = [runs] if isinstance(runs, Run) else list(runs)
        self.start()
        self._wait_ready()
        now = time.monotonic()
        if not self.runs:
            self.started_at = now
        self.runs.extend(runs)
        self._sent_at.extend([now] * len(runs))
        self._outbuf += (json.dumps([r.to_dict() for r in runs]) + "\n").encode()
        self.flush_input()

    def flush_input(self) -> None:
        """Write what the child's stdin pipe takes now of the queued batches (never blocks)."""
        while self._outbuf:
            try:
                n = os.write(self.proc.stdin.fileno(), self._outbuf)
            except BlockingIOError:
                return
            except (BrokenPipeError, OSError):       # it died; collect() reports its runs
                self._outbuf.clear()
                return
            del self._outbuf[:n]

    @property
    def wants_write(self) -> bool:
        """Queued input is waiting for room in the child's stdin pipe."""
        return bool(self._outbuf) and self.proc is not None

    def fileno(self) -> int:
        return self.proc.stdout.fileno()

    def collect(self) -> Delivery:
        """The records the child has written (call when its stdout is readable: one read, no waiting).

        If the child has died, its runs end here: the one it was executing is recorded ``crashed``, the
        others are ``unfinished``.
        """
        chunk = os.read(self.proc.stdout.fileno(), READ_CHUNK)
        records = self._parse(chunk)
        if chunk:
            return Delivery(records, [])
        return self._died(records)

    def _parse(self, chunk: bytes) -> list[dict]:
        self._inbuf += chunk
        *lines, rest = bytes(self._inbuf).split(b"\n")
        self._inbuf[:] = rest
        out = []
        for line in lines:
            if not line.strip():
                continue
            msg = json.loads(line)
            run = self._pop()
            rec = msg["record"]
            if rec.get("run_id") != run.run_id:
                log.error("worker %s reported run %s while executing %s", self.proc.pid, rec.get("run_id"), run.run_id)
            if self.runs:       # the next run started when this one was done, or when it was sent if later
                self.started_at = min(max(float(msg["done_at"]), self._sent_at[0]), time.monotonic())
            out.append(rec)
        return out

    def _died(self, records: list) -> Delivery:
        """The child's stdout is closed: reap it; its executing run is ``crashed``, the rest ``unfinished``."""
        try:
            code = self.proc.wait(timeout=5.0)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            code = self.proc.wait()
        self._release()
        if not self.runs:
            return Delivery(records, [])
        run, wall = self._pop(), time.monotonic() - self.started_at
        how = f"killed by signal {-code}" if code is not None and code < 0 else f"exit code {code}"
        records.append(failure_record(run, STATUS_CRASHED, f"the worker process died during the run ({how})",
                                      wall_s=wall))
        return Delivery(records, self._take_runs())

    def receive(self) -> dict:
        """The next record of this child (waits for it; a dead child's run is recorded ``crashed``)."""
        while not self._stash:
            if self.proc is None:
                raise RuntimeError("receive() on a worker child with no run in flight")
            if self._wait_io(None):
                self._stash.extend(self.collect().records)
        return self._stash.popleft()

    def _wait_io(self, timeout_s: float | None) -> bool:
        """Wait until the child's stdout is readable (True) or ``timeout_s`` [s] passed (False),
        writing queued input as its pipe takes it."""
        ready, writable, _ = select.select([self], [self.proc.stdin] if self.wants_write else [], [], timeout_s)
        if writable:
            self.flush_input()
        return bool(ready)

    def timed_out(self, timeout_s: float) -> bool:
        return self.run is not None and time.monotonic() - self.started_at > timeout_s

    def time_left(self, timeout_s: float) -> float:
        return max(0.0, timeout_s - (time.monotonic() - self.started_at))

    def expire(self, timeout_s: float) -> Delivery:
        """Kill the child if the run it is executing is past ``timeout_s`` [s] (recorded ``run_timeout``;
        its other runs are ``unfinished``). Records it wrote before are read first (non-blocking)."""
        records: list = []
        if self.proc is not None and select.select([self], [], [], 0.0)[0]:
            got = self.collect()
            if got.unfinished or self.proc is None:
                return got
            records = got.records
        if not self.timed_out(timeout_s):
            return Delivery(records, [])
        run, wall = self._pop(), time.monotonic() - self.started_at
        self.kill()
        records.append(failure_record(run, STATUS_RUN_TIMEOUT, f"the run took longer than the {timeout_s:g} s run "
                                      "timeout and was killed", wall_s=wall))
        return Delivery(records, self._take_runs())

    def call(self, run: Run, timeout_s: float) -> dict:
        """Run one task and wait for it (timeout -> ``run_timeout`` record)."""
        self.send(run)
        while True:
            got = self.collect() if self._wait_io(self.time_left(timeout_s)) else self.expire(timeout_s)
            if got.records:
                return got.records[0]

    def _pop(self) -> Run:
        self._sent_at.popleft()
        return self.runs.popleft()

    def _take_runs(self) -> list[Run]:
        out = list(self.runs)
        self.runs.clear()
        self._sent_at.clear()
        return out

    def _release(self) -> None:
        for f in (self.proc.stdin, self.proc.stdout):
            try:
                f.close()
            except OSError:
                pass
        self.proc = None
        self._ready = False
        self._inbuf.clear()
        self._outbuf.clear()

    def kill(self) -> None:
        """Kill the child now (its runs in flight stay in ``runs``)."""
        if self.proc is not None:
            if self.proc.poll() is None:
                self.proc.kill()
            self.proc.wait()
            self._release()

    def close_input(self) -> None:
        """Ask the child to exit (EOF on its stdin); ``close`` waits for it."""
        if self.proc is not None and not self.proc.stdin.closed:
            try:
                self.proc.stdin.close()
            except OSError:
                pass

    def close(self) -> None:
        """Ask the child to exit (EOF on its stdin), kill it if it does not within 5 s."""
        if self.proc is None:
            return
        self.close_input()
        try:
            self.proc.wait(timeout=5.0)
        except subprocess.TimeoutExpired:
            pass
        self.kill()


if __name__ == "__main__":
    if sys.argv[1:] == ["--child"]:
        sys.exit(child_main())
    print(f"usage: python -m {CHILD_MODULE} --child   (internal: a sweep worker; see torso_planner.sweep.cli)",
          file=sys.stderr)
    sys.exit(2)
