"""Collision benchmark: robot-scene clearance with the compiled kernel, the numpy reference and coal.

Scene: the shipped ``in-bin`` (5 obstacles: the mobile base and four bin walls, plus the floor),
payload held (all 4 robot solids: l2, l3 capsules, chest block, payload box), seeded random TCP
states (q1, x, z) over the links' reach. In one process, for each backend:

* ``single``: one state per call, median over ``--repeats`` calls: the kernel through
  ``SceneClearance.tcp_state`` (plain floats), the same inside a real OMPL validity callback
  (``si.isValid`` on OMPL states in a Python loop, best of several passes over 1 000 states: the
  number the planner sees, loop overhead included), numpy on a batch of one, coal;
* ``batch``: batches of 100 and 10 000 states (coal on at most 1 000, it loops in Python);
* ``cross_check``: the largest difference kernel vs numpy and coal vs numpy (where both report a
  positive distance) over the batch states, and whether all three agree on which states collide.

Prints which backend is fastest and by how much, and the verdict of the targets of
``benchmarks.targets`` for ``collision`` (the target asks for the single-state check in the OMPL
callback with 5 obstacles, ``single.kernel_callback_us``, to stay within 10 us). The machine may be shared: compare the ratios (taken in one run), not the
absolute figures.

With ``--plan``, also planning in the scene families (``torso_planner.tasks.scene_task.plan_scene_task``,
10 kg, default margins, 20 mm clearance): for each family (object position noise ``--noise-m``,
seeds 0 .. ``--seeds`` - 1) and each feasibility planner, the task success rate with its 95 %
Wilson interval, the fraction of planned phases whose straight edge is invalid, the time per
planned phase (median, p95; direct phases included, the certified vertical edges not) and the
whole task's time (median), with the time limit ``--time-limit-s`` per phase.

    python -m benchmarks collision [--out DIR] [--repeats R] [--seed S] [--quick]
                                   [--plan [--seeds N] [--noise-m M] [--time-limit-s T]]

Writes ``collision.json`` and ``collision.md`` to DIR (default ``out/bench``).
"""
from __future__ import annotations

import argparse
import math
import time

import numpy as np

from torso_planner.world import load_scene
from torso_planner.world.clearance import SceneClearance
from torso_planner.world.obstacles import Obstacles
from torso_planner.world.robot_model import RobotCollisionModel

from benchmarks.report_files import publish
from benchmarks.targets import targets_of, verdicts
from torso_planner.sweep.stats import wilson_interval

SCENE = "in-bin"


def _states(n: int, seed: int, model: RobotCollisionModel) -> np.ndarray:
    rng = np.random.default_rng(seed)
    q = np.column_stack([rng.uniform(-math.pi, math.pi, n), rng.uniform(-1.4, 1.4, n), rng.uniform(0.1, 2.3, n)])
    return np.column_stack([q[:, 0], model.torso.fk(q[:, 1:])])


def _median_us(fn, repeats: int) -> float:
    times = np.empty(repeats)
    for i in range(repeats):
        t0 = time.perf_counter()
        fn(i)
        times[i] = time.perf_counter() - t0
    return float(np.median(times) * 1e6)


def _loop_us(fn, n: int) -> float:
    """Mean time of ``fn(i)`` over a tight loop of n calls [us] (the per-call overhead of a loop included)."""
    t0 = time.perf_counter()
    for i in range(n):
        fn(i)
    return (time.perf_counter() - t0) / n * 1e6


