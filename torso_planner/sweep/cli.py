"""Run a lift-from-floor sweep: ``python -m benchmarks sweep SPEC [options]`` (or ``torso bench``).

SPEC is a TOML file or a shipped name (``default``: 17 payloads x 100 draws x 2 planners,
``small``: 3 x 4 x 2, ``scenes``: the shipped scene families x payloads x planners,
``scenes-small``: a quick one, ``scenes-objectives``: optimizing planners with the length and the
duration objective against RRTConnect, ``execute``: planned lifts executed in MuJoCo); options
override its keys. With scenes (``--scenes``, ``--family``,
spec keys ``scenes`` / ``[[families]]``) every scene case is written to ``scenes/*.toml`` in the
output directory before the runs, and the summary reports success per scene and planner with 95 %
Wilson intervals and the share of motion phases whose straight edge was invalid. Output in ``--out`` (default
``out/sweep/<name>``): ``runs.jsonl`` (every finished run, fsynced as it finishes), ``runs.csv``
(the tidy table), ``ompl/*.log`` (OMPL benchmark logs, one per payload x margins x torque limit),
``sweep.db`` (the logs converted by OMPL's ``ompl_benchmark_statistics``), ``figures/*.png`` and
``summary.json``. With ``--execute`` (spec key ``execute = true``) every planned lift is also
executed in MuJoCo with a drawn actual payload (``torso_planner.sweep.execute``) and the figures
include ``success_planned_vs_executed.png``. Rerunning the same command resumes: finished runs are skipped. One sweep at a
time writes to a directory (a second one is refused at once); ``--dry-run`` creates nothing.
Bounds: ``--time-limit-s`` in (0, 3600], ``--run-timeout-s`` in (0, 86400], ``--jobs`` in 1..1024;
a sweep name is letters, digits, '.', '_' and '-'.

    python -m benchmarks sweep default                       # all local cores
    python -m benchmarks sweep small --jobs 2 --out /tmp/s   # a quick one
    python -m benchmarks sweep small --execute               # also execute every planned lift in MuJoCo
    python -m benchmarks sweep default --dask local          # a Dask LocalCluster
    python -m benchmarks sweep default --dask-scheduler tcp://10.0.0.5:8786
"""
from __future__ import annotations

import argparse
import json
import logging
import os
import sys
import time
from pathlib import Path

from torso_planner.errors import InvalidInputError, TorsoError
from torso_planner.files import write_text_atomic

from torso_planner.sweep.limits import MAX_JOBS, MAX_NAME_LEN, MAX_RUN_TIMEOUT_S, MAX_TIME_LIMIT_S
from torso_planner.sweep.engine import load_spec
from torso_planner.sweep.scene_keys import parse_family_option
from torso_planner.sweep.lock import hold, holder
from torso_planner.sweep.run import check_jobs
from torso_planner.sweep.store import SweepStore
from torso_planner.sweep.dask import run_dask
from torso_planner.sweep.local import run_local
from torso_planner.sweep.report_html import write_report
from torso_planner.sweep.outputs import SPEC_NAME, SUMMARY_NAME, WORKER_LOG, executed_by_payload, success_by_payload, write_outputs
from torso_planner.sweep.scenes import write_scene_files
from torso_planner.sweep.scene_report import format_report, scene_report

