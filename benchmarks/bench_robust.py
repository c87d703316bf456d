"""Robust and torque-rate limited retiming: duration cost, retime time and dense brute-force checks.

For seeded random lifts (payload and distance drawn where lifting is possible), each solved three
ways: nominal (``robust=False``), robust (the defaults) and robust with a torque-rate limit.
Prints and writes:

* duration of robust and robust + rate-limited lifts against the nominal one, per payload;
* retime time per motion phase for each variant (with the rate limit: every TOPP-RA attempt, the
  averaging and the dense verification of each attempt);
* violations found by brute force on the returned phases at 1 kHz: 9 payloads across the interval
  x 72 directions of the TCP force bound (torque limits shrunk by the headroom), and the torque
  rate of both ends of the interval (must be 0);
* violations between the samples: ``torso_planner.verify.verify.verify_between_samples`` on every returned
  phase (torque for the interval's ends and the disturbance bound; torque rate) (must be 0).

The nominal variant's retime time is the baseline of the rate-limited one (same lifts, same run);
its figure is TOPP-RA alone, the rate-limited one includes every attempt, the averaging and the
final dense verification (1 kHz Pinocchio + between-samples bounds), reported apart as well.

    python -m benchmarks robust [--n 200] [--rate 2000] [--out out/bench]
"""
from __future__ import annotations

import argparse
import math
import time
from pathlib import Path

import numpy as np

from torso_planner.model.torso import Torso
from torso_planner.model.dynamics import TorsoDynamics
from torso_planner.tasks.lift import LiftTask, solve_lift
from torso_planner.verify.between import verify_between_samples

from benchmarks import provenance
from benchmarks.stats import summary
from benchmarks.report_files import publish
from benchmarks.targets import targets_of, verdicts

PAYLOADS_KG = (0.0, 5.0, 10.0, 14.0)
DISTANCE_RANGE_M = (0.33, 0.6)
ANGLES = np.linspace(0.0, 2 * np.pi, 72, endpoint=False)


def _violations(res, torso: Torso, rate: float | None, dyn_cache: dict) -> dict:
    rob = res.task.robustness()
    (lo2, hi2), (lo3, hi3) = torso.tau_limits_nm
    lo = np.array([lo2, lo3]) + rob.headroom_nm
    hi = np.array([hi2, hi3]) - rob.headroom_nm
    dirs = np.column_stack([np.cos(ANGLES), np.sin(ANGLES)])
    n_tau = n_rate = 0
    for ph in res.phases:
        if ph.trajectory is None:
            continue
        t, q, qd, qdd = ph.trajectory.sample_uniform(1000.0)
        dist = rob.force_margin_n * np.einsum("kxi,dx->kdi", torso.jacobian(q[:, 1:3]), dirs)
        masses = np.linspace(rob.payload_lo_kg, rob.payload_hi_kg, 9) if ph.payload_kg > 0 else [0.0]
        for m in masses:
            key = round(float(m), 9)
            dyn = dyn_cache.setdefault(key, TorsoDynamics(torso, payload_kg=float(m)))
            tau = dyn.inverse_dynamics(q, qd, qdd)[:, 1:]
            total = tau[:, None, :] + dist
            n_tau += int(((total.max(axis=1) > hi + 0.01) | (total.min(axis=1) < lo - 0.01)).any(axis=1).sum())
            if rate is not None:
                r = np.abs(np.diff(tau, axis=0)) / np.diff(t)[:, None]
                n_rate += int((r > rate * 1.001).any(axis=1).sum())
    # between the samples: the proven bounds (torque: interval ends + disturbance; rate if limited)
    n_between_tau = n_between_rate = 0
    for ph in res.phases:
        if ph.trajectory is None:
            continue
        ends = rob.payload_ends_kg if ph.payload_kg > 0 else (0.0,)
        models = [dyn_cache.setdefault(round(float(m), 9), TorsoDynamics(torso, payload_kg=float(m))) for m in ends]
        r_ph = res.task.robustness(ph.payload_kg)
        b = verify_between_samples(ph.trajectory, torso, models, torso.tau_limits_nm, torque_rate_limit_nm_s=rate,
                                   force_margin_n=r_ph.force_margin_n, headroom_nm=r_ph.headroom_nm,
                                   max_per_constraint=10 ** 9)
        n_between_tau += sum(1 for v in b.violations if v.constraint.startswith("tau"))
        n_between_rate += sum(1 for v in b.violations if v.constraint.startswith("rate"))
    return {"torque": n_tau, "rate": n_rate, "between_torque": n_between_tau, "between_rate": n_between_rate}


