"""Plan time per motion phase in the scene families (targets: median <= 10 ms, p95 <= 50 ms per phase
for the feasibility planners in the in-bin and under-table families).

``python -m benchmarks.bench_scene_plan [--families in-bin,under-table] [--planners RRTConnect,KPIECE1,BKPIECE1]
[--payloads 0,5,10] [--ompl-seeds 2] [--spec torso_planner/sweep/sweeps/scenes.toml] [--out DIR] [--json]``

Writes ``scene_plan.json`` and ``scene_plan.md`` to DIR (default ``out/bench``). The scene cases are
those of the scenes sweep (``--spec``: its ``[[families]]`` entries of the chosen families, every
parameter value x seed, lifts), planned in ONE process as the sweep plans them
(``torso_planner.tasks.scene_task.plan_scene_task`` with the arguments ``torso_planner.tasks.scene_lift.solve_scene_lift``
gives it: the lift load case's upper payload, ``allow_direct = False``, the spec's time limit), for
every payload, planner and OMPL seed (``--ompl-seeds N``: seeds 0..N-1).

What is timed per planned motion phase (the sweep's ``phase_plan_s``, ``ScenePhase.time_s``): the
whole ``plan_in_scene`` (OMPL setup and solve with the certified validators, simplification, B-spline
smoothing, the edge re-checks, the sampled clearance of the report) plus the phase's joint path and the
certificate of its cubic spline. Wall (``time.perf_counter``) and CPU (``time.process_time``) times are
taken by wrapping the three functions ``plan_scene_task`` calls for a planned phase (``plan_in_scene``,
``scene_joint_path``, ``certify_phase_spline``; restored afterwards); the vertical edges (lift-off,
set-down) are not motion phases and are not counted, as in the sweep.

Not included: Python start-up, imports, the kernels' first compilation and first use (one warm-up
task per planner and family), and the cyclic garbage collector's full passes over the ~2e5 objects the
imported libraries (numpy, scipy, numba, OMPL, Pinocchio) leave alive: after the warm-up they are moved
out of its reach (``gc.freeze()``). Without that, a full pass (measured: up to 67 ms, 4 in a run of 864
phases) lands inside some phase; a long-lived sweep worker that does not freeze its start-up objects
pays the same pauses. ``gc_full_collections`` counts the full passes that still ran.

JSON figures: ``families.<family>.<planner>.{wall_ms, cpu_ms}`` (``benchmarks.stats.summary``:
n, median, p95, min, max per phase), ``...breakdown_ms.<step>`` (setup, solve, simplify, smooth,
recheck, spline: joint path + spline certificate, other) with median, p95 and share (the step's
total over the phases' total), ``...motion_checks`` and ``...edge_evaluations`` (summaries),
``...phase_failures`` / ``...task_failures``; ``families.<family>.max_over_planners.{wall_ms,cpu_ms}.
{median,p95}`` (the worst planner's figure: what the targets judge) and ``slowest``: the slowest
phases with their case. Targets: those registered for ``scene_plan`` in ``benchmarks.targets``.
"""
from __future__ import annotations

import argparse
import contextlib
import gc
import json
import sys
import time
import tomllib
from pathlib import Path

import numpy as np

from benchmarks.report_files import publish
from torso_planner.sweep.spec_file import SPEC_DIR
from benchmarks.stats import summary
from benchmarks.targets import targets_of, verdict_lines, verdicts

DEFAULT_FAMILIES = ("in-bin", "under-table")
DEFAULT_PLANNERS = ("RRTConnect", "KPIECE1", "BKPIECE1")
DEFAULT_PAYLOADS_KG = (0.0, 5.0, 10.0)
DEFAULT_SPEC = Path(SPEC_DIR) / "scenes.toml"
STEPS = ("setup", "solve", "simplify", "smooth", "recheck", "spline", "other")
"""The breakdown of a phase's time: ``plan_in_scene``'s own timings, the joint path and spline
certificate (``spline``) and the rest of the phase (``other``: the sampled clearance, the
conversions, the result)."""
N_SLOWEST = 8


