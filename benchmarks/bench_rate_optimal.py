"""Torque-rate limited retiming against the third-order time optimum, phase by phase.

For the default lifts (0.5 m / 10 kg, 0.4 m / 15 kg, 0.6 m / 5 kg, 0.45 m / 0 kg) and the lift phase
of two scene tasks (in-bin, under-table), each motion phase is retimed three ways along the same
planned joint path (same seed): robust without a rate limit (TOPP-RA), robust with the rate limit by
the near-optimal method (``retime_method="optimal"``, the default) and by the smoothed one
("smooth"). The reference is the minimum time along the same path under the same constraints
(robust torque bounds at both ends of the payload interval with headroom and force margin, the
speed limits, the torque rate, rest to rest with zero acceleration), computed here by an
independent direct transcription solved with IPOPT (``benchmarks.third_order_reference``, 2000
graded nodes by default). Each returned phase is also brute-forced at 1 kHz
(9 payloads across the interval x 72 force directions, the torque rate of the interval's ends) and
its proven between-sample bounds recomputed (``bench_robust``'s checks): every count must be 0.

Per phase: durations, the gap of each rate-limited method to the reference, and the retime wall
time per phase of both methods (every TOPP-RA run, the programs or averaging windows, and the final
dense verification; and without that verification, as the planner benchmark counts it), each the
median over ``REPEATS`` further solves of the task (the durations are those of every solve: fixed
seed). Needs
``casadi`` (the ``bench`` extra).

    python -m benchmarks rate_optimal [--nodes 1000] [--out out/bench]
"""
from __future__ import annotations

import argparse

import numpy as np
import toppra as ta

from torso_planner.model.dynamics import TorsoDynamics
from torso_planner.model.torso import Torso
from torso_planner.tasks.lift import LiftTask, solve_lift

from benchmarks import provenance
from benchmarks.bench_robust import _violations
from benchmarks.report_files import publish
from benchmarks.stats import summary
from benchmarks.targets import targets_of, verdicts
from benchmarks.third_order_reference import third_order_optimum

CASES = (({"object_distance_m": 0.5, "payload_kg": 10.0}, ("approach", "lift")),
         ({"object_distance_m": 0.4, "payload_kg": 15.0}, ("approach", "lift")),
         ({"object_distance_m": 0.6, "payload_kg": 5.0}, ("approach", "lift")),
         ({"object_distance_m": 0.45, "payload_kg": 0.0}, ("approach", "lift")),
         ({"scene": "in-bin"}, ("lift",)),
         ({"scene": "under-table"}, ("lift",)))
"""(LiftTask keywords, the phases compared)."""
RATE_NM_S = 2000.0
REPEATS = 5
"""Solves per task and method whose median retime time is a phase's figure."""


def _guess(traj):
    """IPOPT's start: the path speed and acceleration of a verified law, as functions of s."""
    t = np.linspace(0.0, traj.duration_s, 4000)
    s, v, u = traj._params(t)
    return lambda nodes: (np.interp(nodes, s, v), np.interp(nodes, s, u))


def _retime_ms(ph) -> float:
    return 1e3 * float(ph.retime_timings.get("rate_limited_total_s", ph.retime_timings.get("total_s", 0.0)))


def _median_times(kw: dict, names, repeats: int) -> dict:
    """{phase: {method: (retime ms with the final verification, without it)}}: the medians over ``repeats``
    more solves of the same task (fixed seed, the same phases: one solve's timing swings by +-10 %)."""
    if repeats < 1:
        raise ValueError(f"repeats must be >= 1, got {repeats}")
    runs = {m: [solve_lift(LiftTask(retime_method=m, **kw)) for _ in range(repeats)] for m in ("optimal", "smooth")}
    runs["unlimited"] = [solve_lift(LiftTask(torque_rate_limit_nm_s=None, **kw)) for _ in range(repeats)]
    for m, rs in runs.items():                 # the same task, seed and phases every time, else no median
        if not all(r.ok for r in rs) or len({r.duration_s for r in rs}) != 1:
            raise RuntimeError(f"{kw} ({m}): the repeated solves differ: {[(str(r.status), r.duration_s) for r in rs]}")
    out = {}
    for name in names:
        ph = {m: [next(p for p in r.phases if p.name == name) for r in rs] for m, rs in runs.items()}
        out[name] = {m: (float(np.median([_retime_ms(p) for p in ps])), float(np.median([1e3 * p.retime_s for p in ps])))
                     for m, ps in ph.items()}
    return out


