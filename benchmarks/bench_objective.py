"""What the duration objective buys: retimed phase durations per planner and objective in the scene families.

``python -m benchmarks.bench_objective [--retime lift|topp] [--seeds 10] [--time-limit-s 0.5] [--vertex-cost-s C]
[--families in-bin,...] [--out out/bench]``

``--retime lift`` (default): every task is the lift task itself, ``torso_planner.tasks.lift.solve_lift`` of
``LiftTask(scene=..., place=..., planner=..., objective=...)`` at 10 kg (payload tolerance +-10 %,
robust, torque-rate limited, split at corners: ``torso_planner.tasks.corner_split``; docs/scenes.md §7), and a
phase's retimed duration is the lift's own; the families in-bin, under-table, place-shelf and
place-table (object noise +-0.02 m). ``--retime topp`` is the earlier measurement described next.

``--retime topp``: for every family (in-bin, under-table, place-shelf; seeded scenes, object noise
+-0.02 m, 10 kg nominal payload planned at the payload interval's upper end as the scene lift does),
every configuration plans the task's phases (``torso_planner.tasks.scene_task.plan_scene_task``):

* feasibility planners RRTConnect, KPIECE1, BKPIECE1 (first solution; BiTRRT is not in the ompl 2.0.1
  wheel), no objective;
* optimizing planners (RRTstar, InformedRRTstar, BITstar by default) with the ``duration`` objective
  and with ``length`` (``torso_planner.plan.objectives``), each using the whole ``--time-limit-s`` per phase.

and every planned phase's joint path (``torso_planner.plan.scene_joint_path``) is retimed with ``torso_planner.retime.retime``
(TOPP-RA, time-optimal, rest to rest) under the lift's limits: the robot's torque and speed limits,
the robust torque shift (controller headroom + |J_i| f_ext, ``torso_planner.retime.robust``) and, for the held
phases, the payload interval's two end models (9 and 11 kg). The lift's torque-rate averaging and
corner splitting are not applied (the time-optimal law is what the objective estimates).

``--vertex-cost-s`` sets ``torso_planner.plan.objectives.DEFAULT_VERTEX_COST_S`` for the run (the duration
objective's constant per edge; default: the one the lift task uses for that retiming, 0.05 s with
``--retime lift``, ``TIME_OPTIMAL_VERTEX_COST_S`` = 0 with ``--retime topp``), to measure the
estimate with another value.

Reported per family and configuration: task success (Wilson 95 % interval), plan time per OMPL
phase (median / p95), and the retimed duration of the phases OMPL planned (the straight edge was
invalid; the direct phases are the same for every configuration) summed per task, as a mean with a
bootstrap 95 % interval. Headline per family: the paired relative change of that duration with the
duration objective against path length (same planner) and against the best feasibility planner,
with a paired bootstrap 95 % interval; and whether two configurations differ beyond their 95 %
intervals. Also: the objective's per-call cost (compiled kernel, numpy reference, OMPL callback with
a trivial Python objective as the baseline, same run) and how well the estimate ranks the retimed
durations (Spearman correlation over all OMPL phases, against path length's).

The objective is passed to ``plan_scene_task(objective=...)`` (``--retime topp``) or to
``LiftTask(objective=...)`` (``--retime lift``). Timings on a shared machine are noisy; the durations
are not.
"""
from __future__ import annotations

import argparse
import math
import time

import numpy as np

from benchmarks.report_files import publish
from torso_planner.sweep.stats import wilson_interval

FAMILIES = (("in-bin", None), ("under-table", None), ("place-shelf", "on-shelf"))
"""The families of ``--retime topp`` (the place target, or None for a lift)."""
LIFT_FAMILIES = FAMILIES + (("place-table", "on-table"),)
"""The families of ``--retime lift``."""
RETIME_MODES = ("lift", "topp")
LIFT_NOISE_M = 0.02
"""Object noise of both modes [m] (the scene sweeps'; the shelf family refuses +-0.03 m at its default
distance: the object could come within 20 mm of the base, ``torso_planner.world.families``)."""
FEASIBILITY = ("RRTConnect", "KPIECE1", "BKPIECE1")
OPTIMIZING = ("RRTstar", "InformedRRTstar", "BITstar")
OBJECTIVES = ("duration", "length")
PAYLOAD_KG = 10.0
TOLERANCE_KG = 1.0
"""The lift task's default payload tolerance (10 %) at 10 kg."""
BOOTSTRAP = 2000
FEASIBILITY_LIMIT_S = 1.0
"""Time limit per phase of the feasibility planners [s] (they stop at their first solution)."""