def run(n: int = 200, rate: float = 2000.0) -> dict:
    torso = Torso.justin()
    rng = np.random.default_rng(0)
    variants = {"nominal": {"robust": False}, "robust": {"torque_rate_limit_nm_s": None},
                "robust_rate": {"torque_rate_limit_nm_s": rate}}
    rows, dyn_cache = [], {}
    for k in range(n):
        p = float(PAYLOADS_KG[k % len(PAYLOADS_KG)])
        d = float(round(rng.uniform(*DISTANCE_RANGE_M), 4))
        row = {"payload_kg": p, "distance_m": d}
        for name, kw in variants.items():
            res = solve_lift(LiftTask(payload_kg=p, object_distance_m=d, seed=k, **kw))
            moving = [ph for ph in res.phases if ph.trajectory is not None]
            per_phase = [ph.retime_timings.get("rate_limited_total_s", ph.retime_timings.get("total_s", 0.0))
                         for ph in moving]
            verify_part = [ph.retime_timings.get("verify_s", 0.0) for ph in moving]
            cpu = [ph.retime_timings.get("rate_limited_cpu_s", math.nan) for ph in moving]
            row[name] = {"status": str(res.status), "duration_s": res.duration_s if res.ok else None,
                         "retime_ms_per_phase": 1e3 * float(np.mean(per_phase)) if per_phase else None,
                         "verify_ms_per_phase": 1e3 * float(np.mean(verify_part)) if per_phase else None,
                         "retime_cpu_ms_per_phase": 1e3 * float(np.mean(cpu)) if per_phase else None}
            if res.ok and name != "nominal":
                row[name]["violations"] = _violations(res, torso, rate if name == "robust_rate" else None, dyn_cache)
        rows.append(row)
    out = {"n": n, "rate_limit_nm_s": rate, "rows": rows, "by_payload": {}, "retime_ms": {}, "violations": {},
           "status_counts": {}}
    for name in variants:
        out["retime_ms"][name] = summary([r[name]["retime_ms_per_phase"] for r in rows if r[name]["duration_s"]])
        counts: dict = {}
        for r in rows:
            counts[r[name]["status"]] = counts.get(r[name]["status"], 0) + 1
        out["status_counts"][name] = counts
        if name != "nominal":
            ok = [r for r in rows if r[name]["duration_s"]]
            out["violations"][name] = {"lifts": len(ok),
                                       "torque_samples": sum(r[name]["violations"]["torque"] for r in ok),
                                       "rate_samples": sum(r[name]["violations"]["rate"] for r in ok),
                                       "between_torque_pieces": sum(r[name]["violations"]["between_torque"] for r in ok),
                                       "between_rate_pieces": sum(r[name]["violations"]["between_rate"] for r in ok)}
    out["retime_cpu_ms"] = {"robust_rate": summary([r["robust_rate"]["retime_cpu_ms_per_phase"] for r in rows
                                                    if r["robust_rate"]["duration_s"]])}
    out["verify_ms_in_rate_retime"] = summary([r["robust_rate"]["verify_ms_per_phase"] for r in rows
                                               if r["robust_rate"]["duration_s"]])
    for p in PAYLOADS_KG:
        both = [r for r in rows if r["payload_kg"] == p and all(r[v]["duration_s"] for v in variants)]
        out["by_payload"][f"{p:g}"] = {
            v: summary([100.0 * (r[v]["duration_s"] / r["nominal"]["duration_s"] - 1.0) for r in both])
            for v in ("robust", "robust_rate")}
        out["by_payload"][f"{p:g}"]["rate_vs_robust"] = summary(
            [100.0 * (r["robust_rate"]["duration_s"] / r["robust"]["duration_s"] - 1.0) for r in both])
        out["by_payload"][f"{p:g}"]["n"] = len(both)
    allp = [r for r in rows if all(r[v]["duration_s"] for v in variants)]
    out["cost_pct_median"] = {v: float(np.median([100.0 * (r[v]["duration_s"] / r["nominal"]["duration_s"] - 1.0)
                                                 for r in allp])) for v in ("robust", "robust_rate")}
    out["verdicts"] = verdicts("robust", out)
    for t in targets_of("robust"):
        if t.baseline is not None:
            out["verdicts"][t.name].update(baseline_name=t.baseline.name, baseline_value=t.baseline_value(out))
    out["provenance"] = {"git": provenance.git_state(), "versions": provenance.versions(),
                         "machine": provenance.machine(), "loadavg": provenance.loadavg()}
    return out