log = logging.getLogger(__name__)


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The sweep options (shared by ``python -m benchmarks sweep`` and ``torso bench``)."""
    p.add_argument("spec", help="sweep TOML file, or a shipped name: default, small, execute, scenes, scenes-small, "
                                     "scenes-objectives")
    p.add_argument("--out", default=None, help="output directory (default out/sweep/<name>); one sweep at a time "
                                               "writes to it")
    g = p.add_argument_group("overrides of the spec's keys")
    g.add_argument("--name", default=None, help=f"sweep name: letters, digits, '.', '_', '-' (at most {MAX_NAME_LEN})")
    g.add_argument("--payloads", dest="payloads_kg", default=None, help="payloads [kg]: 'start:stop:step' or 'a,b,c'")
    g.add_argument("--planners", default=None, help="comma-separated OMPL planners")
    g.add_argument("--margins", default=None, help="comma-separated margin settings: default, none")
    g.add_argument("--tau-limits", dest="tau_limits_nm", default=None, help="comma-separated torque limits [N m]")
    g.add_argument("--positions", default=None, choices=("random", "grid"), help="random draws or a grid")
    g.add_argument("--draws", type=int, default=None, help="random positions per payload")
    g.add_argument("--distances", dest="distances_m", default=None, help="grid: comma-separated distances [m]")
    g.add_argument("--azimuths", dest="azimuths_deg", default=None, help="grid: comma-separated azimuths [deg]")
    g.add_argument("--repetitions", type=int, default=None, help="OMPL seeds per position")
    g.add_argument("--seed", type=int, default=None, help="master seed")
    g.add_argument("--time-limit-s", type=float, default=None,
                   help=f"planner time limit per phase [s], in (0, {MAX_TIME_LIMIT_S:g}]")
    g.add_argument("--gridpoints", type=int, default=None, help="TOPP-RA gridpoints per phase")
    g.add_argument("--no-direct", dest="allow_direct", action="store_const", const=False, default=None,
                   help="always plan with OMPL (no straight-segment shortcut), to compare planners")
    g.add_argument("--robust", dest="robust", choices=("default", "none"), default=None,
                   help="default: robust retiming; none: time-optimal for the nominal model")
    g.add_argument("--payload-tolerance", dest="payload_tolerance", type=float, default=None,
                   help="robust: relative payload tolerance, in [0, 1] (0.1)")
    g.add_argument("--run-timeout-s", type=float, default=None,
                   help=f"per-run timeout [s], in (0, {MAX_RUN_TIMEOUT_S:g}] (then recorded run_timeout)")
    sc = p.add_argument_group("scenes (spec keys scenes, families, place: torso_planner.sweep.scenes)")
    sc.add_argument("--scenes", default=None, help="comma-separated shipped scene names or scene files: plan the task "
                                                  "in each (instead of drawn object positions)")
    sc.add_argument("--family", dest="families", action="append", default=None, metavar="'NAME [seeds=N] [PARAM=V,..]'",
                    help="a scene family x seeds x parameter grid, e.g. 'in-bin seeds=4 bin_size_m=0.45,0.55' "
                         "(PARAM=start:stop:step for a range, place=all|none|A,B); repeatable; replaces the spec's")
    sc.add_argument("--place", default=None, help="place targets of the scenes: all (default: each target of a "
                                                 "scene), none (lift only), or comma-separated target names")
    sc.add_argument("--objectives", default=None,
                    help="comma-separated OMPL objectives (length, duration): every optimizing planner of --planners "
                         "runs once per objective, the feasibility planners once without one (scene sweeps only)")
    m = p.add_argument_group("execution of the planned lifts in MuJoCo (spec key execute = true)")
    m.add_argument("--execute", dest="execute", action="store_const", const=True, default=None,
                   help="also execute every planned lift in MuJoCo with a drawn actual payload, the delay and the "
                        "noise below; records planned-ok and executed-ok (own run ids: a sweep without --execute "
                        "is not resumed by one with it)")
    m.add_argument("--execute-payload-error", dest="execute_payload_error", type=float, nargs=2, default=None,
                   metavar=("LO", "HI"), help="relative error of the actual payload, drawn uniformly from [LO, HI] "
                                              "(default -0.2 0.2: inside and outside a 0.1 tolerance)")
    m.add_argument("--execute-delay-ms", dest="execute_delay_ms", type=float, default=None,
                   help="measurement-to-torque delay [ms], in [0, 100] (2)")
    m.add_argument("--execute-noise-rad", dest="execute_noise_q_rad", type=float, default=None,
                   help="std of the q measurement noise [rad] (2e-5)")
    m.add_argument("--execute-noise-rad-s", dest="execute_noise_dq_rad_s", type=float, default=None,
                   help="std of the dq measurement noise [rad/s] (2e-3)")
    e = p.add_argument_group("execution")
    e.add_argument("--jobs", "-j", type=int, default=None,
                   help=f"worker processes, 1..{MAX_JOBS} (default: all cores; with --dask local: Dask workers)")
    x = e.add_mutually_exclusive_group()
    x.add_argument("--dask-scheduler", default=None, metavar="tcp://HOST:PORT", help="run on an existing Dask cluster")
    x.add_argument("--dask", default=None, choices=("local",), help="'local': start a Dask LocalCluster of --jobs workers")
    e.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")
    e.add_argument("--dry-run", action="store_true",
                   help="print the number of runs (total, already done) and exit; creates and changes nothing")
    o = p.add_argument_group("outputs")
    o.add_argument("--no-logs", action="store_true", help="skip the OMPL logs and the SQLite database")
    o.add_argument("--no-db", action="store_true", help="write the OMPL logs but do not convert them")
    o.add_argument("--no-plots", action="store_true", help="skip the figures (and report.html)")
    o.add_argument("--no-report", action="store_true",
                   help="skip report.html (success vs payload, the planners compared, a sample of runs re-solved "
                        "with their views)")
    o.add_argument("--json", action="store_true", help="print the summary as one JSON object")


FLAGS = {"name": "--name", "payloads_kg": "--payloads", "planners": "--planners", "margins": "--margins",
         "tau_limits_nm": "--tau-limits", "positions": "--positions", "draws": "--draws", "distances_m": "--distances",
         "azimuths_deg": "--azimuths", "repetitions": "--repetitions", "seed": "--seed",
         "time_limit_s": "--time-limit-s", "gridpoints": "--gridpoints", "allow_direct": "--no-direct",
         "run_timeout_s": "--run-timeout-s", "robust": "--robust", "payload_tolerance": "--payload-tolerance",
         "execute": "--execute", "execute_payload_error": "--execute-payload-error",
         "execute_delay_ms": "--execute-delay-ms", "execute_noise_q_rad": "--execute-noise-rad",
         "execute_noise_dq_rad_s": "--execute-noise-rad-s", "scenes": "--scenes", "families": "--family",
         "place": "--place", "objectives": "--objectives"}
"""The command-line flag of each spec key that the command line overrides (error messages name the flag when
the value came from it)."""
_ARGUMENT_KEY = {"planner": "planners"}
"""Error arguments that are not spec keys -> the key they come from."""


def _load(args):
    """The spec with the command line's overrides; an error in an override names its flag."""
    overrides = {k: getattr(args, k, None) for k in FLAGS}
    if overrides.get("robust") is not None:
        overrides["robust"] = overrides["robust"] == "default"
    if overrides.get("families") is not None:
        overrides["families"] = [parse_family_option(v) for v in overrides["families"]]
    try:
        return load_spec(args.spec, **overrides)
    except InvalidInputError as exc:
        key = _ARGUMENT_KEY.get(exc.argument, exc.argument)
        if key.startswith("families[") and overrides.get("families") is not None:
            # families[i].seeds -> --family: the i-th --family's seeds (the entry and key stay in the message)
            raise InvalidInputError("--family", f"{exc.argument.replace('families', 'entry', 1)}: {exc.detail}") \
                from None
        if overrides.get(key) is not None:
            raise InvalidInputError(FLAGS[key], exc.detail) from None
        raise


