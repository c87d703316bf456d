"""Execution benchmark: do planned lifts survive a physics engine, a payload error, delay and noise?

What it measures (``python -m benchmarks.bench_execution [--out DIR] [--repeats N] [--draws N]``),
all in one run and one table, every execution in MuJoCo (``torso_planner.execute.execute``: PD 5 Hz critically
damped, 1 kHz control, implicitfast 0.5 ms) with the sensor noise ``NOISE`` and the delay
``DELAY_S`` (2 ms), each row seeded:

* **robust lifts inside the tolerance**: the lifts ``LIFTS`` (payload, object distance) planned with
  the default robust settings (``LiftTask``: payload +-10 %, 5 N external force, 2 N m headroom,
  torque-rate limit), executed with the actual payload at both ends of the tolerance interval
  (0.9 m, 1.1 m) and at ``draws`` seeded uniform draws inside it. Targets (``INSIDE_CHECKS``),
  each row PASS or FAIL: the motors never saturate, TCP tracking error <= 5 mm, no Table I excursion;
* **robust lifts outside the tolerance** (0.8 m and 1.2 m, -+20 %): no target (the plan promises
  nothing there); each row says OUTSIDE TOLERANCE and what happened (saturated, tracking error...);
* **scene tasks** (``SCENE_TASKS``: in-bin and under-table lifts, pick and place onto the table and
  into the shelf) planned with the default robust settings and executed among the scene's solids
  (``torso_planner.execute.scene_geoms.ContactScene.of_lift``: MuJoCo checks the robot's collision
  solids against the scene, phase by phase) at the tolerance's ends (0.9 m, 1.1 m) and outside it
  (0.8 m, 1.2 m). Targets inside (``SCENE_CHECKS``): no robot-scene contact and the checks above;
  outside rows report what happened (contacts: steps, pairs, the deepest penetration);
* **nominal lifts** (``robust=False``: time-optimal for the exact model): the same lifts executed
  with the exact payload and with +10 %. The claim checked: they fail at +10 % (CONFIRMED / NOT
  CONFIRMED), which is what the robust retiming is for;
* **wall time** of executing a 4.0 s lift at 1 kHz control (the robust 10 kg lift at 0.5 m plus a
  hold to 4.0 s of simulated time: 4000 ticks, 8000 physics steps): the library call
  ``torso_planner.execute.execute`` (median and min of ``repeats``, split into reference, MJCF build, loop,
  metrics; its baseline in the same run: the simulated time, i.e. the real-time factor), and the
  whole command ``torso execute TRAJ.csv --out DIR`` in a fresh process (Python start-up, imports,
  reading the CSV, simulating, writing the CSV, JSON, MJCF and the figure; median of ``repeats``,
  wall and CPU time).
  Target: <= 2 s for both (``targets.execution_wall_4s``). The library call is also timed with the
  safety layer (``--repulsion``: the repulsion field evaluated every tick), against the plain call. On a shared machine these figures are noisy:
  the load average is printed next to them.

Noise (``NOISE``): q 2e-5 rad (about one count of an 18-bit encoder), dq 2e-3 rad/s (a filtered
difference quotient) -- assumptions, not datasheet figures. Prints the table and writes
``execution.json`` and ``execution.md`` to DIR (default ``out/bench``); exit 0 when every target
passes (inside rows, the scene rows inside the tolerance, the nominal claim, both wall times), 1
otherwise.
"""
from __future__ import annotations

import argparse
import math
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from torso_planner.execute import Repulsion, SensorNoise, Tolerances, execute
from torso_planner.execute.scene_geoms import ContactScene
from torso_planner.model.torso import Torso
from torso_planner.tasks.lift import LiftTask, solve_lift

from benchmarks import provenance
from benchmarks.report_files import publish
from benchmarks.targets import target