def _wilson(k: int, n: int) -> tuple[float, float]:
    """95 % Wilson interval of k successes in n (``sweep_plots.wilson_interval``); NaNs for no tasks."""
    return wilson_interval(k, n) if n else (math.nan, math.nan)


def _boot_mean(x, rng) -> tuple[float, float, float]:
    """(mean, lo, hi) with a percentile bootstrap 95 % interval (NaN when empty)."""
    x = np.asarray([v for v in x if v is not None and math.isfinite(v)], float)
    if x.size == 0:
        return (math.nan, math.nan, math.nan)
    if x.size == 1:
        return (float(x[0]),) * 3
    means = x[rng.integers(0, x.size, (BOOTSTRAP, x.size))].mean(axis=1)
    return (float(x.mean()), float(np.percentile(means, 2.5)), float(np.percentile(means, 97.5)))


def _spearman(a, b) -> float:
    a, b = np.asarray(a, float), np.asarray(b, float)
    if a.size < 3:
        return math.nan
    ra, rb = np.argsort(np.argsort(a)), np.argsort(np.argsort(b))
    return float(np.corrcoef(ra, rb)[0, 1])


def configs(feasibility=FEASIBILITY, optimizing=OPTIMIZING, objectives=OBJECTIVES) -> list[tuple[str, str | None]]:
    return [(p, None) for p in feasibility] + [(p, o) for p in optimizing for o in objectives]


def label(planner: str, objective: str | None) -> str:
    return planner if objective is None else f"{planner}/{objective}"


class _Retimer:
    """Retimes a scene phase's joint path under the lift's limits (see the module docstring)."""

    def __init__(self):
        from torso_planner.model.margins import Margins
        from torso_planner.model.torso import Torso
        from torso_planner.workspace import cache as models
        from torso_planner.retime.robust import Robustness
        self.torso = Torso.justin()
        m = Margins()
        self.rob_a = Robustness.of(0.0, 0.0, m)
        self.rob_l = Robustness.of(PAYLOAD_KG, TOLERANCE_KG, m)
        self.dyn_a = models.dynamics(self.torso, 0.0)
        self.dyn_l = tuple(models.dynamics(self.torso, v) for v in self.rob_l.payload_ends_kg)

    def __call__(self, phase) -> float:
        from torso_planner.retime import retime
        held = phase.held
        rob = self.rob_l if held else self.rob_a
        jp = phase.joint_path
        r = retime(jp.q, self.dyn_l if held else self.dyn_a, self.torso.tau_limits_nm, self.torso.speed_limits_rad_s,
                   s=jp.s, gridpoints=200, tau_shift_nm=rob.shift_fn(self.torso))
        return r.duration_s if r.ok else math.nan