def _ompl_callback(clr: SceneClearance, states: np.ndarray, n: int) -> dict:
    """Time ``si.isValid`` with a Python validity callback that calls the kernel (plus an empty callback)."""
    from ompl import base as ob, util as ou
    ou.setLogLevel(ou.LOG_WARN)
    space = ob.RealVectorStateSpace(3)
    b = ob.RealVectorBounds(3)
    b.low, b.high = [-4.0, -1.0, -1.0], [4.0, 1.0, 1.0]
    space.setBounds(b)
    si = ob.SpaceInformation(space)
    params, boxes, cyls = clr.params, clr.obstacles.boxes, clr.obstacles.cylinders
    from torso_planner.world.kernel import clearance_tcp

    def valid(s):
        return bool(clearance_tcp(s[0], s[1], s[2], params, boxes, cyls)[0] > 0.02)

    def empty(s):
        return bool(s[0] > -10.0)

    sts = []
    for row in states[:1000]:
        st = si.allocState()
        st[0], st[1], st[2] = float(row[0]), float(row[1]), float(row[2])
        sts.append(st)
    out = {}
    for name, fn in (("empty_callback_us", empty), ("kernel_callback_us", valid)):
        si.setStateValidityChecker(fn)
        si.setup()
        is_valid = si.isValid
        is_valid(sts[0])
        best = math.inf
        for _ in range(max(1, n // len(sts))):          # the loop's own overhead is included (conservative)
            t0 = time.perf_counter()
            for st in sts:
                is_valid(st)
            best = min(best, (time.perf_counter() - t0) / len(sts) * 1e6)
        out[name] = best
    out["kernel_in_callback_over_empty_us"] = out["kernel_callback_us"] - out["empty_callback_us"]
    return out


def run(repeats: int = 2000, seed: int = 0, quick: bool = False) -> dict:
    model = RobotCollisionModel.default()
    scene = load_scene(SCENE)
    obst = Obstacles.from_scene(scene)
    clr = SceneClearance(model, obst, held=True)
    n_obstacles = len(scene.solids)
    states = _states(10_000, seed, model)
    t0 = time.perf_counter()
    clr.tcp_state(*states[0])                          # compile or load the kernel
    start_s = time.perf_counter() - t0
    clr.clearance(states[:2], tcp=True, backend="coal")
    rep = max(50, repeats // (10 if quick else 1))

    single = {
        "kernel_us": _median_us(lambda i: clr.tcp_state(*states[i % 10_000]), rep),
        "kernel_loop_us": _loop_us(lambda i: clr.tcp_state(states[i % 10_000, 0], states[i % 10_000, 1],
                                                           states[i % 10_000, 2]), rep),
        "numpy_us": _median_us(lambda i: clr.clearance(states[i % 10_000], tcp=True, backend="numpy"),
                               max(20, rep // 20)),
        "coal_us": _median_us(lambda i: clr.clearance(states[i % 10_000], tcp=True, backend="coal"),
                              max(20, rep // 10)),
    }
    single.update(_ompl_callback(clr, states, rep))

    batch = {}
    for n in ((100, 1_000) if quick else (100, 10_000)):
        pts = states[:n]
        r = 5 if n > 1000 else 20
        row = {"kernel_ns_per_state": _median_us(lambda i: clr.clearance(pts, tcp=True), r) * 1e3 / n,
               "numpy_ns_per_state": _median_us(lambda i: clr.clearance(pts, tcp=True, backend="numpy"), r) * 1e3 / n}
        m = min(n, 1_000)
        row["coal_ns_per_state"] = _median_us(lambda i: clr.clearance(pts[:m], tcp=True, backend="coal"),
                                              3) * 1e3 / m
        batch[str(n)] = row

    pts = states[: (1_000 if quick else 5_000)]
    k, npy, co = (clr.clearance(pts, tcp=True, backend=b) for b in ("kernel", "numpy", "coal"))
    pos = (npy > 1e-6) & (co > 1e-6)
    cross = {"states": int(len(pts)), "colliding_fraction": float((npy <= 0).mean()),
             "max_abs_kernel_vs_numpy_m": float(np.abs(k - npy).max()),
             "max_abs_coal_vs_numpy_m": float(np.abs(co - npy)[pos].max()),
             "numpy_never_above_coal": bool((npy[pos] <= co[pos] + 1e-9).all()),
             "same_collision_verdict": bool(((k <= 0) == (npy <= 0)).all() and ((co <= 1e-6) == (npy <= 1e-6)).all())}
    fastest = min(("kernel", single["kernel_us"]), ("numpy", single["numpy_us"]), ("coal", single["coal_us"]),
                  key=lambda t: t[1])
    return {"scene": SCENE, "n_obstacles": n_obstacles, "held_payload": True, "seed": seed,
            "kernel_start_s": start_s, "single": single, "batch": batch, "cross_check": cross,
            "speedup_kernel_vs_coal_single": single["coal_us"] / single["kernel_us"],
            "speedup_kernel_vs_numpy_single": single["numpy_us"] / single["kernel_us"],
            "speedup_kernel_vs_coal_batch": batch[str(100)]["coal_ns_per_state"] / batch[str(100)]["kernel_ns_per_state"],
            "fastest_single": fastest[0]}


PLAN_FAMILIES = (("mobile-base", None), ("under-table", None), ("in-bin", None), ("place-table", "on-table"),
                 ("place-shelf", "on-shelf"))
PLAN_PLANNERS = ("RRTConnect", "KPIECE1")


def _wilson(k: int, n: int) -> tuple[float, float]:
    """95 % Wilson interval of k successes in n (``sweep_plots.wilson_interval``); NaNs for no tasks."""
    return wilson_interval(k, n) if n else (math.nan, math.nan)


def run_plan(seeds: int = 10, noise_m: float = 0.03, time_limit_s: float = 1.0) -> dict:
    """Planning in the scene families (see the module docstring)."""
    from torso_planner.tasks.scene_task import plan_scene_task
    from torso_planner.world.families import generate
    from benchmarks.stats import summary_ms
    plan_scene_task(generate("in-bin", 0), 10.0, time_limit_s=time_limit_s)        # warm-up (kernels, caches)
    out = {}
    for fam, place in PLAN_FAMILIES:
        scenes = [generate(fam, k, object_noise_m=noise_m) for k in range(seeds)]
        rows = {}
        straight = []
        for planner in PLAN_PLANNERS:
            ok, phase_s, task_s, failures = 0, [], [], {}
            for sc in scenes:
                t0 = time.perf_counter()
                r = plan_scene_task(sc, 10.0, place=place, planner=planner, seed=sc.family["seed"],
                                    time_limit_s=time_limit_s)
                task_s.append(time.perf_counter() - t0)
                ok += r.ok
                if not r.ok:
                    failures[r.status.value] = failures.get(r.status.value, 0) + 1
                for p in r.phases:
                    if p.plan is not None:
                        phase_s.append(p.time_s)
                        if planner == PLAN_PLANNERS[0]:
                            straight.append(not p.straight_valid)
            rows[planner] = {"success": ok, "tasks": len(scenes), "success_ci95": _wilson(ok, len(scenes)),
                             "phase_ms": summary_ms(phase_s), "task_ms": summary_ms(task_s), "failures": failures}
        out[fam] = {"place": place, "straight_invalid_fraction": float(np.mean(straight)) if straight else math.nan,
                    "planned_phases": len(straight), "planners": rows}
    return {"seeds": seeds, "noise_m": noise_m, "time_limit_s": time_limit_s, "payload_kg": 10.0,
            "families": out}


def plan_markdown(p: dict) -> str:
    lines = [f"## Planning in the scene families ({p['seeds']} seeds, object noise +-{p['noise_m']:g} m, "
             f"{p['payload_kg']:g} kg, {p['time_limit_s']:g} s per phase)", "",
             "| family | straight edge invalid | planner | success [95 % CI] | phase median / p95 [ms] | "
             "task median [ms] | failures |", "| --- | ---: | --- | ---: | ---: | ---: | --- |"]
    for fam, f in p["families"].items():
        share = f"{f['straight_invalid_fraction'] * 100:.0f} % of {f['planned_phases']}"
        for i, (pl, row) in enumerate(f["planners"].items()):
            lo, hi = row["success_ci95"]
            fails = ", ".join(f"{k} {v}" for k, v in row["failures"].items()) or "-"
            lines.append(f"| {fam if i == 0 else ''} | {share if i == 0 else ''} | {pl} | "
                         f"{row['success']}/{row['tasks']} [{lo:.2f}, {hi:.2f}] | "
                         f"{row['phase_ms']['median']:.1f} / {row['phase_ms']['p95']:.1f} | "
                         f"{row['task_ms']['median']:.0f} | {fails} |")
    lines += ["", "Straight edge invalid: fraction of the planned phases (approach, lift, carry, return; "
              "RRTConnect's runs) whose straight start-goal edge fails the workspace or the certified collision check."]
    return "\n".join(lines)


def markdown(r: dict) -> str:
    s, c = r["single"], r["cross_check"]
    lines = [f"# Collision benchmark: scene `{r['scene']}` ({r['n_obstacles']} obstacles + floor), payload held",
             "", f"Kernel start-up (compile or cache load): {r['kernel_start_s']:.2f} s", "",
             "| single state | us |", "| --- | ---: |",
             f"| kernel, direct call (median) | {s['kernel_us']:.2f} |",
             f"| kernel, direct call (tight loop mean) | {s['kernel_loop_us']:.2f} |",
             f"| OMPL `si.isValid`, empty Python callback | {s['empty_callback_us']:.2f} |",
             f"| OMPL `si.isValid`, kernel callback | {s['kernel_callback_us']:.2f} |",
             f"| numpy reference (batch of 1) | {s['numpy_us']:.1f} |",
             f"| coal | {s['coal_us']:.1f} |", "",
             "| batch | kernel ns/state | numpy ns/state | coal ns/state |", "| ---: | ---: | ---: | ---: |"]
    for n, row in r["batch"].items():
        lines.append(f"| {n} | {row['kernel_ns_per_state']:.0f} | {row['numpy_ns_per_state']:.0f} | "
                     f"{row['coal_ns_per_state']:.0f} |")
    lines += ["", f"Cross-check on {c['states']} states ({c['colliding_fraction'] * 100:.0f} % colliding): "
              f"kernel vs numpy max {c['max_abs_kernel_vs_numpy_m']:.1e} m, coal vs numpy max "
              f"{c['max_abs_coal_vs_numpy_m']:.1e} m (coal's GJK tolerance), numpy never above coal: "
              f"{c['numpy_never_above_coal']}, same collision verdict: {c['same_collision_verdict']}.", "",
              f"Fastest single-state backend: **{r['fastest_single']}**; kernel is "
              f"{r['speedup_kernel_vs_coal_single']:.0f}x faster than coal and "
              f"{r['speedup_kernel_vs_numpy_single']:.0f}x faster than numpy per state; "
              f"{r['speedup_kernel_vs_coal_batch']:.0f}x faster than coal per state in batches of 100.",
              "", "Timings are wall clock on a possibly shared machine: compare the ratios."]
    for name, v in r.get("targets", {}).items():
        lines.append(f"Target {name} ({v['description']}): {v['value']:.2f} {v['unit']}, limit {v['limit']:g}: "
                     f"{'PASS' if v['pass'] else 'MISS'}")
    if not r.get("targets"):
        lines.append("No target of benchmarks.targets judges this benchmark (the target asks <= 10 us for "
                     "single.kernel_callback_us).")
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m benchmarks collision", description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", default="out/bench")
    ap.add_argument("--repeats", type=int, default=2000)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--plan", action="store_true", help="also plan in the scene families")
    ap.add_argument("--seeds", type=int, default=10, help="scenes per family for --plan (10)")
    ap.add_argument("--noise-m", type=float, default=0.03, help="object position noise for --plan [m] (0.03)")
    ap.add_argument("--time-limit-s", type=float, default=1.0, help="planner time limit per phase for --plan [s] (1)")
    a = ap.parse_args(argv)
    if a.repeats < 1:
        ap.error(f"--repeats must be >= 1, got {a.repeats}")
    if not (1 <= a.seeds <= 10_000) or not (0.0 <= a.noise_m <= 0.2) or not (0.0 < a.time_limit_s <= 600.0):
        ap.error("--seeds in [1, 10000], --noise-m in [0, 0.2] m, --time-limit-s in (0, 600] s")
    r = run(a.repeats, a.seed, a.quick)
    if targets_of("collision"):
        r["targets"] = verdicts("collision", r)
    md = markdown(r)
    if a.plan:
        r["plan"] = run_plan(a.seeds, a.noise_m, a.time_limit_s)
        md += "\n\n" + plan_markdown(r["plan"])
    publish(a.out, "collision", r, md)
    ok = r["cross_check"]["same_collision_verdict"] and r["cross_check"]["max_abs_kernel_vs_numpy_m"] < 1e-9
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
