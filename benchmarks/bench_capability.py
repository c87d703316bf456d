"""Capability-map benchmark: the certified map at 1 mm over 0-1.1 m for the three default settings.

Prints and writes (``--out``) the wall time with 1 and 2 worker processes, the split into the
grid lower bound and the certification, and the baseline of the same run: bisection on the payload
with the certified grasp test at every distance (the direct method), timed on a sample of
distances and extrapolated to the whole map.

    python -m benchmarks capability [--out out/bench] [--sample 40]
"""
from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from torso_planner.model.load import Load
from torso_planner.model.torso import Torso
from torso_planner.workspace.workspace import Workspace
from torso_planner.tasks.capability import DEFAULT_SETTINGS, capability_map
from torso_planner.tasks.grasp import ReachModel, grasp_exists

from benchmarks import provenance
from benchmarks.report_files import publish
from benchmarks.targets import verdicts

DISTANCES_M = np.round(np.arange(0.0, 1.1 + 1e-9, 0.001), 6)


def _bisection_s(sample: int, tol_kg: float = 0.05) -> float:
    """Seconds per distance of the direct method, averaged over ``sample`` distances and the settings."""
    reach = ReachModel()
    ds = np.linspace(0.1, 1.0, sample)
    t0 = time.perf_counter()
    n = 0
    for s in DEFAULT_SETTINGS:
        torso = s.torso(Torso.justin())
        lim, m = torso.tau_limits_nm, s.margins_obj()
        wa = Workspace(torso, Load.carried(torso), lim, m)
        for d in ds:
            n += 1
            lo, hi = 0.0, 40.0
            if not grasp_exists(reach, d, wa, Workspace(torso, Load.carried(torso, 0.0), lim, m)):
                continue
            while hi - lo > tol_kg:
                mid = 0.5 * (lo + hi)
                ok = grasp_exists(reach, d, wa, Workspace(torso, Load.carried(torso, mid), lim, m))
                lo, hi = (mid, hi) if ok else (lo, mid)
    return (time.perf_counter() - t0) / n


def run(sample: int = 40) -> dict:
    out = {"distances": int(DISTANCES_M.size), "settings": [s.name for s in DEFAULT_SETTINGS], "map_wall_s": {}}
    for jobs in (1, 2):
        t0 = time.perf_counter()
        curves = capability_map(DEFAULT_SETTINGS, DISTANCES_M, jobs=jobs)
        out["map_wall_s"][f"jobs_{jobs}"] = round(time.perf_counter() - t0, 3)
        if jobs == 1:
            out["split_s"] = {c.setting.name: {k: round(float(v), 3) for k, v in c.timings.items()} for c in curves}
            out["max_payload_kg"] = {c.setting.name: (None if not np.isfinite(c.payload_kg).any()
                                                      else round(float(np.nanmax(c.payload_kg)), 3)) for c in curves}
    per = _bisection_s(sample)
    out["bisection_s_per_distance"] = round(per, 5)
    out["bisection_estimate_s"] = round(per * DISTANCES_M.size * len(DEFAULT_SETTINGS), 2)
    out["verdicts"] = verdicts("capability", out)
    out["provenance"] = {"git": provenance.git_state(), "versions": provenance.versions(),
                         "machine": provenance.machine(), "loadavg": provenance.loadavg()}
    return out


def markdown(r: dict) -> str:
    lines = ["# Capability map", "", f"{r['distances']} distances x {len(r['settings'])} settings, certified.", "",
             "| figure | value |", "| --- | ---: |",
             f"| map, 1 worker | {r['map_wall_s']['jobs_1']:.2f} s |",
             f"| map, 2 workers | {r['map_wall_s']['jobs_2']:.2f} s |",
             f"| baseline: bisection with the certified test (estimated from a sample) | {r['bisection_estimate_s']:.1f} s |"]
    for name, v in r["verdicts"].items():
        lines.append(f"| target {name} ({v['limit']:g} {v['unit']}) | {'PASS' if v['pass'] else 'MISS'} |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m benchmarks capability", description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path("out/bench"), help="output directory (default out/bench)")
    ap.add_argument("--sample", type=int, default=40, help="distances timed for the bisection baseline (40)")
    args = ap.parse_args(argv)
    r = run(args.sample)
    publish(args.out, "capability", r, markdown(r))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