def run_tasks(seeds: int, noise_m: float, time_limit_s: float, cfgs, families=FAMILIES) -> dict:
    """Plan and retime every (family, seed, configuration); per-task records."""
    from torso_planner.model.load import Load
    from torso_planner.model.margins import Margins
    from torso_planner.workspace.workspace import Workspace
    from torso_planner.plan.objectives import DurationModel, path_cost
    from torso_planner.plan.scene_joint_path import corner_turns_rad
    from torso_planner.tasks.scene_task import plan_scene_task
    from torso_planner.world.families import generate
    retimer = _Retimer()
    torso = retimer.torso
    models_ = {held: DurationModel.from_workspace(Workspace(torso, Load.carried(torso, retimer.rob_l.payload_hi_kg
                                                                               if held else 0.0),
                                                            torso.tau_limits_nm, Margins()))
               for held in (False, True)}
    plan_hi = retimer.rob_l.payload_hi_kg
    plan_scene_task(generate("in-bin", 0), plan_hi, planner="RRTstar", time_limit_s=0.05,
                    objective="duration")                                                   # warm-up (kernels)
    out = {}
    for fam, place in families:
        scenes = [generate(fam, k, object_noise_m=noise_m) for k in range(seeds)]
        recs = {}
        for planner, objective in cfgs:
            rows = []
            for sc in scenes:
                t0 = time.perf_counter()
                r = plan_scene_task(sc, plan_hi, place=place, planner=planner, seed=sc.family["seed"],
                                    objective=objective,
                                    time_limit_s=time_limit_s if objective else FEASIBILITY_LIMIT_S)
                task_s = time.perf_counter() - t0
                phases = []
                for p in r.phases:
                    if p.plan is None or p.path is None or p.joint_path is None:
                        continue
                    dur = retimer(p) if p.status.value == "ok" else math.nan
                    turns = np.degrees(corner_turns_rad(torso, p.path))
                    phases.append({"name": p.name, "direct": bool(p.plan.direct), "time_s": p.time_s,
                                   "retimed_s": dur, "estimate_s": path_cost(models_[p.held], p.path),
                                   "length": float(np.linalg.norm(np.diff(p.path, axis=0), axis=1).sum()),
                                   "vertices": int(len(p.path)), "turns_over_2deg": int((turns > 2.0).sum()),
                                   "post": p.plan.post})
                omp = [ph for ph in phases if not ph["direct"]]
                ok = r.ok and all(math.isfinite(ph["retimed_s"]) for ph in phases)
                rows.append({"seed": sc.family["seed"], "ok": bool(ok), "status": r.status.value,
                             "task_s": task_s, "phases": phases,
                             "planned_retimed_s": sum(ph["retimed_s"] for ph in omp) if ok else math.nan,
                             "retimed_s": sum(ph["retimed_s"] for ph in phases) if ok else math.nan})
            recs[label(planner, objective)] = rows
        out[fam] = {"place": place, "configs": recs}
    return out


def _lift_phases(result, models_) -> list[dict]:
    """The motion phases of a ``solve_lift`` result in the bench's phase records (``run_tasks``' keys):
    ``direct`` (the straight edge was taken, no OMPL), plan time, the lift's retimed duration of the
    phase (NaN when the task failed before it), the estimate and the length of the planned path, and
    its vertex count, number of vertices turning by more than 2 deg and post-processing (``post``:
    "raw", "simplified" or "smoothed", ``ScenePlanResult.post``)."""
    from torso_planner.model.torso import Torso
    from torso_planner.plan.objectives import path_cost
    from torso_planner.plan.scene_joint_path import corner_turns_rad
    torso = Torso.justin()
    by_name = {p.name: p for p in result.phases}
    out = []
    plan = result.scene_plan
    for p in (plan.phases if plan is not None else ()):
        if p.plan is None or p.path is None:
            continue
        ph = by_name.get(p.name)
        ok = ph is not None and ph.status.value == "ok"
        turns = np.degrees(corner_turns_rad(torso, p.path))
        out.append({"name": p.name, "direct": bool(p.plan.direct), "time_s": p.time_s,
                    "retimed_s": float(ph.duration_s) if ok else math.nan,
                    "estimate_s": path_cost(models_[p.held], p.path),
                    "length": float(np.linalg.norm(np.diff(p.path, axis=0), axis=1).sum()),
                    "vertices": int(len(p.path)), "turns_over_2deg": int((turns > 2.0).sum()),
                    "post": p.plan.post})
    return out