LIFTS = ((5.0, 0.7), (10.0, 0.35), (10.0, 0.5), (15.0, 0.45))
"""(payload [kg], object distance [m]) of the lifts executed."""
TOLERANCE = 0.1
"""The robust lifts' relative payload tolerance (``LiftTask``'s default)."""
OUTSIDE = (-0.2, 0.2)
"""Relative payload errors outside the tolerance that are executed too."""
NOMINAL_ERRORS = (0.0, 0.1)
"""Relative payload errors the nominal lifts are executed with (the claim: +10 % fails)."""
DRAWS = 5
"""Default number of seeded uniform draws inside the tolerance per robust lift."""
DELAY_S = 0.002
NOISE = SensorNoise(q_rad=2e-5, dq_rad_s=2e-3)
TOL = Tolerances()
INSIDE_CHECKS = ("no saturation", f"TCP error <= {TOL.tcp_error_m * 1e3:g} mm", "no Table I excursion")
SCENE_TASKS = (("in-bin", None), ("under-table", None), ("place-table", "on-table"), ("place-shelf", "on-shelf"))
"""(scene, place target or None) of the scene tasks executed (``LiftTask``'s default payload, 10 kg)."""
SCENE_CASES = (("lower end", -TOLERANCE), ("upper end", TOLERANCE)) + tuple((f"outside {e:+.0%}", e) for e in OUTSIDE)
SCENE_CHECKS = ("no contact",) + INSIDE_CHECKS
SCENE_SEED0 = 1000
"""First noise seed of the scene rows (the lift rows use 0, 1, ...)."""
WALL_TARGET_S = target("execution_wall_4s").limit
WALL_DURATION_S = 4.0
WALL_LIFT = (10.0, 0.5)


def plan(payload_kg: float, distance_m: float, robust: bool):
    res = solve_lift(LiftTask(payload_kg=payload_kg, object_distance_m=distance_m, robust=robust))
    if not res.ok:
        raise RuntimeError(f"the {'robust' if robust else 'nominal'} lift of {payload_kg:g} kg at {distance_m:g} m "
                           f"failed: {res.status} {res.reason}")
    return res


def cases(lift_index: int, draws: int) -> list[tuple[str, float]]:
    """(case name, relative payload error) of a robust lift: the interval's ends, seeded draws inside, outside."""
    rng = np.random.default_rng([0, lift_index])
    out = [("lower end", -TOLERANCE), ("upper end", TOLERANCE)]
    out += [(f"draw {k}", round(float(e), 6)) for k, e in enumerate(rng.uniform(-TOLERANCE, TOLERANCE, draws))]
    out += [(f"outside {e:+.0%}", e) for e in OUTSIDE]
    return out


def _row(plan_name: str, res, payload_kg: float, distance_m: float, case: str, error: float, seed: int,
         torso: Torso) -> dict:
    actual = round(payload_kg * (1.0 + error), 9)
    ex = execute(res.table, torso, payload_actual_kg=actual, delay_s=DELAY_S, noise=NOISE, seed=seed)
    m = ex.metrics
    checks = {INSIDE_CHECKS[0]: m.saturation_time_any_s <= TOL.saturation_s,
              INSIDE_CHECKS[1]: m.max_tcp_error_m <= TOL.tcp_error_m,
              INSIDE_CHECKS[2]: m.table1_excursion_rad <= TOL.table1_rad}
    inside = abs(error) <= TOLERANCE * (1 + 1e-12)
    if plan_name == "robust" and inside:
        kind, verdict = "inside", "PASS" if all(checks.values()) else "FAIL"
    elif plan_name == "robust":
        kind, verdict = "outside", "OUTSIDE TOLERANCE: " + ("within tolerance anyway" if ex.ok else
                                                             f"not within tolerance ({ex.status})")
    else:
        kind, verdict = "nominal", "ok" if ex.ok else f"fails ({ex.status})"
    return {"plan": plan_name, "payload_kg": payload_kg, "object_distance_m": distance_m, "case": case,
            "payload_error": error, "payload_actual_kg": actual, "kind": kind, "status": str(ex.status),
            "ok": ex.ok, "verdict": verdict, "checks": checks, "reason": ex.reason,
            "saturation_ms": round(m.saturation_time_any_s * 1e3, 1),
            "max_tcp_error_mm": round(m.max_tcp_error_m * 1e3, 3),
            "peak_command_ratio": round(max(m.peak_commanded_ratio), 4),
            "table1_excursion_deg": round(math.degrees(m.table1_excursion_rad), 3),
            "workspace_min_clearance_mm": round(m.workspace_min_clearance_m * 1e3, 1),
            "planned_s": round(res.table.duration_s, 3), "seed": seed}


