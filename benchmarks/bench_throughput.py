"""Sweep throughput: lift plans per second end to end, on all cores versus one.

``python -m benchmarks throughput [--out DIR] [--draws N] [--jobs J]``. A fixed seeded sweep
(payloads 0, 5, 10, 15, 20, 40 kg x N random object positions, RRTConnect, default margins; about
half of them cannot be lifted and fail fast in the grasp search) runs
three ways in the same process, so the ratios survive a noisy machine:

* in-process serial loop of ``solve_lift`` (no worker processes: the per-plan cost);
* the sweep executor with 1 worker child (adds the process protocol and the incremental store);
* the sweep executor with J worker children (default: all cores).

Worker start-up (importing OMPL, Pinocchio, TOPP-RA) is paid once per child and is inside the
measured wall time. Writes ``throughput.json`` and ``throughput.md``.
"""
from __future__ import annotations

import argparse
import json
import os
import tempfile
import time
from pathlib import Path

from torso_planner.files import write_text_atomic

from torso_planner.sweep.engine import SweepSpec
from torso_planner.sweep.local import run_local
from torso_planner.sweep.store import SweepStore
from torso_planner.sweep.worker import solve_run
from benchmarks.targets import target

TARGET = target("sweep_plans_per_s")
"""The throughput target (``benchmarks.targets``): plans/s on all cores."""


def make_spec(draws: int) -> SweepSpec:
    return SweepSpec(name="throughput", payloads_kg=(0.0, 5.0, 10.0, 15.0, 20.0, 40.0), planners=("RRTConnect",),
                     margins=("default",), draws=draws, seed=0)


def run(draws: int = 50, jobs: int | None = None) -> dict:
    spec = make_spec(draws)
    runs = spec.runs()
    jobs = jobs or os.cpu_count() or 1
    t0 = time.perf_counter()
    n_ok = sum(solve_run(r).ok for r in runs)
    serial_s = time.perf_counter() - t0
    out = {"benchmark": "throughput", "n_runs": len(runs), "n_ok": n_ok, "jobs": jobs,
           "cpu_count": os.cpu_count(), "loadavg_start": os.getloadavg(),
           "serial_in_process": {"wall_s": serial_s, "plans_per_s": len(runs) / serial_s, "n_ok": n_ok,
                                 "ok_plans_per_s": n_ok / serial_s}}
    for label, j in (("executor_1_worker", 1), (f"executor_{jobs}_workers", jobs)):
        with tempfile.TemporaryDirectory() as tmp:
            summ = run_local(runs, SweepStore(tmp), jobs=j, timeout_s=60.0)
        out[label] = {"wall_s": summ.wall_s, "plans_per_s": summ.runs_per_s, "n_ok": summ.n_ok,
                      "ok_plans_per_s": summ.n_ok / summ.wall_s if summ.wall_s > 0 else float("nan")}
    best = out[f"executor_{jobs}_workers"]["plans_per_s"]
    out["speedup_all_cores_vs_1_worker"] = best / out["executor_1_worker"]["plans_per_s"]
    out["target_plans_per_s"] = TARGET.limit
    out["pass"] = TARGET.passes(best) is True
    out["loadavg_end"] = os.getloadavg()
    return out


def table(res: dict) -> str:
    j = res["jobs"]
    rows = [("serial loop, in process", res["serial_in_process"]),
            ("sweep executor, 1 worker", res["executor_1_worker"]),
            (f"sweep executor, {j} workers", res[f"executor_{j}_workers"])]
    lines = [f"# Sweep throughput ({res['n_runs']} lift runs, {res['n_ok']} ok)", "",
             f"Load average at start {tuple(round(v, 2) for v in res['loadavg_start'])} on {res['cpu_count']} cores.", "",
             "Plans/s counts every run (a payload that cannot be lifted fails fast in the grasp search); "
             "successful lifts/s counts only verified trajectories.", "",
             "| mode | wall [s] | plans/s | successful lifts | successful lifts/s |", "| --- | ---: | ---: | ---: | ---: |"]
    lines += [f"| {name} | {r['wall_s']:.2f} | {r['plans_per_s']:.1f} | {r['n_ok']} | {r['ok_plans_per_s']:.1f} |"
              for name, r in rows]
    lines += ["", f"{j} workers vs 1 worker: {res['speedup_all_cores_vs_1_worker']:.2f}x; target {TARGET.comparison} "
              f"{res['target_plans_per_s']:g} {TARGET.unit}: {'PASS' if res['pass'] else 'MISS'}"]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m benchmarks throughput", description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path("out/bench"))
    ap.add_argument("--draws", type=int, default=50, help="object positions per payload (6 payloads)")
    ap.add_argument("--jobs", type=int, default=None, help="worker children (default: all cores)")
    args = ap.parse_args(argv)
    res = run(args.draws, args.jobs)
    args.out.mkdir(parents=True, exist_ok=True)
    write_text_atomic(args.out / "throughput.json", json.dumps(res, indent=2))
    md = table(res)
    write_text_atomic(args.out / "throughput.md", md + "\n")
    print(md)
    return 0