def run(args) -> int:
    check_jobs(args.jobs, "--jobs")        # before anything else: --jobs 0 is refused for every executor
    spec = _load(args)
    runs = spec.runs()
    out_dir = Path(args.out or Path("out/sweep") / spec.name)
    if args.dry_run:                       # reads only: creates, repairs and locks nothing
        store = SweepStore(out_dir, read_only=True)
        n_done = _report_foreign(store, runs)
        scenes = f", {len(spec.scene_cases())} scene cases" if spec.has_scenes else ""
        print(f"sweep {spec.name}: {len(runs)} runs{scenes}, {n_done} already in {store.path}, {len(runs) - n_done} "
              f"to run; spec hash {spec.spec_hash()}")
        h = holder(out_dir)
        if h is not None:
            print(f"note: {h.describe(out_dir)} at the moment", file=sys.stderr)
        return 0
    if spec.run_timeout_s < 2 * spec.time_limit_s:
        print(f"warning: run_timeout_s ({spec.run_timeout_s:g} s) is shorter than two planner time limits "
              f"(2 x time_limit_s = {2 * spec.time_limit_s:g} s; a lift plans two phases): runs that need the "
              "planner's full time will be recorded run_timeout", file=sys.stderr)
    with hold(out_dir, spec.name):         # a second sweep (or torso lift) into the same directory is refused at once
        return _run_locked(args, spec, runs, out_dir)


def _report_foreign(store, runs) -> int:
    """Warn about records of another spec in the store; return the number of this sweep's runs on disk."""
    ids = {r.run_id for r in runs}
    n_foreign = len(store.done_ids() - ids)
    if n_foreign:
        print(f"warning: {n_foreign} record(s) in {store.path} belong to another spec or code version (their task "
              f"parameters differ); they stay in the file but are left out of this sweep's table, logs and figures",
              file=sys.stderr)
    return len(ids & store.done_ids())


