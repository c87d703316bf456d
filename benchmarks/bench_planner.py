"""Planner performance benchmark: lift task timings, validity checks, motion validator, TOPP-RA.

What it measures (one module each in ``benchmarks.measurements``; the tasks in ``benchmarks.bench_tasks``):

* **lift tasks** (``lifts``): ``solve_lift`` on ``n_tasks`` seeded tasks; per phase (approach,
  lift) the plan, retime and verify times, per task the ``LiftResult.timings`` and the wall and
  CPU time around the call. The first call is a warm-up (reported apart, not in the statistics).
* **OMPL on the same phase problems** (``ompl_plans``): ``plan_tcp_path(..., allow_direct=False)``
  with RRTConnect (the lift takes the exact straight segment when it is valid and skips OMPL, so
  the lift's plan time is mostly the direct check).
* **validity checks per second** (``validity``): OMPL's ``si.isValid``, ``Workspace.valid_xz`` in
  a loop and batch ``Workspace.valid`` on the same random states.
* **motion validator segments per second** (``segments``): pure Python, ``si.checkMotion`` and
  batch, on the same random segments.
* **TOPP-RA** (``toppra_grid``): retime time vs gridpoints on the reference task's lift phase; the
  duration at the tasks' 200 gridpoints vs a 4x finer grid on every phase of the successful tasks.
* **targets** (``benchmarks.targets``), PASS/MISS each; **profile** (``lift_profile``): cProfile
  of ``profile_calls`` ``solve_lift`` calls of the reference task, top 15 by cumulative time.

    python -m benchmarks planner [--out DIR] [--tasks N] [--seed S] [--no-profile]

Writes ``planner.json`` and ``planner.md`` to DIR (default ``out/bench``; the report is
``benchmarks.planner_report``). Wall time is ``time.perf_counter``, CPU time ``time.process_time``
(all threads of the process); the load average (``os.getloadavg``) is recorded at the start and the
end. The machine may be shared: when CPU time is well below wall time, the process was waiting for a core.
"""
from __future__ import annotations

import argparse
import json
import time
from dataclasses import dataclass
from pathlib import Path

from torso_planner.files import write_text_atomic

from benchmarks import provenance
from benchmarks.bench_tasks import HEAVY_RANGE_M, feasible_ranges_m, make_tasks
from benchmarks.measurements.lift_profile import profile_lifts
from benchmarks.measurements.lifts import measure_lifts
from benchmarks.measurements.ompl_plans import measure_ompl, plan_figures
from benchmarks.measurements.segments import measure_segments
from benchmarks.measurements.toppra_grid import GRIDPOINTS, measure_toppra
from benchmarks.measurements.validity import measure_validity
from benchmarks.planner_report import table
from benchmarks.targets import verdicts

JSON_NAME = "planner.json"
MD_NAME = "planner.md"


@dataclass(frozen=True)
class PlannerBenchConfig:
    """Sizes of one planner benchmark run (validated: ValueError for a size < 1 or not an integer).

    Attributes:
        n_tasks: seeded lift tasks.
        seed: base seed of the task distances and the random states and segments.
        n_states: random states of the validity-check measurement.
        n_segments: random segments of the motion-validator measurement.
        gridpoints: gridpoint counts of the TOPP-RA timing.
        retime_repeats: rounds of the TOPP-RA timing.
        profile_calls: ``solve_lift`` calls under cProfile (0: no profile).
    """

    n_tasks: int = 100
    seed: int = 0
    n_states: int = 100_000
    n_segments: int = 20_000
    gridpoints: tuple[int, ...] = GRIDPOINTS
    retime_repeats: int = 10
    profile_calls: int = 20

    def __post_init__(self):
        for name in ("n_tasks", "n_states", "n_segments", "retime_repeats"):
            v = getattr(self, name)
            if int(v) != v or v < 1:
                raise ValueError(f"{name} must be an integer >= 1, got {v!r}")
        object.__setattr__(self, "gridpoints", tuple(int(n) for n in self.gridpoints))