def run_lift_tasks(seeds: int, noise_m: float, time_limit_s: float, cfgs, families=LIFT_FAMILIES) -> dict:
    """Every (family, seed, configuration) as the lift task (``solve_lift``); per-task records with the
    keys of ``run_tasks`` (``retimed_s``: the phases planned in (q1, x, z), direct or OMPL, as in
    ``run_tasks``; ``task_duration_s``: the whole task, with the vertical lift-off / set-down edges and
    the grasp / release dwells)."""
    from torso_planner.model.load import Load
    from torso_planner.model.margins import Margins
    from torso_planner.model.torso import Torso
    from torso_planner.workspace.workspace import Workspace
    from torso_planner.tasks.lift import LiftTask, solve_lift
    from torso_planner.plan.objectives import DurationModel
    from torso_planner.world.families import generate
    torso = Torso.justin()
    hi = PAYLOAD_KG + TOLERANCE_KG
    models_ = {held: DurationModel.from_workspace(Workspace(torso, Load.carried(torso, hi if held else 0.0),
                                                            torso.tau_limits_nm, Margins()))
               for held in (False, True)}
    solve_lift(LiftTask(scene=generate("in-bin", 0).as_dict(), planner="RRTstar", objective="duration",
                        time_limit_s=0.05, payload_kg=PAYLOAD_KG))                       # warm-up (kernels)
    out = {}
    for fam, place in families:
        scenes = [generate(fam, k, object_noise_m=noise_m).as_dict() for k in range(seeds)]
        recs = {}
        for planner, objective in cfgs:
            rows = []
            for k, sc in enumerate(scenes):
                task = LiftTask(scene=sc, place=place, planner=planner, objective=objective, seed=k,
                                payload_kg=PAYLOAD_KG, time_limit_s=time_limit_s if objective else FEASIBILITY_LIMIT_S)
                t0 = time.perf_counter()
                r = solve_lift(task)
                task_s = time.perf_counter() - t0
                phases = _lift_phases(r, models_)
                ok = r.status.value == "ok"
                omp = [ph for ph in phases if not ph["direct"]]
                rows.append({"seed": k, "ok": ok, "status": r.status.value, "task_s": task_s, "phases": phases,
                             "planned_retimed_s": sum(ph["retimed_s"] for ph in omp) if ok else math.nan,
                             "retimed_s": sum(ph["retimed_s"] for ph in phases) if ok else math.nan,
                             "task_duration_s": float(r.duration_s) if ok else math.nan})
            recs[label(planner, objective)] = rows
        out[fam] = {"place": place, "configs": recs}
    return out


def summarise(tasks: dict, cfgs, seed: int = 0) -> dict:
    rng = np.random.default_rng(seed)
    fams = {}
    est, ret, lng = [], [], []
    for fam, f in tasks.items():
        rows = {}
        for planner, objective in cfgs:
            name = label(planner, objective)
            recs = f["configs"][name]
            k = sum(r["ok"] for r in recs)
            omp = [ph for r in recs for ph in r["phases"] if not ph["direct"]]
            for ph in omp:
                if math.isfinite(ph["retimed_s"]):
                    est.append(ph["estimate_s"])
                    ret.append(ph["retimed_s"])
                    lng.append(ph["length"])
            from benchmarks.stats import summary_ms
            rows[name] = {"success": k, "tasks": len(recs), "success_ci95": _wilson(k, len(recs)),
                          "phase_ms": summary_ms([ph["time_s"] for ph in omp]), "ompl_phases": len(omp),
                          "failures": _count([r["status"] if r["status"] != "ok" else "retime" for r in recs
                                              if not r["ok"]]),
                          "planned_retimed_s": _boot_mean([r["planned_retimed_s"] for r in recs], rng),
                          "retimed_s": _boot_mean([r["retimed_s"] for r in recs], rng),
                          "vertices": _mean_or_nan([ph.get("vertices", math.nan) for ph in omp]),
                          "turns_over_2deg": _mean_or_nan([ph.get("turns_over_2deg", math.nan) for ph in omp]),
                          "smoothed": sum(ph.get("post") == "smoothed" for ph in omp)}
        fams[fam] = {"configs": rows, "headline": _headline(f["configs"], cfgs, rows, rng),
                     "within_task_spearman": _within_task(f["configs"])}
    return {"families": fams, "estimate_spearman": _spearman(est, ret), "length_spearman": _spearman(lng, ret),
            "ranked_phases": len(ret)}


def _mean_or_nan(v) -> float:
    v = [x for x in v if isinstance(x, (int, float)) and math.isfinite(x)]
    return float(np.mean(v)) if v else math.nan


def _within_task(recs: dict) -> dict:
    """Spearman correlation of the estimate and the retimed duration of the OMPL phases of one task
    across the configurations (the ranking the planner needs), median and mean over the tasks."""
    names = list(recs)
    vals = []
    for k in range(len(recs[names[0]])):
        est, ret = [], []
        for n in names:
            r = recs[n][k]
            omp = [ph for ph in r["phases"] if not ph["direct"]]
            if r["ok"] and omp:
                est.append(sum(ph["estimate_s"] for ph in omp))
                ret.append(r["planned_retimed_s"])
        if len(est) >= 3 and np.ptp(ret) > 0 and np.ptp(est) > 0:
            vals.append(_spearman(est, ret))
    return {"n": len(vals), "median": float(np.median(vals)) if vals else math.nan,
            "mean": float(np.mean(vals)) if vals else math.nan}


def _count(items) -> dict:
    out: dict = {}
    for k in items:
        out[k] = out.get(k, 0) + 1
    return out