def _args(argv):
    p = argparse.ArgumentParser(prog="python -m benchmarks.bench_scene_plan", description=__doc__.split("\n\n")[0])
    p.add_argument("--families", default=",".join(DEFAULT_FAMILIES), help="families of the spec (in-bin,under-table)")
    p.add_argument("--planners", default=",".join(DEFAULT_PLANNERS), help="planners (RRTConnect,KPIECE1,BKPIECE1)")
    p.add_argument("--payloads", default=",".join(f"{v:g}" for v in DEFAULT_PAYLOADS_KG), help="payloads [kg] (0,5,10)")
    p.add_argument("--ompl-seeds", type=int, default=2, help="OMPL seeds 0..N-1 per task (2)")
    p.add_argument("--spec", default=str(DEFAULT_SPEC), help="sweep spec with the [[families]] (scenes.toml)")
    p.add_argument("--json", action="store_true", help="print the figures as one JSON object")
    p.add_argument("--out", default="out/bench", help="directory of scene_plan.json and scene_plan.md (out/bench)")
    return p.parse_args(argv)


def scene_cases(spec_path, families) -> tuple[list, float]:
    """(the spec's scene cases of ``families`` as lifts, its time limit [s])."""
    from torso_planner.sweep.scene_keys import parse_families
    from torso_planner.sweep.scenes import scene_cases as cases_of
    spec = tomllib.loads(Path(spec_path).read_text())
    sweep = spec.get("sweep", {})
    fams = [f for f in parse_families(spec.get("families", sweep.get("families", []))) if f.name in families]
    missing = sorted(set(families) - {f.name for f in fams})
    if missing:
        raise SystemExit(f"bench_scene_plan: families {', '.join(missing)} are not in {spec_path}")
    return cases_of((), fams, "none"), float(sweep.get("time_limit_s", 1.0))


class PhaseClock(contextlib.AbstractContextManager):
    """Wall and CPU time of each planned motion phase of ``plan_scene_task`` (see the module docstring).

    Inside the context, ``torso_planner.tasks.scene_task``'s ``plan_in_scene``, ``scene_joint_path``,
    ``certify_phase_spline`` and ``vertical_support_edge`` are wrapped: a call of ``plan_in_scene``
    opens a motion phase, one of ``vertical_support_edge`` a vertical edge (not counted); the joint
    path and spline calls are charged to the phase open. ``phases`` lists one dict per motion phase
    (wall_s, cpu_s, spline_wall_s, spline_cpu_s, result) in order.
    """

    NAMES = ("plan_in_scene", "scene_joint_path", "certify_phase_spline", "vertical_support_edge")

    def __init__(self):
        self.phases: list[dict] = []
        self._open: dict | None = None
        self._saved: dict = {}

    def _wrap(self, name, fn):
        def timed_call(*a, **k):
            c0, w0 = time.process_time(), time.perf_counter()
            out = fn(*a, **k)
            w, c = time.perf_counter() - w0, time.process_time() - c0
            if name == "plan_in_scene":
                self._open = {"wall_s": w, "cpu_s": c, "spline_wall_s": 0.0, "spline_cpu_s": 0.0, "result": out}
                self.phases.append(self._open)
            elif name == "vertical_support_edge":
                self._open = None
            elif self._open is not None:
                for key, v in (("wall_s", w), ("cpu_s", c), ("spline_wall_s", w), ("spline_cpu_s", c)):
                    self._open[key] += v
            return out
        return timed_call

    def __enter__(self):
        import torso_planner.tasks.scene_task as st
        for n in self.NAMES:
            self._saved[n] = getattr(st, n)
            setattr(st, n, self._wrap(n, self._saved[n]))
        return self

    def __exit__(self, *exc):
        import torso_planner.tasks.scene_task as st
        for n, fn in self._saved.items():
            setattr(st, n, fn)
        self._saved.clear()
        return False

    def take(self) -> list[dict]:
        out, self.phases, self._open = self.phases, [], None
        return out