def mismatch_table(plans: dict, torso: Torso, draws: int) -> list[dict]:
    rows = []
    seed = 0
    for i, (payload, dist) in enumerate(LIFTS):
        for case, err in cases(i, draws):
            rows.append(_row("robust", plans[("robust", payload, dist)], payload, dist, case, err, seed, torso))
            seed += 1
        for err in NOMINAL_ERRORS:
            rows.append(_row("nominal", plans[("nominal", payload, dist)], payload, dist,
                             "exact" if err == 0 else f"{err:+.0%}", err, seed, torso))
            seed += 1
    return rows


def plan_scene(scene: str, place: str | None):
    res = solve_lift(LiftTask(scene=scene, place=place))
    if not res.ok:
        raise RuntimeError(f"the scene task {scene}{'' if place is None else ' -> ' + place} failed: "
                           f"{res.status} {res.reason}")
    return res


def _scene_row(res, scene: str, place: str | None, case: str, error: float, seed: int) -> dict:
    """One execution of a scene task among its solids with the actual payload (1 + error) x planned."""
    payload = res.task.payload_kg
    actual = round(payload * (1.0 + error), 9)
    ex = execute(res.table, res.task.torso_model(), payload_actual_kg=actual, delay_s=DELAY_S, noise=NOISE, seed=seed,
                 scene=ContactScene.of_lift(res))
    m, c = ex.metrics, ex.contacts
    checks = {SCENE_CHECKS[0]: c.ok, SCENE_CHECKS[1]: m.saturation_time_any_s <= TOL.saturation_s,
              SCENE_CHECKS[2]: m.max_tcp_error_m <= TOL.tcp_error_m, SCENE_CHECKS[3]: m.table1_excursion_rad <= TOL.table1_rad}
    if abs(error) <= TOLERANCE * (1 + 1e-12):
        kind, verdict = "scene-inside", "PASS" if all(checks.values()) else "FAIL"
    else:
        kind, verdict = "scene-outside", "OUTSIDE TOLERANCE: " + ("within tolerance anyway" if ex.ok else
                                                                   f"not within tolerance ({ex.status})")
    return {"plan": "robust", "scene": scene, "place": place, "payload_kg": payload, "case": case,
            "payload_error": error, "payload_actual_kg": actual, "kind": kind, "status": str(ex.status), "ok": ex.ok,
            "verdict": verdict, "checks": checks, "reason": ex.reason, "contact_steps": c.contact_steps,
            "contact_pairs": [f"{p.robot} - {p.obstacle}" for p in c.pairs],
            "max_penetration_mm": round(c.max_penetration_m * 1e3, 3),
            "min_distance_mm": None if c.min_distance_m is None else round(c.min_distance_m * 1e3, 1),
            "closest": None if c.closest is None else " - ".join(c.closest),
            "saturation_ms": round(m.saturation_time_any_s * 1e3, 1), "max_tcp_error_mm": round(m.max_tcp_error_m * 1e3, 3),
            "peak_command_ratio": round(max(m.peak_commanded_ratio), 4), "planned_s": round(res.table.duration_s, 3),
            "seed": seed}


def scene_table() -> list[dict]:
    """Every scene task of ``SCENE_TASKS``, planned once and executed at every case of ``SCENE_CASES``."""
    rows, seed = [], SCENE_SEED0
    for scene, place in SCENE_TASKS:
        res = plan_scene(scene, place)
        for case, err in SCENE_CASES:
            rows.append(_scene_row(res, scene, place, case, err, seed))
            seed += 1
    return rows


