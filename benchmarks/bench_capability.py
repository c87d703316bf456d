"""Capability-map benchmark: the certified map at 1 mm over 0-1.1 m for the three default settings.

Prints and writes (``--out``) the wall time of the map (``capability_map``) with 1 and 2 worker
processes and with the default (the usable CPUs), the split into the grid lower bound and the
certification, and the baseline of the same run: bisection on the payload with the certified grasp
test at every distance (the direct method), timed on a sample of distances and extrapolated to the
whole map. Then the command itself, ``torso capability`` with its default flags (every usable CPU)
beside ``--jobs 1``, in the same run: the map and the map with its planned confirmations (the
``map_s`` / ``total_s`` the command reports), the command's wall and CPU time (imports and figures
included), and whether both wrote the same files (they must).

    python -m benchmarks capability [--out out/bench] [--sample 40] [--no-cli]
"""
from __future__ import annotations

import argparse
import filecmp
import json
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from torso_planner.model.load import Load
from torso_planner.model.torso import Torso
from torso_planner.workspace.workspace import Workspace
from torso_planner.tasks.capability import DEFAULT_SETTINGS, capability_map
from torso_planner.tasks.grasp import ReachModel, grasp_exists
from torso_planner.cli.capability import usable_cpus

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


def _cpu_s() -> float:
    """CPU seconds of this process and its finished children (the map's worker processes)."""
    a, b = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return a.ru_utime + a.ru_stime + b.ru_utime + b.ru_stime


def _cli(out_dir: Path, jobs: int | None) -> dict:
    """``torso capability --out OUT_DIR`` with its default flags (``jobs`` None) or ``--jobs N``: the map and
    total seconds it reports, its wall and CPU seconds as a command."""
    cmd = [sys.executable, "-m", "torso_planner.cli", "capability", "--out", str(out_dir)]
    cmd += [] if jobs is None else ["--jobs", str(jobs)]
    r0, t0 = resource.getrusage(resource.RUSAGE_CHILDREN), time.perf_counter()
    subprocess.run(cmd, check=True, capture_output=True, text=True)
    wall, r1 = time.perf_counter() - t0, resource.getrusage(resource.RUSAGE_CHILDREN)
    summary = json.loads((out_dir / "capability.json").read_text())
    return {"jobs": usable_cpus() if jobs is None else jobs, "map_s": summary["map_s"], "total_s": summary["total_s"],
            "command_wall_s": round(wall, 3),
            "command_cpu_s": round(r1.ru_utime + r1.ru_stime - r0.ru_utime - r0.ru_stime, 3)}


def _same_outputs(a: Path, b: Path) -> bool:
    """The two runs wrote the same capability.csv and the same capability.json but for timings and paths."""
    def strip(p: Path) -> dict:
        d = json.loads((p / "capability.json").read_text())
        return {k: v for k, v in d.items() if k not in ("map_s", "total_s", "files")}
    return filecmp.cmp(a / "capability.csv", b / "capability.csv", shallow=False) and strip(a) == strip(b)


def run(sample: int = 40, cli: bool = True) -> dict:
    default_jobs = usable_cpus()
    out = {"distances": int(DISTANCES_M.size), "settings": [s.name for s in DEFAULT_SETTINGS], "map_wall_s": {},
           "jobs_default": default_jobs}
    out["map_cpu_s"] = {}
    for jobs in (1, 2, default_jobs) if default_jobs != 2 else (1, 2):
        c0, t0 = _cpu_s(), time.perf_counter()
        curves = capability_map(DEFAULT_SETTINGS, DISTANCES_M, jobs=jobs)
        out["map_wall_s"][f"jobs_{jobs}"] = round(time.perf_counter() - t0, 3)
        out["map_cpu_s"][f"jobs_{jobs}"] = round(_cpu_s() - c0, 3)
        if jobs == 1:
            out["split_s"] = {c.setting.name: {k: round(float(v), 3) for k, v in c.timings.items()} for c in curves}
            out["max_payload_kg"] = {c.setting.name: (None if not np.isfinite(c.payload_kg).any()
                                                      else round(float(np.nanmax(c.payload_kg)), 3)) for c in curves}
    out["map_wall_s"]["default"] = out["map_wall_s"][f"jobs_{default_jobs}"]
    out["map_cpu_s"]["default"] = out["map_cpu_s"][f"jobs_{default_jobs}"]
    if cli:
        with tempfile.TemporaryDirectory(prefix="bench-capability-") as tmp:
            a, b = Path(tmp) / "default", Path(tmp) / "jobs_1"
            out["cli"] = {"default": _cli(a, None), "jobs_1": _cli(b, 1)}
            out["cli"]["same_outputs"] = _same_outputs(a, b)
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
             f"| map, 1 worker (wall; CPU) | {r['map_wall_s']['jobs_1']:.2f} s; {r['map_cpu_s']['jobs_1']:.2f} s |",
             f"| map, 2 workers (wall; CPU) | {r['map_wall_s']['jobs_2']:.2f} s; {r['map_cpu_s']['jobs_2']:.2f} s |",
             f"| map, default ({r['jobs_default']} workers: the usable CPUs) | {r['map_wall_s']['default']:.2f} s |",
             f"| baseline: bisection with the certified test (estimated from a sample) | {r['bisection_estimate_s']:.1f} s |"]
    if "cli" in r:
        for key, label in (("default", "default flags"), ("jobs_1", "--jobs 1")):
            c = r["cli"][key]
            lines.append(f"| `torso capability`, {label} ({c['jobs']} jobs): map / with the confirmations / command "
                         f"(wall; CPU) | {c['map_s']:.2f} / {c['total_s']:.2f} / {c['command_wall_s']:.2f} s; "
                         f"{c['command_cpu_s']:.2f} s |")
        lines.append(f"| same outputs, default flags and --jobs 1 | {r['cli']['same_outputs']} |")
    for name, v in r["verdicts"].items():
        lines.append(f"| target {name} ({v['limit']:g} {v['unit']}) | {'PASS' if v['pass'] else 'MISS'} |")
    lines.append(f"\nload average at the end {r['provenance']['loadavg']}")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m benchmarks capability", description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path("out/bench"), help="output directory (default out/bench)")
    ap.add_argument("--sample", type=int, default=40, help="distances timed for the bisection baseline (40)")
    ap.add_argument("--no-cli", action="store_true", help="skip the two `torso capability` runs")
    args = ap.parse_args(argv)
    r = run(args.sample, cli=not args.no_cli)
    publish(args.out, "capability", r, markdown(r))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