def plan_task(case, payload_kg: float, planner: str, seed: int, time_limit_s: float):
    """``plan_scene_task`` of one scene case as ``solve_scene_lift`` calls it (lift payload interval's top)."""
    from torso_planner.tasks.lift import LiftTask, task_models
    from torso_planner.tasks.scene_task import plan_scene_task
    task = LiftTask(scene=case.table, payload_kg=payload_kg, planner=planner, seed=seed, time_limit_s=time_limit_s,
                    allow_direct=False)
    torso, margins, _, (_, rob_l), _ = task_models(task)
    return plan_scene_task(task.scene_obj(), rob_l.payload_hi_kg, place=None, torso=torso, margins=margins,
                           reach=task.reach_model, planner=planner, seed=seed, time_limit_s=time_limit_s,
                           allow_direct=False, stand_q_deg=task.stand_pose_deg)


def _phase_record(case, payload, planner, seed, name, clock_phase, scene_phase) -> dict:
    r = clock_phase["result"]
    t = r.timings
    ms = {f"{k}_ms": t.get(f"{k}_s", 0.0) * 1e3 for k in STEPS[:5]}
    ms["spline_ms"] = clock_phase["spline_wall_s"] * 1e3
    wall = clock_phase["wall_s"] * 1e3
    ms["other_ms"] = max(0.0, wall - sum(ms.values()))
    return {"family": case.label, "params": case.params, "scene_seed": case.seed, "payload_kg": payload,
            "planner": planner, "ompl_seed": seed, "phase": name, "status": scene_phase.status.name,
            "wall_ms": wall, "cpu_ms": clock_phase["cpu_s"] * 1e3, **ms,
            "motion_checks": r.n_motion_checks, "validity_checks": r.n_validity_checks,
            "edge_evaluations": r.n_edge_evaluations, "post": r.post,
            "states": None if r.path is None else int(r.path.shape[0])}


def _group(rows: list[dict], n_tasks: int, task_fails: int) -> dict:
    wall = [r["wall_ms"] for r in rows]
    out = {"wall_ms": summary(wall), "cpu_ms": summary([r["cpu_ms"] for r in rows]), "breakdown_ms": {},
           "motion_checks": summary([r["motion_checks"] for r in rows]),
           "edge_evaluations": summary([r["edge_evaluations"] for r in rows]),
           "phase_failures": sum(r["status"] != "OK" for r in rows), "tasks": n_tasks, "task_failures": task_fails}
    total = float(np.sum(wall)) or 1.0
    for step in STEPS:
        v = [r[f"{step}_ms"] for r in rows]
        s = summary(v)
        out["breakdown_ms"][step] = {"median": s["median"], "p95": s["p95"], "share": float(np.sum(v)) / total}
    return out


def run(families=DEFAULT_FAMILIES, planners=DEFAULT_PLANNERS, payloads=DEFAULT_PAYLOADS_KG, ompl_seeds: int = 2,
        spec=DEFAULT_SPEC) -> dict:
    from ompl import util as ou
    ou.setLogLevel(ou.LOG_ERROR)
    cases, time_limit_s = scene_cases(spec, tuple(families))
    for planner in planners:                      # warm-up: compiled kernels, caches, OMPL's first planner
        for fam in families:
            plan_task(next(c for c in cases if c.label == fam), float(payloads[0]), planner, 0, time_limit_s)
    rows: list[dict] = []
    tasks: dict = {}
    gc.collect()
    gc.freeze()                                   # the ~2e5 objects of the imported libraries: see the docstring
    gen2 = gc.get_stats()[2]["collections"]
    c0, w0 = time.process_time(), time.perf_counter()
    with PhaseClock() as clock:
        for planner in planners:
            for case in cases:
                for payload in payloads:
                    for seed in range(max(1, int(ompl_seeds))):
                        res = plan_task(case, float(payload), planner, seed, time_limit_s)
                        motion = [p for p in res.phases if p.plan is not None]
                        timed_ = clock.take()
                        if len(timed_) != len(motion):
                            raise SystemExit(f"bench_scene_plan: timed {len(timed_)} phases, the task has "
                                             f"{len(motion)} (torso_planner.tasks.scene_task changed its calls?)")
                        key = (case.label, planner)
                        n, fails = tasks.get(key, (0, 0))
                        tasks[key] = (n + 1, fails + (not res.ok))
                        rows += [_phase_record(case, float(payload), planner, seed, p.name, tp, p)
                                 for tp, p in zip(timed_, motion)]
    wall_s, cpu_s = time.perf_counter() - w0, time.process_time() - c0
    gen2 = gc.get_stats()[2]["collections"] - gen2
    gc.unfreeze()
    out: dict = {"families": {}, "planners": list(planners), "payloads_kg": [float(p) for p in payloads],
                 "ompl_seeds": int(ompl_seeds), "spec": str(spec), "time_limit_s": time_limit_s,
                 "n_cases": len(cases), "n_phases": len(rows), "wall_s": wall_s, "cpu_s": cpu_s,
                 "gc_full_collections": gen2}
    for fam in families:
        fam_rows = [r for r in rows if r["family"] == fam]
        d = {p: _group([r for r in fam_rows if r["planner"] == p], *tasks.get((fam, p), (0, 0))) for p in planners}
        d["max_over_planners"] = {clk: {s: max(d[p][clk][s] for p in planners) for s in ("median", "p95")}
                                  for clk in ("wall_ms", "cpu_ms")}
        d["slowest"] = [{k: r[k] for k in ("planner", "params", "scene_seed", "payload_kg", "ompl_seed", "phase",
                                           "wall_ms", "cpu_ms", *(f"{s}_ms" for s in STEPS), "motion_checks",
                                           "edge_evaluations", "post", "states")}
                        for r in sorted(fam_rows, key=lambda r: -r["wall_ms"])[:N_SLOWEST]]
        out["families"][fam] = d
    if targets_of("scene_plan"):
        out["targets"] = verdicts("scene_plan", out)
    return out