def _run_locked(args, spec, runs, out_dir: Path) -> int:
    store = SweepStore(out_dir)
    _report_foreign(store, runs)
    write_text_atomic(out_dir / SPEC_NAME, json.dumps(spec.to_dict(), indent=1))
    scene_files = write_scene_files(runs, out_dir)     # before any run: every record's scene file exists
    t0 = time.monotonic()
    interrupted, summary, dask = False, None, args.dask_scheduler or args.dask
    try:
        if dask:
            summary = run_dask(runs, store, scheduler=dask, jobs=args.jobs,
                               timeout_s=spec.run_timeout_s, progress=not args.no_progress)
        else:
            summary = run_local(runs, store, jobs=args.jobs, timeout_s=spec.run_timeout_s,
                                progress=not args.no_progress, worker_log=out_dir / WORKER_LOG)
    except KeyboardInterrupt:
        interrupted = True
        print(f"\ninterrupted: {len(store)} runs are on disk in {store.path}; run the same command to resume",
              file=sys.stderr)
    finally:
        store.close()
    t_run = time.monotonic() - t0
    tw = time.monotonic()
    files = write_outputs(spec, runs, store, out_dir, logs=not args.no_logs, db=not (args.no_logs or args.no_db),
                          plots=not args.no_plots)
    records = store.records(runs)
    if not args.no_plots and not args.no_report and records:
        files["report"] = str(write_report(spec.name, runs, records, out_dir))
    result = {
        "sweep": spec.name, "spec_hash": spec.spec_hash(), "out": str(out_dir), "n_runs": len(runs),
        "n_on_disk": len(records), "n_ok": sum(bool(r["success"]) for r in records),
        "session": summary.as_dict() if summary else None, "interrupted": interrupted,
        "session_wall_s": round(t_run, 3), "outputs_s": round(time.monotonic() - tw, 3),
        "executor": f"dask {dask}" if dask else f"local x{args.jobs or os.cpu_count()}",
        "success_by_payload": success_by_payload(records), "files": files,
    }
    if spec.has_scenes:
        files["scenes"] = str(out_dir / "scenes")
        result["n_scene_files"] = len(scene_files)
        result["scenes"] = scene_report(records)
    if spec.execute:
        result["executed_by_payload"] = executed_by_payload(records)
    write_text_atomic(out_dir / SUMMARY_NAME, json.dumps(result, indent=1))
    if args.json:
        print(json.dumps(result))
    else:
        s = summary
        print(f"sweep {spec.name}: {len(records)}/{len(runs)} runs on disk, {result['n_ok']} ok; "
              + (f"this session ran {s.n_executed} ({s.n_skipped} resumed) in {s.wall_s:.1f} s = "
                 f"{s.runs_per_s:.1f} runs/s on {result['executor']}" if s else "interrupted"))
        print("success by payload [kg]: " + ", ".join(f"{k}: {a}/{b}" for k, (a, b) in result["success_by_payload"].items()))
        if spec.execute:
            print("executed within tolerance / planned, by payload [kg] (actual payload inside | outside the "
                  "tolerance): "
                  + ", ".join(f"{k}: {v['inside'][0]}/{v['inside'][1]} | {v['outside'][0]}/{v['outside'][1]}"
                              for k, v in result["executed_by_payload"].items()))
        if spec.has_scenes:
            print(format_report(result["scenes"]))
        for k, v in files.items():
            print(f"wrote {k}: {v}")
    return 130 if interrupted else 0


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m benchmarks sweep", description=__doc__.splitlines()[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter, epilog=__doc__.split("\n\n", 1)[1])
    add_arguments(p)
    p.add_argument("-v", "--verbose", action="count", default=0, help="log more (-v info, -vv debug)")
    args = p.parse_args(argv)
    logging.basicConfig(level=logging.WARNING - 10 * min(args.verbose, 2), format="%(levelname)s %(name)s: %(message)s")
    logging.getLogger("toppra").setLevel(logging.ERROR)
    try:
        return run(args)
    except TorsoError as exc:
        print(f"sweep: error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:             # cannot write an output file or directory: bad input, not a crash
        print(f"sweep: error: {exc.strerror or exc}: {exc.filename or ''}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