def _paired(a_recs, b_recs, rng) -> tuple[float, float, float, int]:
    """Mean relative change (a - b) / b of the OMPL phases' retimed duration over the seeds both solve [%]."""
    d = [(a["planned_retimed_s"] - b["planned_retimed_s"]) / b["planned_retimed_s"] * 100.0
         for a, b in zip(a_recs, b_recs)
         if math.isfinite(a["planned_retimed_s"]) and math.isfinite(b["planned_retimed_s"]) and b["planned_retimed_s"] > 0]
    m, lo, hi = _boot_mean(d, rng)
    return m, lo, hi, len(d)


def _headline(recs: dict, cfgs, rows: dict, rng) -> dict:
    feas = [label(p, o) for p, o in cfgs if o is None]
    best_feas = min(feas, key=lambda n: rows[n]["planned_retimed_s"][0]
                    if math.isfinite(rows[n]["planned_retimed_s"][0]) else math.inf) if feas else None
    h = {"best_feasibility": best_feas, "vs_length": {}, "vs_feasibility": {}}
    for p, o in cfgs:
        if o != "duration":
            continue
        name = label(p, o)
        if (p, "length") in cfgs:
            h["vs_length"][p] = _paired(recs[name], recs[label(p, "length")], rng)
        if best_feas is not None:
            h["vs_feasibility"][p] = _paired(recs[name], recs[best_feas], rng)
    # two configurations differ beyond their 95 % intervals (durations or success)
    names = list(rows)
    diff = []
    for i, a in enumerate(names):
        for b in names[i + 1:]:
            ra, rb = rows[a], rows[b]
            (_, alo, ahi), (_, blo, bhi) = ra["planned_retimed_s"], rb["planned_retimed_s"]
            if math.isfinite(alo) and math.isfinite(blo) and (ahi < blo or bhi < alo) and alo != ahi:
                diff.append((a, b, "duration"))
            (slo, shi), (tlo, thi) = ra["success_ci95"], rb["success_ci95"]
            if shi < tlo or thi < slo:
                diff.append((a, b, "success"))
    h["separated_pairs"] = diff
    return h


def profile_callback(n: int = 20000) -> dict:
    """Per-call cost of the duration estimate: kernel, numpy reference, OMPL-callback path (us)."""
    from ompl import base as ob

    from torso_planner.model.load import Load
    from torso_planner.model.margins import Margins
    from torso_planner.model.torso import Torso
    from torso_planner.workspace.workspace import Workspace
    from torso_planner.plan.duration_kernel import edge_cost
    from torso_planner.plan.objectives import DurationModel, DurationObjective
    torso = Torso.justin()
    ws = Workspace(torso, Load.carried(torso, 11.0), torso.tau_limits_nm, Margins())
    model = DurationModel.from_workspace(ws)
    p = model.params
    rng = np.random.default_rng(0)
    a = np.column_stack([rng.uniform(-0.3, 0.3, n), rng.uniform(0.1, 0.45, n), rng.uniform(-0.3, 0.4, n)])
    step = rng.normal(size=(n, 3))
    step *= (0.05 + 0.15 * rng.random(n))[:, None] / np.linalg.norm(step, axis=1)[:, None]   # 0.05-0.2 long
    b = a + step
    al, bl = a.tolist(), b.tolist()
    edge_cost(*al[0], *bl[0], p)
    t0 = time.perf_counter()
    for x, y in zip(al, bl):
        edge_cost(x[0], x[1], x[2], y[0], y[1], y[2], p)
    kernel_us = (time.perf_counter() - t0) / n * 1e6
    m = min(n, 300)
    t0 = time.perf_counter()
    model.motion_cost_batch(a[:m], b[:m], samples=21)
    numpy_us = (time.perf_counter() - t0) / m * 1e6
    space = ob.RealVectorStateSpace(3)
    bounds = ob.RealVectorBounds(3)
    bounds.low, bounds.high = [-3.0, -1.0, -1.0], [3.0, 1.0, 1.0]
    space.setBounds(bounds)
    si = ob.SpaceInformation(space)
    si.setStateValidityChecker(lambda s: True)
    si.setup()

    class Trivial(ob.OptimizationObjective):
        def stateCost(self, s):  # noqa: N802
            return ob.Cost(0.0)

        def motionCost(self, s1, s2):  # noqa: N802
            return ob.Cost(1.0)

    s1, s2 = si.allocState(), si.allocState()
    res = {}
    for name, obj in (("duration", DurationObjective(si, model)), ("trivial", Trivial(si))):
        t0 = time.perf_counter()
        for x, y in zip(al[:5000], bl[:5000]):
            s1[0], s1[1], s1[2] = x
            s2[0], s2[1], s2[2] = y
            obj.motionCost(s1, s2).value()
        res[name] = (time.perf_counter() - t0) / 5000 * 1e6
    return {"kernel_us": kernel_us, "numpy_us": numpy_us, "ompl_method_us": res["duration"],
            "trivial_method_us": res["trivial"], "edges": "0.05-0.2 state-space units, 11 kg load case"}


