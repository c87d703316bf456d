"""Sweep throughput: lift plans per second end to end, on all cores versus one, and the default sweep's wall time.

``python -m benchmarks throughput [--out DIR] [--draws N] [--jobs J] [--every K | --full] [--repeat R]
[--modes serial,1,all] [--no-default]``. Two workloads, each run three ways in the same process, so
that the ratios survive a noisy machine:

* the *throughput sweep*: a fixed seeded sweep (payloads 0, 5, 10, 15, 20, 40 kg x N random object
  positions, RRTConnect, default margins; about half of them cannot be lifted and fail fast in the
  grasp search);
* the *default sweep* (``torso bench default``: 17 payloads x 100 positions x RRTConnect and KPIECE1,
  always planned with OMPL, 3400 runs): every K-th of its runs (default 10: all payloads and both
  planners at 10 of the 100 positions, the same mix of fast grasp-search failures and full lifts),
  or all of them (``--full``: its real wall time; the JSON section is then ``default_sweep_full``,
  else ``default_sweep``). Worker start-up does not shrink with the subset (about 1.7 s of CPU per
  child), so only ``--full`` gives the default sweep's ratio; ``wall_s_full_scaled`` of a subset
  counts the start-up ten times.

The three ways (``--modes``): ``serial``, the in-process loop of ``solve_lift`` (``sweep_worker.solve_run``:
no worker processes, no records, no store: the per-plan cost); ``1``, the sweep executor with 1 worker
child (adds the process protocol, the records and the incremental store); ``all``, the executor with J
worker children (default: all cores). Worker start-up (importing OMPL, Pinocchio, TOPP-RA) is paid once
per child and is inside the measured wall time. The issue's ratio is ``speedup_all_cores_vs_serial``
(serial wall / J-worker wall); ``--repeat R`` runs the modes R times in turn and reports every
repetition's figures and ratios, each with the load average before it, and their medians. CPU time
(this process plus its children) beside each wall time shows a shared machine: CPU well below
wall x processes means they waited for a core. Writes ``throughput.json`` and ``throughput.md``.
"""
from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import tempfile
from pathlib import Path

from torso_planner.files import write_text_atomic

from torso_planner.sweep.engine import SweepSpec, load_spec
from torso_planner.sweep.local import run_local
from torso_planner.sweep.store import SweepStore
from torso_planner.sweep.worker import solve_run
from benchmarks.clock import timed
from benchmarks.targets import target

TARGET = target("sweep_plans_per_s")
"""The throughput target (``benchmarks.targets``): plans/s on all cores."""
DEFAULT_SPEC = "default"
"""The shipped spec of the default sweep (``torso bench default``)."""
DEFAULT_EVERY = 10
"""Every how many runs of the default sweep are measured unless ``--full``."""
MODES = ("serial", "1", "all")


def make_spec(draws: int) -> SweepSpec:
    return SweepSpec(name="throughput", payloads_kg=(0.0, 5.0, 10.0, 15.0, 20.0, 40.0), planners=("RRTConnect",),
                     margins=("default",), draws=draws, seed=0)


def _children_cpu_s() -> float:
    ru = resource.getrusage(resource.RUSAGE_CHILDREN)
    return ru.ru_utime + ru.ru_stime


def _figures(n_runs: int, n_ok: int, wall_s: float, cpu_s: float, load: float) -> dict:
    return {"wall_s": wall_s, "cpu_s": cpu_s, "plans_per_s": n_runs / wall_s, "n_ok": n_ok,
            "ok_plans_per_s": n_ok / wall_s, "loadavg_1min_before": load}


def serial_loop(runs) -> dict:
    """The in-process loop of ``solve_lift`` over ``runs``."""
    load = os.getloadavg()[0]
    t = timed(lambda: sum(solve_run(r).ok for r in runs))
    return _figures(len(runs), t.value, t.wall_s, t.cpu_s, load)


def executor(runs, jobs: int) -> dict:
    """``run_local`` of ``runs`` on ``jobs`` worker children into a fresh store (fsync on, as a sweep)."""
    load, c0 = os.getloadavg()[0], _children_cpu_s()
    with tempfile.TemporaryDirectory() as tmp:
        t = timed(lambda: run_local(runs, SweepStore(tmp), jobs=jobs, timeout_s=60.0))
    children = _children_cpu_s() - c0
    return dict(_figures(len(runs), t.value.n_ok, t.value.wall_s, t.cpu_s + children, load),
                cpu_parent_s=t.cpu_s, cpu_children_s=children)