def run(n_tasks: int = 100, *, seed: int = 0, n_states: int = 100_000, n_segments: int = 20_000,
        gridpoints=GRIDPOINTS, retime_repeats: int = 10, profile_calls: int = 20) -> dict:
    """Run every part of the benchmark; returns a JSON-ready dict (times in ms unless named _s).

    ``profile_calls = 0`` skips the profile. Raises ValueError for sizes < 1.
    """
    cfg = PlannerBenchConfig(n_tasks, seed, n_states, n_segments, gridpoints, retime_repeats, profile_calls)
    c0, w0 = time.process_time(), time.perf_counter()
    load_start = provenance.loadavg()
    ranges = feasible_ranges_m()
    tasks = make_tasks(cfg.n_tasks, cfg.seed, ranges)
    lift, results, ref = measure_lifts(tasks)
    ompl = measure_ompl(results)
    plan = plan_figures(lift, ompl)
    validity = measure_validity(cfg.n_states, cfg.seed)
    segments = measure_segments(cfg.n_segments, cfg.seed)
    toppra = measure_toppra(results, ref, cfg.gridpoints, cfg.retime_repeats)
    result = {
        "benchmark": "planner", "n_tasks": cfg.n_tasks, "seed": cfg.seed,
        "feasible_ranges_m": {str(k): list(v) for k, v in ranges.items()}, "heavy_range_m": list(HEAVY_RANGE_M),
        "lift": lift, "ompl": ompl, "plan": plan, "validity": validity, "segments": segments, "toppra": toppra,
    }
    result["targets"] = verdicts("planner", result)
    if cfg.profile_calls > 0:
        result["profile"] = profile_lifts(int(cfg.profile_calls))
    machine = provenance.machine()
    result.update({
        "elapsed_wall_s": time.perf_counter() - w0, "elapsed_cpu_s": time.process_time() - c0,
        "loadavg_start": load_start, "loadavg_end": provenance.loadavg(), "cpu_count": machine["cpu_count"],
        "python": machine["python"], "numpy": machine["numpy"], "versions": provenance.versions(),
        "git": provenance.git_state(),
    })
    return result


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m benchmarks planner", description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path("out/bench"), help="output directory (default out/bench)")
    ap.add_argument("--tasks", type=int, default=100, help="number of seeded lift tasks (default 100)")
    ap.add_argument("--seed", type=int, default=0, help="base seed of the task distances and random states")
    ap.add_argument("--states", type=int, default=100_000, help="random states for the validity checks")
    ap.add_argument("--segments", type=int, default=20_000, help="random segments for the motion validator")
    ap.add_argument("--repeats", type=int, default=10, help="repeats per gridpoint count for TOPP-RA")
    ap.add_argument("--profile-calls", type=int, default=20, help="solve_lift calls under cProfile (0: skip)")
    ap.add_argument("--no-profile", action="store_true", help="skip the profile")
    args = ap.parse_args(argv)
    if args.tasks < 1 or args.states < 1 or args.segments < 1 or args.repeats < 1:
        ap.error("--tasks, --states, --segments and --repeats must be >= 1")
    result = run(args.tasks, seed=args.seed, n_states=args.states, n_segments=args.segments,
                 retime_repeats=args.repeats, profile_calls=0 if args.no_profile else args.profile_calls)
    md = table(result)
    print(md)
    args.out.mkdir(parents=True, exist_ok=True)
    write_text_atomic(args.out / JSON_NAME, json.dumps(result, indent=2, default=str) + "\n")
    write_text_atomic(args.out / MD_NAME, md + "\n")
    print(f"wrote {args.out / JSON_NAME} and {args.out / MD_NAME}")
    return 0


if __name__ == "__main__":
    import sys
    sys.exit(main())
