"""The worker protocol of a sweep: one run at a time in a child process, one JSON line each way.

Every run is executed in a *worker child*: a ``python -m torso_planner.sweep.worker --child``
process. Once its imports are done it prints ``READY_LINE``; then it reads one run per line on
stdin (``Run.to_dict()`` as JSON: the ``LiftTask`` as plain data, since no OMPL object can be
pickled or cross a process boundary), builds everything from the task parameters, calls
``solve_lift`` (then, for a run with an execution draw, executes the lift in MuJoCo:
``torso_planner.sweep.execute``) and writes the run's record (``torso_planner.sweep.records``) as one JSON line back.
Anything else the child prints to stdout (OMPL's info output) goes to its stderr. EOF on stdin
ends it (so a child whose parent died exits).

``WorkerChild`` is the parent's side: it starts the child (one core: OMP/BLAS/feasibility threads
set to 1), waits for the ready line (start-up never counts against a run's timeout), sends a run
and receives its record; a run that takes longer than the per-run timeout is killed and recorded
``run_timeout``, a child that dies is recorded ``crashed`` (with its exit code or signal), and the
next ``send`` starts a fresh child.
"""
from __future__ import annotations

import json
import logging
import os
import select
import subprocess
import sys
import time

from torso_planner.sweep.run_spec import Run
from torso_planner.sweep.records import STATUS_CRASHED, STATUS_ERROR, STATUS_RUN_TIMEOUT, failure_record, record_of, worker_name
from torso_planner.tasks.lift import solve_lift
from torso_planner.sweep.execute import execution_fields
import torso_planner.tasks.lift  # noqa: F401 -- imported before the first run, so that its time is not the import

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


# ====================================================================== the child's side
def solve_run(run: Run):
    """``solve_lift`` of one run, as every sweep solves it (returns the ``LiftResult``).

    A sweep keeps no trajectory files, so the table is assembled at ``SWEEP_TABLE_RATE_HZ`` (each
    phase is still verified at 1 kHz inside solve_lift; the table gets the same final check as
    ``torso check``).
    """
    return solve_lift(run.lift_task(), export_rate_hz=SWEEP_TABLE_RATE_HZ)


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
    """Worker child loop: one run per stdin line -> one record per line on the original stdout."""
    proto = os.fdopen(os.dup(1), "w", buffering=1, encoding="utf-8")
    os.dup2(2, 1)                      # anything else printing to stdout (OMPL's info output) goes to stderr
    sys.stdout = sys.stderr
    logging.basicConfig(level=logging.WARNING, format=f"worker {os.getpid()} %(levelname)s %(name)s: %(message)s")
    logging.getLogger("toppra").setLevel(logging.ERROR)
    from ompl import util as ou
    ou.setLogLevel(ou.LOG_ERROR)
    import gc
    gc.collect()
    gc.freeze()    # the imported modules out of the cyclic GC: its full passes over them (30-70 ms,
    #                measured by benchmarks.bench_scene_plan) would land inside runs
    proto.write(READY_LINE + "\n")    # the parent starts a run's clock only after this
    proto.flush()
    for line in sys.stdin:
        if not line.strip():
            continue
        run = Run.from_dict(json.loads(line))
        proto.write(json.dumps(execute_run(run)) + "\n")
        proto.flush()
    gc.unfreeze()                     # let the exit collect them: frozen nanobind objects are reported leaked
    gc.collect()
    return 0


# ====================================================================== the parent's side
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
        env = dict(os.environ, **CHILD_ENV)   # one core per worker process
        # its own session: a Ctrl-C in the terminal reaches only the parent, which stops the children itself
        # (no KeyboardInterrupt tracebacks from every child); a child whose parent died exits at EOF on stdin
        self.proc = subprocess.Popen([sys.executable, "-m", CHILD_MODULE, "--child"],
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


if __name__ == "__main__":
    if sys.argv[1:] == ["--child"]:
        sys.exit(child_main())
    print(f"usage: python -m {CHILD_MODULE} --child   (internal: a sweep worker; see torso_planner.sweep.cli)",
          file=sys.stderr)
    sys.exit(2)
