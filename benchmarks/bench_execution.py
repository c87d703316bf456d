"""Execution benchmark: do planned lifts survive a physics engine, a heavier payload, delay and noise?

What it measures (``python -m benchmarks.bench_execution [--out DIR] [--repeats N]``):

* **mismatch grid**: the demo lift (10 kg at 0.5 m, ``planner.lift.solve_lift``) planned twice:
  *nominal* (``robust=False``: time-optimal for the exact model, peaks at 99.9 % of the limits)
  and *robust* (the default: payload +-10 %, 5 N external force, 2 N m headroom). Each is executed
  in MuJoCo (``execution.execute``, PD 5 Hz, 1 kHz, 0.5 ms) with the actual payload 10, 11 and
  12 kg (exact, +10 %, +20 %), each ideal, with a 2 ms delay, with sensor noise, and with both.
  Per run: status, saturation time (any motor, and tau2 / tau3), max TCP tracking error, peak
  commanded torque / limit, min clearance of the executed TCP in the carried load's workspace.
  Noise (``NOISE``): q 2e-5 rad (about one count of an 18-bit encoder), dq 2e-3 rad/s (a filtered
  difference quotient) -- assumptions, not datasheet figures; seed 0.
* **wall time** of executing a 4.0 s lift at 1 kHz control (the robust lift plus a hold to 4.0 s
  of simulated time: 4000 ticks, 8000 physics steps), median and min of ``repeats``, with the
  split into reference (resampling + Pinocchio inertia), MJCF build + compile, closed loop and
  metrics. Target: <= 2 s.

Prints a table and writes ``execution.json`` and ``execution.md`` to DIR (default ``out/bench``).
"""
from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

from execution import SensorNoise, execute
from feasibility import Torso
from planner.lift import LiftTask, solve_lift

from . import provenance
from .report_files import publish
from .targets import target

PAYLOAD_KG = 10.0
DISTANCE_M = 0.5
ACTUAL_KG = (10.0, 11.0, 12.0)
DELAY_S = 0.002
NOISE = SensorNoise(q_rad=2e-5, dq_rad_s=2e-3)
CONDITIONS = {"ideal": {}, "delay 2 ms": {"delay_s": DELAY_S}, "noise": {"noise": NOISE},
              "delay + noise": {"delay_s": DELAY_S, "noise": NOISE}}
WALL_TARGET_S = target("execution_wall_4s").limit
WALL_DURATION_S = 4.0


def plan(robust: bool):
    res = solve_lift(LiftTask(payload_kg=PAYLOAD_KG, object_distance_m=DISTANCE_M, robust=robust))
    if not res.ok:
        raise RuntimeError(f"the {'robust' if robust else 'nominal'} demo lift failed: {res.status} {res.reason}")
    return res


def mismatch_grid(plans: dict, torso: Torso) -> list[dict]:
    rows = []
    for name, res in plans.items():
        for actual in ACTUAL_KG:
            for cond, kw in CONDITIONS.items():
                ex = execute(res.table, torso, payload_actual_kg=actual, seed=0, **kw)
                m = ex.metrics
                rows.append({"plan": name, "payload_actual_kg": actual, "condition": cond, "status": str(ex.status),
                             "saturation_ms": round(m.saturation_time_any_s * 1e3, 1),
                             "saturation_tau2_ms": round(m.saturation_time_s[1] * 1e3, 1),
                             "saturation_tau3_ms": round(m.saturation_time_s[2] * 1e3, 1),
                             "max_tcp_error_mm": round(m.max_tcp_error_m * 1e3, 3),
                             "peak_command_ratio": round(max(m.peak_commanded_ratio), 4),
                             "workspace_min_clearance_mm": round(m.workspace_min_clearance_m * 1e3, 1),
                             "table1_excursion_deg": round(m.table1_excursion_rad * 57.29577951308232, 3),
                             "executed_s": round(m.duration_s, 3), "planned_s": round(res.table.duration_s, 3)})
    return rows