def scene_claims(rows: list[dict]) -> dict:
    """The scene verdict: every scene row inside the tolerance passes (no contact, no saturation, ...)."""
    inside = [r for r in rows if r["kind"] == "scene-inside"]
    outside = [r for r in rows if r["kind"] == "scene-outside"]
    return {"scene_inside_rows": len(inside), "scene_inside_pass": sum(r["verdict"] == "PASS" for r in inside),
            "scene_inside_verdict": "PASS" if inside and all(r["verdict"] == "PASS" for r in inside) else "FAIL",
            "scene_outside_rows": len(outside), "scene_outside_contact": sum(r["contact_steps"] > 0 for r in outside),
            "scene_outside_not_within": sum(not r["ok"] for r in outside)}


def claims(rows: list[dict]) -> dict:
    """The verdicts: every inside row passes; every nominal lift fails at +10 % (and its exact run is shown)."""
    inside = [r for r in rows if r["kind"] == "inside"]
    nominal_plus = [r for r in rows if r["kind"] == "nominal" and r["payload_error"] > 0]
    outside = [r for r in rows if r["kind"] == "outside"]
    return {
        "inside_rows": len(inside), "inside_pass": sum(r["verdict"] == "PASS" for r in inside),
        "inside_verdict": "PASS" if inside and all(r["verdict"] == "PASS" for r in inside) else "FAIL",
        "outside_rows": len(outside), "outside_not_within": sum(not r["ok"] for r in outside),
        "nominal_plus10_rows": len(nominal_plus), "nominal_plus10_fail": sum(not r["ok"] for r in nominal_plus),
        "nominal_claim": "CONFIRMED" if nominal_plus and not any(r["ok"] for r in nominal_plus) else "NOT CONFIRMED",
    }


def wall_time(res, torso: Torso, repeats: int, repulsion: Repulsion | None = None) -> dict:
    """The library call ``execute`` of a 4.0 s lift (the plan plus a hold), optionally with the safety layer."""
    hold = max(0.0, WALL_DURATION_S - res.table.duration_s)
    runs = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        ex = execute(res.table, torso, hold_s=hold, repulsion=repulsion)
        runs.append((time.perf_counter() - t0, ex.timings, len(ex)))
    walls = [r[0] for r in runs]
    med = statistics.median(walls)
    simulated = (runs[0][2] - 1) / 1000.0
    split = {k: round(statistics.median(r[1][k] for r in runs), 4) for k in ("reference_s", "build_s", "loop_s", "metrics_s")}
    return {"simulated_s": round(simulated, 3), "ticks": runs[0][2], "physics_steps": 2 * runs[0][2],
            "repeats": repeats, "median_s": round(med, 4), "min_s": round(min(walls), 4), "split_median_s": split,
            "real_time_factor": round(simulated / med, 2), "hold_s": round(hold, 4),
            "target_s": WALL_TARGET_S, "verdict": "PASS" if med <= WALL_TARGET_S else "MISS"}


def cli_wall_time(res, repeats: int) -> dict:
    """``torso execute TRAJ.csv --out DIR`` of the same 4.0 s lift in a fresh process, ``repeats`` times."""
    import resource
    hold = max(0.0, WALL_DURATION_S - res.table.duration_s)
    walls, cpus = [], []
    with tempfile.TemporaryDirectory(prefix="bench_execute_") as tmp:
        csv = res.table.write_csv(Path(tmp) / "trajectory.csv")
        cmd = [sys.executable, "-m", "torso_planner.cli", "execute", str(csv), "--out", str(Path(tmp) / "out"),
               "--hold-s", f"{hold:.6f}"]
        for _ in range(repeats):
            r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
            t0 = time.perf_counter()
            proc = subprocess.run(cmd, capture_output=True, text=True, env=dict(os.environ))
            walls.append(time.perf_counter() - t0)
            r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
            cpus.append((r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime))
            if proc.returncode != 0:
                raise RuntimeError(f"torso execute exited {proc.returncode}: {proc.stderr[-500:]}")
    med = statistics.median(walls)
    return {"command": "torso execute TRAJ.csv --out DIR --hold-s " + f"{hold:.3f}", "repeats": repeats,
            "median_s": round(med, 4), "min_s": round(min(walls), 4), "cpu_median_s": round(statistics.median(cpus), 4),
            "target_s": WALL_TARGET_S, "verdict": "PASS" if med <= WALL_TARGET_S else "MISS"}