def run(nodes: int = 2000, repeats: int = REPEATS) -> dict:
    torso = Torso.justin()
    rows, dyn_cache = [], {}
    violations = {"torque": 0, "rate": 0, "between_torque": 0, "between_rate": 0}
    for m in ("optimal", "smooth"):       # warm-up: the compiled kernels load on a process's first lift
        solve_lift(LiftTask(retime_method=m, **CASES[0][0]))
    for kw, names in CASES:
        res = {m: solve_lift(LiftTask(retime_method=m, **kw)) for m in ("optimal", "smooth")}
        res["unlimited"] = solve_lift(LiftTask(torque_rate_limit_nm_s=None, **kw))
        times = _median_times(kw, names, repeats) if all(r.ok for r in res.values()) else {}
        if not all(r.ok for r in res.values()):
            rows.append({"case": kw, "status": {k: str(r.status) for k, r in res.items()}})
            continue
        for k, v in _violations(res["optimal"], torso, RATE_NM_S, dyn_cache).items():
            violations[k] += v
        task = res["optimal"].task
        for name in names:
            ph = {m: next(p for p in r.phases if p.name == name) for m, r in res.items()}
            jp = ph["optimal"].joint_path
            rob = task.robustness(ph["optimal"].payload_kg)
            models = [TorsoDynamics(torso, payload_kg=m) for m in rob.payload_ends_kg]
            path = ta.SplineInterpolator(jp.s, jp.q)
            ref = third_order_optimum(path, torso, models, torso.tau_limits_nm, torso.speed_limits_rad_s, RATE_NM_S,
                                      force_margin_n=rob.force_margin_n, headroom_nm=rob.headroom_nm, nodes=nodes,
                                      guess=_guess(ph["smooth"].trajectory if ph["smooth"].trajectory is not None
                                                   and hasattr(ph["smooth"].trajectory, "_params")
                                                   else ph["optimal"].trajectory))
            d = {m: p.duration_s for m, p in ph.items()}
            rows.append({"case": kw, "phase": name, "duration_s": d, "reference_s": ref.duration_s,
                         "reference_status": ref.status, "reference_solve_s": ref.solve_s,
                         "gap_pct": {m: 100.0 * (d[m] / ref.duration_s - 1.0) for m in ("optimal", "smooth")},
                         "rate_cost_pct": {m: 100.0 * (d[m] / d["unlimited"] - 1.0) for m in ("optimal", "smooth")},
                         "reference_rate_cost_pct": 100.0 * (ref.duration_s / d["unlimited"] - 1.0),
                         "retime_ms": {m: times[name][m][0] for m in ("optimal", "smooth", "unlimited")},
                         "retime_ms_before_verify": {m: times[name][m][1] for m in ("optimal", "smooth")},
                         "method": ph["optimal"].retime_timings.get("method")})
    ok = [r for r in rows if "gap_pct" in r and r["reference_status"].startswith("Solve")]
    out = {"nodes": nodes, "repeats": repeats, "rate_limit_nm_s": RATE_NM_S, "rows": rows, "violations": violations,
           "phases": len(ok), "failed_cases": [r["case"] for r in rows if "status" in r],
           "gap_pct": {m: summary([r["gap_pct"][m] for r in ok]) for m in ("optimal", "smooth")},
           "retime_ms": {m: summary([r["retime_ms"][m] for r in ok]) for m in ("optimal", "smooth", "unlimited")},
           "retime_ms_before_verify": {m: summary([r["retime_ms_before_verify"][m] for r in ok])
                                       for m in ("optimal", "smooth")},
           "provenance": {"git": provenance.git_state(), "versions": provenance.versions(),
                          "machine": provenance.machine(), "loadavg": provenance.loadavg()}}
    out["gap_pct_max"] = {m: out["gap_pct"][m]["max"] for m in ("optimal", "smooth")}
    out["verdicts"] = verdicts("rate_optimal", out)
    for t in targets_of("rate_optimal"):
        if t.baseline is not None:
            out["verdicts"][t.name].update(baseline_name=t.baseline.name, baseline_value=t.baseline_value(out))
    return out