def wall_time(res, torso: Torso, repeats: int) -> dict:
    hold = max(0.0, WALL_DURATION_S - res.table.duration_s)
    runs = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        ex = execute(res.table, torso, hold_s=hold)
        runs.append((time.perf_counter() - t0, ex.timings, len(ex)))
    walls = [r[0] for r in runs]
    med = statistics.median(walls)
    split = {k: round(statistics.median(r[1][k] for r in runs), 4) for k in ("reference_s", "build_s", "loop_s", "metrics_s")}
    return {"simulated_s": round((runs[0][2] - 1) / 1000.0, 3), "ticks": runs[0][2], "physics_steps": 2 * runs[0][2],
            "repeats": repeats, "median_s": round(med, 4), "min_s": round(min(walls), 4), "split_median_s": split,
            "target_s": WALL_TARGET_S, "verdict": "PASS" if med <= WALL_TARGET_S else "MISS"}


def run(repeats: int = 5) -> dict:
    if repeats < 1:
        raise ValueError(f"repeats must be >= 1, got {repeats}")
    w0 = time.perf_counter()
    torso = Torso.justin()
    load0 = provenance.loadavg()
    plans = {"nominal": plan(False), "robust": plan(True)}
    grid = mismatch_grid(plans, torso)
    wall = wall_time(plans["robust"], torso, repeats)
    machine = provenance.machine()
    return {"benchmark": "execution", "payload_kg": PAYLOAD_KG, "object_distance_m": DISTANCE_M,
            "noise": {"q_rad": NOISE.q_rad, "dq_rad_s": NOISE.dq_rad_s}, "delay_s": DELAY_S,
            "plans": {k: {"duration_s": round(v.table.duration_s, 4), "peak_tau_ratio": [round(x, 4) for x in v.peak_tau_ratio]}
                      for k, v in plans.items()},
            "grid": grid, "wall_time": wall, "elapsed_wall_s": round(time.perf_counter() - w0, 2),
            "loadavg_start": load0, "loadavg_end": provenance.loadavg(), "cpu_count": machine["cpu_count"],
            "versions": provenance.versions(), "git": provenance.git_state()}


def markdown(result: dict) -> str:
    lines = [f"# Execution benchmark: {result['payload_kg']:g} kg at {result['object_distance_m']:g} m in MuJoCo", ""]
    for k, v in result["plans"].items():
        lines.append(f"- {k} plan: {v['duration_s']:.3f} s, peak |tau|/limit {v['peak_tau_ratio'][0]:.4f} (tau2), "
                     f"{v['peak_tau_ratio'][1]:.4f} (tau3)")
    lines += [f"- noise: q {result['noise']['q_rad']:g} rad, dq {result['noise']['dq_rad_s']:g} rad/s; delay "
              f"{result['delay_s'] * 1e3:g} ms; PD 5 Hz critically damped, 1 kHz, MuJoCo implicitfast 0.5 ms", "",
              "| plan | actual payload | condition | status | saturated [ms] (tau2 / tau3) | max TCP error [mm] | "
              "peak command / limit | workspace clearance [mm] |",
              "| --- | ---: | --- | --- | ---: | ---: | ---: | ---: |"]
    for r in result["grid"]:
        lines.append(f"| {r['plan']} | {r['payload_actual_kg']:g} kg | {r['condition']} | {r['status']} | "
                     f"{r['saturation_ms']:g} ({r['saturation_tau2_ms']:g} / {r['saturation_tau3_ms']:g}) | "
                     f"{r['max_tcp_error_mm']:.3f} | {r['peak_command_ratio']:.3f} | {r['workspace_min_clearance_mm']:.1f} |")
    w = result["wall_time"]
    s = w["split_median_s"]
    lines += ["", f"Wall time of executing {w['simulated_s']:g} s at 1 kHz ({w['ticks']} ticks, {w['physics_steps']} "
              f"physics steps): median {w['median_s']:.3f} s, min {w['min_s']:.3f} s over {w['repeats']} runs "
              f"(reference {s['reference_s']:.3f}, build {s['build_s']:.3f}, loop {s['loop_s']:.3f}, metrics "
              f"{s['metrics_s']:.3f} s); target <= {w['target_s']:g} s: {w['verdict']}",
              f"(load average {result['loadavg_start']} -> {result['loadavg_end']}, {result['cpu_count']} CPUs)"]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m benchmarks.bench_execution", description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path("out/bench"), help="output directory (default out/bench)")
    ap.add_argument("--repeats", type=int, default=5, help="repeats of the wall-time measurement (default 5)")
    args = ap.parse_args(argv)
    result = run(args.repeats)
    publish(args.out, "execution", result, markdown(result))
    return 0 if result["wall_time"]["verdict"] == "PASS" else 1


if __name__ == "__main__":
    sys.exit(main())