def _fmt_ci(t, scale=1.0, digits=3) -> str:
    m, lo, hi = t
    if not math.isfinite(m):
        return "-"
    return f"{m * scale:.{digits}f} [{lo * scale:.{digits}f}, {hi * scale:.{digits}f}]"


def markdown(r: dict) -> str:
    s = r["summary"]
    how = ("the lift task's retiming (solve_lift: robust, torque-rate limited, split at corners)"
           if r.get("retime", "topp") == "lift" else "time-optimal TOPP-RA of each planned phase (no torque-rate "
           "limit, no corner split)")
    lines = [f"# Objectives and optimal planners ({r['seeds']} seeds per family, object noise +-{r['noise_m']:g} m, "
             f"{PAYLOAD_KG:g} kg +- {TOLERANCE_KG:g} kg, optimizing planners {r['time_limit_s']:g} s per phase, "
             f"vertex cost {r.get('vertex_cost_s', 0.0):g} s)", "", f"Retimed with {how}.", ""]
    for fam, f in s["families"].items():
        lines += [f"## {fam}", "", "| configuration | success [95 % CI] | OMPL phases | plan time median / p95 [ms] | "
                  "retimed OMPL phases per task [s] (95 % CI) | retimed task motion [s] (95 % CI) | "
                  "vertices / turns > 2 deg per OMPL phase | smoothed OMPL phases | failures |",
                  "| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | --- |"]
        for name, row in f["configs"].items():
            lo, hi = row["success_ci95"]
            lines.append(f"| {name} | {row['success']}/{row['tasks']} [{lo:.2f}, {hi:.2f}] | {row['ompl_phases']} | "
                         f"{row['phase_ms']['median']:.1f} / {row['phase_ms']['p95']:.1f} | "
                         f"{_fmt_ci(row['planned_retimed_s'])} | {_fmt_ci(row['retimed_s'])} | "
                         f"{row['vertices']:.0f} / {row['turns_over_2deg']:.0f} | {row['smoothed']} | "
                         f"{', '.join(f'{k} {v}' for k, v in row['failures'].items()) or '-'} |")
        h = f["headline"]
        lines.append("")
        for p, (m, lo, hi, n) in h["vs_length"].items():
            lines.append(f"- {p}: duration objective vs path length: {m:+.1f} % [{lo:+.1f}, {hi:+.1f}] (paired, {n} tasks)")
        for p, (m, lo, hi, n) in h["vs_feasibility"].items():
            lines.append(f"- {p}/duration vs {h['best_feasibility']} (best feasibility planner): {m:+.1f} % "
                         f"[{lo:+.1f}, {hi:+.1f}] (paired, {n} tasks)")
        wt = f["within_task_spearman"]
        lines.append(f"- estimate vs retimed duration, ranking the configurations of one task: Spearman median "
                     f"{wt['median']:.2f} (mean {wt['mean']:.2f}, {wt['n']} tasks)")
        sep = h["separated_pairs"]
        lines.append(f"- configurations separated beyond their 95 % intervals: {len(sep)}"
                     + (": " + "; ".join(f"{a} vs {b} ({k})" for a, b, k in sep[:6]) + (" ..." if len(sep) > 6 else "")
                        if sep else ""))
        lines.append("")
    pc = r["profile"]
    lines += [f"Estimate vs retimed duration over {s['ranked_phases']} OMPL phases: Spearman {s['estimate_spearman']:.3f} "
              f"(path length: {s['length_spearman']:.3f}).", "",
              f"Cost callback per edge ({pc['edges']}): compiled kernel {pc['kernel_us']:.2f} us, numpy reference "
              f"(21 points) {pc['numpy_us']:.0f} us; through the Python objective's motionCost {pc['ompl_method_us']:.2f} us "
              f"vs a trivial Python motionCost {pc['trivial_method_us']:.2f} us (same run).", "",
              f"Wall time of the run: {r['wall_s']:.0f} s (shared machine: plan times are noisy)."]
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m benchmarks.bench_objective", description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", default="out/bench")
    ap.add_argument("--seeds", type=int, default=10, help="scenes per family (10)")
    ap.add_argument("--noise-m", type=float, default=None,
                    help=f"object position noise [m] ({LIFT_NOISE_M:g})")
    ap.add_argument("--time-limit-s", type=float, default=0.5,
                    help="time per phase of the optimizing planners [s] (0.5; the others: 1 s, first solution)")
    ap.add_argument("--optimizing", default=",".join(OPTIMIZING), help="optimizing planners (comma separated)")
    ap.add_argument("--feasibility", default=",".join(FEASIBILITY), help="feasibility planners (comma separated)")
    ap.add_argument("--retime", choices=RETIME_MODES, default="lift",
                    help="lift: the lift task's own retiming (solve_lift; default); topp: time-optimal TOPP-RA per phase")
    ap.add_argument("--families", default=None,
                    help="comma-separated families (default: in-bin, under-table, place-shelf, and place-table with "
                         "--retime lift)")
    ap.add_argument("--vertex-cost-s", type=float, default=None,
                    help="the duration objective's constant per edge [s] (default: torso_planner.plan.objectives')")
    a = ap.parse_args(argv)
    if a.noise_m is None:
        a.noise_m = LIFT_NOISE_M
    if not (1 <= a.seeds <= 1000) or not (0.0 <= a.noise_m <= 0.2) or not (0.0 < a.time_limit_s <= 60.0):
        ap.error("--seeds in [1, 1000], --noise-m in [0, 0.2] m, --time-limit-s in (0, 60] s")
    from torso_planner.plan.registry import OPTIMIZING as OPT, check_planner_name
    from torso_planner.errors import InvalidInputError
    opt = tuple(x for x in a.optimizing.split(",") if x)
    feas = tuple(x for x in a.feasibility.split(",") if x)
    try:
        for x in opt + feas:
            check_planner_name(x)
    except InvalidInputError as exc:
        ap.error(str(exc))
    if any(x not in OPT for x in opt) or any(x in OPT for x in feas):
        ap.error(f"--optimizing takes {sorted(OPT)}; --feasibility the others")
    import torso_planner.plan.objectives as objectives_mod
    if a.vertex_cost_s is not None:
        if not (math.isfinite(a.vertex_cost_s) and a.vertex_cost_s >= 0.0):
            ap.error("--vertex-cost-s must be a number >= 0 [s]")
        objectives_mod.DEFAULT_VERTEX_COST_S = float(a.vertex_cost_s)
    elif a.retime == "topp":              # what the lift task uses without a torque-rate limit
        objectives_mod.DEFAULT_VERTEX_COST_S = objectives_mod.TIME_OPTIMAL_VERTEX_COST_S
    pool = dict(LIFT_FAMILIES if a.retime == "lift" else FAMILIES)
    fams = tuple(pool.items())
    if a.families:
        names = [x for x in a.families.split(",") if x]
        unknown = [x for x in names if x not in pool]
        if unknown:
            ap.error(f"--families: unknown {', '.join(unknown)}; choose from {', '.join(pool)}")
        fams = tuple((x, pool[x]) for x in names)
    t0 = time.perf_counter()
    cfgs = configs(feas, opt)
    if a.retime == "lift":
        tasks = run_lift_tasks(a.seeds, a.noise_m, a.time_limit_s, cfgs, fams)
    else:
        tasks = run_tasks(a.seeds, a.noise_m, a.time_limit_s, cfgs, fams)
    r = {"seeds": a.seeds, "noise_m": a.noise_m, "time_limit_s": a.time_limit_s, "retime": a.retime,
         "vertex_cost_s": objectives_mod.DEFAULT_VERTEX_COST_S,
         "configs": [label(p, o) for p, o in cfgs], "summary": summarise(tasks, cfgs), "profile": profile_callback(),
         "tasks": tasks}
    r["wall_s"] = time.perf_counter() - t0
    publish(a.out, "objective" if a.retime == "lift" else "objective-topp", r, markdown(r))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
