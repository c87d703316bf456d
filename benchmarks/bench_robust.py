"""Robust and torque-rate limited retiming: duration cost, retime time and dense brute-force checks.

For seeded random lifts (payload and distance drawn where lifting is possible), each solved three
ways: nominal (``robust=False``), robust (the defaults) and robust with a torque-rate limit.
Prints and writes:

* duration of robust and robust + rate-limited lifts against the nominal one, per payload;
* retime time per motion phase for each variant (with the rate limit: every TOPP-RA attempt, the
  averaging and the dense verification of each attempt);
* violations found by brute force on the returned phases at 1 kHz: 9 payloads across the interval
  x 72 directions of the TCP force bound (torque limits shrunk by the headroom), and the torque
  rate of both ends of the interval (must be 0).

    python -m benchmarks robust [--n 200] [--rate 2000] [--out out/bench]
"""
from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from feasibility import Torso
from feasibility.dynamics import TorsoDynamics
from planner.lift import LiftTask, solve_lift

from . import provenance
from .stats import summary
from .report_files import publish
from .targets import verdicts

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
    return {"torque": n_tau, "rate": n_rate}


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
            row[name] = {"status": str(res.status), "duration_s": res.duration_s if res.ok else None,
                         "retime_ms_per_phase": 1e3 * float(np.mean(per_phase)) if per_phase else None}
            if res.ok and name != "nominal":
                row[name]["violations"] = _violations(res, torso, rate if name == "robust_rate" else None, dyn_cache)
        rows.append(row)
    out = {"n": n, "rate_limit_nm_s": rate, "rows": rows, "by_payload": {}, "retime_ms": {}, "violations": {}}
    for name in variants:
        out["retime_ms"][name] = summary([r[name]["retime_ms_per_phase"] for r in rows if r[name]["duration_s"]])
        if name != "nominal":
            ok = [r for r in rows if r[name]["duration_s"]]
            out["violations"][name] = {"lifts": len(ok),
                                       "torque_samples": sum(r[name]["violations"]["torque"] for r in ok),
                                       "rate_samples": sum(r[name]["violations"]["rate"] for r in ok)}
    for p in PAYLOADS_KG:
        both = [r for r in rows if r["payload_kg"] == p and all(r[v]["duration_s"] for v in variants)]
        out["by_payload"][f"{p:g}"] = {
            v: summary([100.0 * (r[v]["duration_s"] / r["nominal"]["duration_s"] - 1.0) for r in both])
            for v in ("robust", "robust_rate")}
        out["by_payload"][f"{p:g}"]["n"] = len(both)
    allp = [r for r in rows if all(r[v]["duration_s"] for v in variants)]
    out["cost_pct_median"] = {v: float(np.median([100.0 * (r[v]["duration_s"] / r["nominal"]["duration_s"] - 1.0)
                                                 for r in allp])) for v in ("robust", "robust_rate")}
    out["verdicts"] = verdicts("robust", out)
    out["provenance"] = {"git": provenance.git_state(), "versions": provenance.versions(),
                         "machine": provenance.machine(), "loadavg": provenance.loadavg()}
    return out


def markdown(r: dict) -> str:
    lines = [f"# Robust and torque-rate limited retiming ({r['n']} lifts, rate limit {r['rate_limit_nm_s']:g} N m/s)", "",
             "| payload | n | robust: duration vs nominal, median / max | + rate limit: median / max |",
             "| ---: | ---: | ---: | ---: |"]
    for p, v in r["by_payload"].items():
        if v["n"]:
            lines.append(f"| {p} kg | {v['n']} | {v['robust']['median']:.1f} / {v['robust']['max']:.1f} % | "
                         f"{v['robust_rate']['median']:.1f} / {v['robust_rate']['max']:.1f} % |")
    lines += ["", "| variant | retime per phase, median / p95 [ms] |", "| --- | ---: |"]
    for name, s in r["retime_ms"].items():
        lines.append(f"| {name} | {s['median']:.2f} / {s['p95']:.2f} |")
    lines += ["", "| variant | lifts checked | samples with a torque violation | samples over the rate limit |",
              "| --- | ---: | ---: | ---: |"]
    for name, v in r["violations"].items():
        lines.append(f"| {name} | {v['lifts']} | {v['torque_samples']} | {v['rate_samples']} |")
    for name, v in r["verdicts"].items():
        lines.append(f"\ntarget {name}: {v['value']:.3g} {v['unit']} (limit {v['limit']:g}): {'PASS' if v['pass'] else 'MISS'}")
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