def markdown(r: dict) -> str:
    lines = [f"# Robust and torque-rate limited retiming ({r['n']} lifts, rate limit {r['rate_limit_nm_s']:g} N m/s)", "",
             "Durations against the nominal time-optimal (unlimited TOPP-RA) lift of the same task.", "",
             "| payload | n | robust: vs nominal, median / max | robust + rate limit: vs nominal, median / max | "
             "rate limit alone: vs robust, median / max |",
             "| ---: | ---: | ---: | ---: | ---: |"]
    for p, v in r["by_payload"].items():
        if v["n"]:
            lines.append(f"| {p} kg | {v['n']} | {v['robust']['median']:.1f} / {v['robust']['max']:.1f} % | "
                         f"{v['robust_rate']['median']:.1f} / {v['robust_rate']['max']:.1f} % | "
                         f"{v['rate_vs_robust']['median']:.1f} / {v['rate_vs_robust']['max']:.1f} % |")
    lines += ["", "| variant | retime per phase, median / p95 [ms] |", "| --- | ---: |"]
    for name, s in r["retime_ms"].items():
        lines.append(f"| {name} | {s['median']:.2f} / {s['p95']:.2f} |")
    vm, cm = r["verify_ms_in_rate_retime"], r["retime_cpu_ms"]["robust_rate"]
    lines += ["", f"robust_rate: of which the final dense verification: median {vm['median']:.2f} ms / phase; "
                  f"CPU time (process_time) median {cm['median']:.2f} ms / phase; load average at the end "
                  f"{r['provenance']['loadavg']}",
              "", "| variant | lifts | status counts |", "| --- | ---: | --- |"]
    for name, c in r["status_counts"].items():
        lines.append(f"| {name} | {sum(c.values())} | {', '.join(f'{k}: {n}' for k, n in sorted(c.items()))} |")
    lines += ["", "| variant | lifts checked | samples with a torque violation | samples over the rate limit | "
              "pieces whose torque bound leaves a limit | pieces whose rate bound is over |",
              "| --- | ---: | ---: | ---: | ---: | ---: |"]
    for name, v in r["violations"].items():
        lines.append(f"| {name} | {v['lifts']} | {v['torque_samples']} | {v['rate_samples']} | "
                     f"{v['between_torque_pieces']} | {v['between_rate_pieces']} |")
    for name, v in r["verdicts"].items():
        base = f", baseline {v['baseline_name']}: {v['baseline_value']:.3g} {v['unit']}" if v.get("baseline_name") else ""
        lines.append(f"\ntarget {name}: {v['value']:.3g} {v['unit']} (limit {v['limit']:g}{base}): "
                     f"{'PASS' if v['pass'] else 'MISS'}")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m benchmarks robust", description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=200, help="lifts (200)")
    ap.add_argument("--rate", type=float, default=2000.0, help="torque-rate limit [N m/s] (2000)")
    ap.add_argument("--out", type=Path, default=Path("out/bench"), help="output directory (default out/bench)")
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    r = run(args.n, args.rate)
    r["wall_s"] = round(time.perf_counter() - t0, 2)
    publish(args.out, "robust", r, markdown(r))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