def run(repeats: int = 5, draws: int = DRAWS) -> dict:
    if repeats < 1:
        raise ValueError(f"repeats must be >= 1, got {repeats}")
    if draws < 0:
        raise ValueError(f"draws must be >= 0, got {draws}")
    w0 = time.perf_counter()
    torso = Torso.justin()
    load0 = provenance.loadavg()
    plans = {(kind, p, d): plan(p, d, kind == "robust") for kind in ("robust", "nominal") for p, d in LIFTS}
    rows = mismatch_table(plans, torso, draws)
    verdicts = claims(rows)
    scene_rows = scene_table()
    verdicts.update(scene_claims(scene_rows))
    wall = wall_time(plans[("robust",) + WALL_LIFT], torso, repeats)
    wall_rep = wall_time(plans[("robust",) + WALL_LIFT], torso, repeats, Repulsion())
    cli = cli_wall_time(plans[("robust",) + WALL_LIFT], max(1, min(repeats, 3)))
    machine = provenance.machine()
    ok = (verdicts["inside_verdict"] == "PASS" and verdicts["nominal_claim"] == "CONFIRMED"
          and verdicts["scene_inside_verdict"] == "PASS" and wall["verdict"] == "PASS" and cli["verdict"] == "PASS")
    return {"benchmark": "execution", "lifts": [list(x) for x in LIFTS], "payload_tolerance": TOLERANCE,
            "noise": {"q_rad": NOISE.q_rad, "dq_rad_s": NOISE.dq_rad_s}, "delay_s": DELAY_S, "draws": draws,
            "checks_inside": list(INSIDE_CHECKS),
            "plans": {f"{k[0]} {k[1]:g} kg at {k[2]:g} m": {"duration_s": round(v.table.duration_s, 4),
                                                             "peak_tau_ratio": [round(x, 4) for x in v.peak_tau_ratio]}
                      for k, v in plans.items()},
            "rows": rows, "scene_rows": scene_rows, "claims": verdicts, "wall_time": wall, "cli_wall_time": cli,
            "wall_time_repulsion": wall_rep,
            "verdict": "PASS" if ok else "FAIL", "elapsed_wall_s": round(time.perf_counter() - w0, 2),
            "loadavg_start": load0, "loadavg_end": provenance.loadavg(), "cpu_count": machine["cpu_count"],
            "versions": provenance.versions(), "git": provenance.git_state()}