def markdown(r: dict) -> str:
    lines = ["# Plan time per motion phase in the scene families", "",
             f"{r['n_cases']} scene cases (lifts), payloads {', '.join(f'{p:g}' for p in r['payloads_kg'])} kg, "
             f"{r['ompl_seeds']} OMPL seed(s), allow_direct = False, time limit {r['time_limit_s']:g} s: "
             f"{r['n_phases']} motion phases in {r['wall_s']:.1f} s wall, {r['cpu_s']:.1f} s CPU (one process).", "",
             "Per phase [ms]: plan_in_scene (OMPL setup + solve, simplify, smooth, re-checks) + joint path and spline "
             "certificate. Breakdown columns: p95 of each step (share of the total time).", "",
             "| family | planner | phases (fail) | wall median | wall p95 | CPU median | CPU p95 | solve | simplify "
             "| smooth | recheck | spline | motion checks p95 |",
             "| --- | --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |"]
    for fam, d in r["families"].items():
        for p in r["planners"]:
            g = d[p]
            b = g["breakdown_ms"]
            steps = " | ".join(f"{b[s]['p95']:.1f} ({b[s]['share'] * 100:.0f} %)"
                               for s in ("solve", "simplify", "smooth", "recheck", "spline"))
            lines.append(f"| {fam} | {p} | {g['wall_ms']['n']} ({g['phase_failures']}) | {g['wall_ms']['median']:.1f} "
                         f"| {g['wall_ms']['p95']:.1f} | {g['cpu_ms']['median']:.1f} | {g['cpu_ms']['p95']:.1f} | "
                         f"{steps} | {g['motion_checks']['p95']:.0f} |")
    lines.append("")
    for fam, d in r["families"].items():
        lines.append(f"Slowest phases, {fam}: " + "; ".join(
            f"{s['planner']} {s['phase']} {s['params']} seed {s['scene_seed']} {s['payload_kg']:g} kg: "
            f"{s['wall_ms']:.1f} ms ({s['motion_checks']} motion checks)" for s in d["slowest"][:3]))
    lines.append("")
    lines += verdict_lines("scene_plan", r)
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    a = _args(list(sys.argv[1:] if argv is None else argv))
    r = run([s for s in a.families.split(",") if s], [s for s in a.planners.split(",") if s],
            [float(v) for v in a.payloads.split(",") if v], a.ompl_seeds, a.spec)
    publish(a.out, "scene_plan", r, markdown(r))      # prints the markdown
    if a.json:
        print(json.dumps(r))
    return 0


if __name__ == "__main__":
    sys.exit(main())