def markdown(r: dict) -> str:
    lines = [f"## Torque-rate limited retiming vs the third-order optimum (IPOPT, {r['nodes']} nodes), "
             f"{r['rate_limit_nm_s']:g} N m/s", "",
             f"Retime times: per phase, the median over {r.get('repeats', 1)} solves of its task.", "",
             "| task | phase | no rate limit [s] | optimal [s] | smooth [s] | reference [s] | optimal gap | smooth gap "
             "| rate cost: optimal / smooth / reference | retime ms: optimal / smooth / none |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for row in r["rows"]:
        if "gap_pct" not in row:
            lines.append(f"| {row['case']} | failed: {row['status']} |")
            continue
        c = row["case"]
        task = c.get("scene") or f"{c['object_distance_m']:g} m / {c['payload_kg']:g} kg"
        d, g, rc, ms = row["duration_s"], row["gap_pct"], row["rate_cost_pct"], row["retime_ms"]
        lines.append(f"| {task} | {row['phase']} | {d['unlimited']:.3f} | {d['optimal']:.3f} | {d['smooth']:.3f} | "
                     f"{row['reference_s']:.3f} ({row['reference_status']}) | {g['optimal']:+.2f} % | "
                     f"{g['smooth']:+.2f} % | {rc['optimal']:.1f} / {rc['smooth']:.1f} / "
                     f"{row['reference_rate_cost_pct']:.1f} % | {ms['optimal']:.1f} / {ms['smooth']:.1f} / "
                     f"{ms['unlimited']:.1f} |")
    v = r["violations"]
    lines += ["", f"Brute force at 1 kHz of the optimal lifts (9 payloads x 72 force directions): {v['torque']} torque "
              f"and {v['rate']} rate violations; proven bounds between samples: {v['between_torque']} torque and "
              f"{v['between_rate']} rate violations.", ""]
    if "retime_ms_before_verify" in r:
        b = r["retime_ms_before_verify"]
        lines += [f"Retime per phase without the final dense verification (the planner benchmark's 'retime per "
                  f"phase'), median: optimal {b['optimal']['median']:.1f} ms, smooth {b['smooth']['median']:.1f} ms.",
                  ""]
    for name, t in r["verdicts"].items():
        base = f" (baseline {t['baseline_name']}: {t['baseline_value']:.3g})" if "baseline_name" in t else ""
        lines.append(f"- {'PASS' if t['pass'] else 'MISS'} {name}: {t['value']:.3g} {t['unit']} "
                     f"(limit {t['limit']:g}){base} -- {t['description']}")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m benchmarks rate_optimal", description=__doc__.split("\n")[0])
    ap.add_argument("--nodes", type=int, default=2000, help="nodes of the reference transcription (2000)")
    ap.add_argument("--out", default="out/bench", help="output directory (rate_optimal.json, rate_optimal.md)")
    args = ap.parse_args(argv)
    try:
        import casadi  # noqa: F401  (the reference's solver)
    except ImportError:
        print("python -m benchmarks rate_optimal needs casadi for its IPOPT reference: "
              "pip install casadi (or pip install -e .[bench])")
        return 2
    r = run(args.nodes)
    publish(args.out, "rate_optimal", r, markdown(r))
    return 0