def _label(mode: str, jobs: int) -> str:
    return {"serial": "serial_in_process", "1": "executor_1_worker"}.get(mode, f"executor_{jobs}_workers")


def _ratio(rep: dict, num: str, den: str) -> float:
    """How many times faster ``num`` was than ``den`` in one repetition (NaN if one is missing)."""
    return rep[den]["wall_s"] / rep[num]["wall_s"] if num in rep and den in rep else float("nan")


def measure(runs, jobs: int, modes=MODES, repeat: int = 1) -> dict:
    """The modes on ``runs``, ``repeat`` times in turn: every repetition, the medians and the ratios."""
    labels = [_label(m, jobs) for m in modes]
    reps = []
    for _ in range(repeat):
        rep = {}
        for mode, label in zip(modes, labels):
            rep[label] = serial_loop(runs) if mode == "serial" else executor(runs, 1 if mode == "1" else jobs)
        all_ = _label("all", jobs)
        rep["speedup_all_cores_vs_serial"] = _ratio(rep, all_, "serial_in_process")
        rep["speedup_all_cores_vs_1_worker"] = _ratio(rep, all_, "executor_1_worker")
        reps.append(rep)
    out = {"n_runs": len(runs), "n_ok": reps[0][labels[0]]["n_ok"], "repeats": reps}
    if len({r[k]["n_ok"] for r in reps for k in labels}) != 1:
        out["n_ok_differs"] = {k: [r[k]["n_ok"] for r in reps] for k in labels}   # a bug: the same runs
    for label in labels:
        walls = [r[label]["wall_s"] for r in reps]
        best = reps[walls.index(sorted(walls)[(len(walls) - 1) // 2])][label]       # the (lower) median repetition
        out[label] = dict(best, wall_s_all=walls)
    for key in ("speedup_all_cores_vs_serial", "speedup_all_cores_vs_1_worker"):
        out[key] = statistics.median(r[key] for r in reps)
    return out


def default_runs(every: int | None):
    """The default sweep's runs: all (``every`` None) or every ``every``-th."""
    runs = load_spec(DEFAULT_SPEC).runs()
    return runs if every is None else runs[::every], len(runs)


def run(draws: int = 50, jobs: int | None = None, *, modes=MODES, repeat: int = 1, default: bool = True,
        every: int | None = DEFAULT_EVERY) -> dict:
    jobs = jobs or os.cpu_count() or 1
    out = {"benchmark": "throughput", "jobs": jobs, "cpu_count": os.cpu_count(), "loadavg_start": os.getloadavg(),
           "modes": list(modes), "repeat": repeat}
    if draws > 0:
        out.update(measure(make_spec(draws).runs(), jobs, modes, repeat))
    best = out.get(f"executor_{jobs}_workers", {}).get("plans_per_s", float("nan"))
    out["target_plans_per_s"] = TARGET.limit
    out["pass"] = TARGET.passes(best) is True
    if default:
        runs, n_full = default_runs(every)
        d = {"spec": DEFAULT_SPEC, "every": every or 1, "n_runs_full": n_full}
        d.update(measure(runs, jobs, modes, repeat))
        for label in (_label(m, jobs) for m in modes):
            d[label]["wall_s_full_scaled"] = d[label]["wall_s"] * n_full / len(runs)
        out["default_sweep_full" if every is None else "default_sweep"] = d
    out["loadavg_end"] = os.getloadavg()
    return out


def _rows(res: dict) -> list[str]:
    j = res["jobs"]
    names = {"serial_in_process": "serial loop, in process", "executor_1_worker": "sweep executor, 1 worker",
             f"executor_{j}_workers": f"sweep executor, {j} workers"}
    lines = ["| mode | wall [s] | CPU [s] | plans/s | successful lifts | successful lifts/s | load before |",
             "| --- | ---: | ---: | ---: | ---: | ---: | ---: |"]
    for key, name in names.items():
        r = res.get(key)
        if r is None:
            continue
        cpu = f"{r['cpu_s']:.2f}" if "cpu_s" in r else "-"
        load = f"{r['loadavg_1min_before']:.2f}" if "loadavg_1min_before" in r else "-"
        walls = r.get("wall_s_all", [])
        extra = f" (all: {', '.join(f'{w:.2f}' for w in walls)})" if len(walls) > 1 else ""
        lines.append(f"| {name} | {r['wall_s']:.2f}{extra} | {cpu} | {r['plans_per_s']:.1f} | {r['n_ok']} | "
                     f"{r['ok_plans_per_s']:.1f} | {load} |")
    return lines


def _ratios(res: dict, vs_1_worker: bool = True) -> list[str]:
    j = res["jobs"]
    out = []
    for key, what in (("speedup_all_cores_vs_serial", "the serial in-process loop"),
                      ("speedup_all_cores_vs_1_worker", "1 worker"))[:2 if vs_1_worker else 1]:
        if key in res and res[key] == res[key]:
            reps = [r[key] for r in res.get("repeats", []) if r[key] == r[key]]
            each = f" (each repetition: {', '.join(f'{v:.2f}x' for v in reps)})" if len(reps) > 1 else ""
            out.append(f"{j} workers vs {what}: {res[key]:.2f}x{each}")
    return out


def table(res: dict) -> str:
    j = res["jobs"]
    what = f"{res['n_runs']} lift runs, {res['n_ok']} ok" if "n_runs" in res else "the default sweep only"
    lines = [f"# Sweep throughput ({what})", "",
             f"Load average at start {tuple(round(v, 2) for v in res['loadavg_start'])} on {res['cpu_count']} cores.", "",
             "Plans/s counts every run (a payload that cannot be lifted fails fast in the grasp search); "
             "successful lifts/s counts only verified trajectories. With repetitions: the median one.", ""]
    if "n_runs" in res:
        lines += _rows(res) + [""] + _ratios(res, vs_1_worker=False)     # vs 1 worker: the last line
    d = res.get("default_sweep_full") or res.get("default_sweep")
    if d:
        sub = "all its runs" if d["every"] == 1 else f"every {d['every']}th run ({d['n_runs']} of {d['n_runs_full']})"
        lines += ["", f"## Default sweep (`torso bench {d['spec']}`), {sub}, {d['n_ok']} ok", ""]
        lines += _rows(dict(d, jobs=j)) + [""] + _ratios(dict(d, jobs=j))
        pool = d.get(f"executor_{j}_workers")
        if pool is not None and d["every"] != 1:
            lines.append(f"default sweep wall time on {j} workers, scaled to its {d['n_runs_full']} runs: "
                         f"{pool['wall_s_full_scaled']:.0f} s (serial loop: "
                         f"{d.get('serial_in_process', {}).get('wall_s_full_scaled', float('nan')):.0f} s)")
        elif pool is not None:
            lines.append(f"default sweep wall time on {j} workers: {pool['wall_s']:.1f} s")
    goal = f"target {TARGET.comparison} {res['target_plans_per_s']:g} {TARGET.unit}"
    if "n_runs" not in res:
        lines += ["", f"throughput sweep {goal}: not measured (--draws 0)"]
    else:
        lines += ["", f"{j} workers vs 1 worker: {res.get('speedup_all_cores_vs_1_worker', float('nan')):.2f}x; "
                  f"{goal}: {'PASS' if res['pass'] else 'MISS'}"]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m benchmarks throughput", description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path("out/bench"))
    ap.add_argument("--draws", type=int, default=50, help="throughput sweep: object positions per payload (6 payloads; "
                    "0: only the default sweep)")
    ap.add_argument("--jobs", type=int, default=None, help="worker children (default: all cores)")
    ap.add_argument("--every", type=int, default=DEFAULT_EVERY, help="default sweep: every K-th run (default 10)")
    ap.add_argument("--full", action="store_true", help="default sweep: all of its 3400 runs (its real wall time)")
    ap.add_argument("--no-default", dest="default", action="store_false", help="only the throughput sweep")
    ap.add_argument("--repeat", type=int, default=1, help="run the modes this many times in turn (median reported)")
    ap.add_argument("--modes", default=",".join(MODES), help="comma-separated: serial, 1 (worker), all (cores)")
    args = ap.parse_args(argv)
    modes = tuple(m.strip() for m in args.modes.split(",") if m.strip())
    if not modes or set(modes) - set(MODES) or args.repeat < 1 or args.every < 1 or args.draws < 0:
        ap.error(f"--modes takes {', '.join(MODES)}; --repeat and --every at least 1, --draws at least 0")
    if args.draws == 0 and not args.default:
        ap.error("--draws 0 with --no-default measures nothing")
    res = run(args.draws, args.jobs, modes=modes, repeat=args.repeat, default=args.default,
              every=None if args.full else args.every)
    args.out.mkdir(parents=True, exist_ok=True)
    write_text_atomic(args.out / "throughput.json", json.dumps(res, indent=2))
    md = table(res)
    write_text_atomic(args.out / "throughput.md", md + "\n")
    print(md)
    return 0