def markdown(result: dict) -> str:
    c = result["claims"]
    lines = [f"# Execution benchmark: planned lifts executed in MuJoCo ({result['verdict']})", "",
             f"- every row: noise q {result['noise']['q_rad']:g} rad, dq {result['noise']['dq_rad_s']:g} rad/s; delay "
             f"{result['delay_s'] * 1e3:g} ms; PD 5 Hz critically damped, 1 kHz control, MuJoCo implicitfast 0.5 ms",
             f"- robust lifts (payload +-{result['payload_tolerance']:.0%}): ends of the interval and "
             f"{result['draws']} seeded draws inside; targets: {', '.join(result['checks_inside'])}",
             f"- inside the tolerance: {c['inside_pass']}/{c['inside_rows']} rows pass -> {c['inside_verdict']}",
             f"- outside the tolerance (-20 %, +20 %): {c['outside_not_within']}/{c['outside_rows']} rows not within "
             f"tolerance (no guarantee there)",
             f"- nominal lifts (robust=False) at +10 %: {c['nominal_plus10_fail']}/{c['nominal_plus10_rows']} fail "
             f"-> claim 'nominal lifts fail at +10 %' {c['nominal_claim']}", "",
             "| plan | lift | case | actual payload | saturated [ms] | max TCP error [mm] | peak command / limit | "
             "Table I excursion [deg] | status | verdict |",
             "| --- | --- | --- | ---: | ---: | ---: | ---: | ---: | --- | --- |"]
    for r in result["rows"]:
        lines.append(f"| {r['plan']} | {r['payload_kg']:g} kg at {r['object_distance_m']:g} m | {r['case']} | "
                     f"{r['payload_actual_kg']:.3f} kg | {r['saturation_ms']:g} | {r['max_tcp_error_mm']:.3f} | "
                     f"{r['peak_command_ratio']:.4f} | {r['table1_excursion_deg']:g} | {r['status']} | {r['verdict']} |")
    lines += scene_markdown(result)
    w, cl = result["wall_time"], result["cli_wall_time"]
    s = w["split_median_s"]
    lines += ["", f"Wall time of executing {w['simulated_s']:g} s at 1 kHz ({w['ticks']} ticks, {w['physics_steps']} "
              f"physics steps), library call: median {w['median_s']:.3f} s, min {w['min_s']:.3f} s over {w['repeats']} "
              f"runs (reference {s['reference_s']:.3f}, build {s['build_s']:.3f}, loop {s['loop_s']:.3f}, metrics "
              f"{s['metrics_s']:.3f} s; {w['real_time_factor']:g}x real time); target <= {w['target_s']:g} s: "
              f"{w['verdict']}",
              f"The same with the safety layer (--repulsion, 50 N from 5 mm): median "
              f"{result['wall_time_repulsion']['median_s']:.3f} s (loop "
              f"{result['wall_time_repulsion']['split_median_s']['loop_s']:.3f} s; baseline above: "
              f"{w['median_s']:.3f} s); target <= {w['target_s']:g} s: {result['wall_time_repulsion']['verdict']}",
              f"Wall time of the whole command `{cl['command']}` in a fresh process (start-up, imports, files, "
              f"figure): median {cl['median_s']:.3f} s, min {cl['min_s']:.3f} s over {cl['repeats']} runs (CPU time "
              f"user + sys {cl['cpu_median_s']:.3f} s, less sensitive to a shared machine); target <= "
              f"{cl['target_s']:g} s: {cl['verdict']}",
              f"(load average {result['loadavg_start']} -> {result['loadavg_end']}, {result['cpu_count']} CPUs; "
              f"timings on a shared machine are noisy)"]
    return "\n".join(lines)


def scene_markdown(result: dict) -> list[str]:
    """The scene rows' lines of the Markdown report."""
    c = result["claims"]
    lines = ["", f"Scene tasks executed among their solids (MuJoCo contacts; targets inside the tolerance: "
                 f"{', '.join(SCENE_CHECKS)}): {c['scene_inside_pass']}/{c['scene_inside_rows']} rows pass -> "
                 f"{c['scene_inside_verdict']}; outside: {c['scene_outside_contact']}/{c['scene_outside_rows']} rows "
                 f"with a contact, {c['scene_outside_not_within']} not within tolerance", "",
             "| scene task | case | actual payload | contact steps | deepest [mm] | closest [mm] | saturated [ms] | "
             "max TCP error [mm] | status | verdict |",
             "| --- | --- | ---: | ---: | ---: | ---: | ---: | ---: | --- | --- |"]
    for r in result["scene_rows"]:
        task = r["scene"] + ("" if r["place"] is None else f" -> {r['place']}")
        near = "-" if r["min_distance_mm"] is None else f"{r['min_distance_mm']:g} ({r['closest']})"
        lines.append(f"| {task} | {r['case']} | {r['payload_actual_kg']:.3f} kg | {r['contact_steps']} | "
                     f"{r['max_penetration_mm']:g} | {near} | {r['saturation_ms']:g} | {r['max_tcp_error_mm']:.3f} | "
                     f"{r['status']} | {r['verdict']} |")
    return lines


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m benchmarks.bench_execution", description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path("out/bench"), help="output directory (default out/bench)")
    ap.add_argument("--repeats", type=int, default=5, help="repeats of the wall-time measurement (default 5; the "
                                                           "command is timed min(repeats, 3) times)")
    ap.add_argument("--draws", type=int, default=DRAWS, help=f"seeded draws inside the tolerance per lift ({DRAWS})")
    args = ap.parse_args(argv)
    result = run(args.repeats, args.draws)
    publish(args.out, "execution", result, markdown(result))
    return 0 if result["verdict"] == "PASS" else 1


if __name__ == "__main__":
    sys.exit(main())
