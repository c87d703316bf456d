"""Batch feasibility benchmark: ns per TCP point for ``Workspace.valid`` vs the joint-space truth.

Load case: ``Load.lift(10)`` (upper body + 10 kg, 568 N straight down) at +-230 N m, on points
uniform in the box [-0.65, 0.65]^2 m (seeded). Two margin settings: ``Margins.none()`` (the
paper's static region) and ``Margins()`` (the documented defaults). For each: the first (cold)
call, then the median over ``repeats`` warm calls of ``ws.valid(points)`` and of
``feasibility.joint_truth.joint_space_valid`` in the same process, their ratio, the number of
disagreements (for the margins the truth ignores the clearance margin, so only "analytic valid
but truth invalid" counts as an error), and ``valid_xz`` per call (plain floats, the OMPL path).

    python -m benchmarks feasibility [--out DIR] [--n-points N] [--repeats R] [--seed S]

Writes ``feasibility.json`` and ``feasibility.md`` to DIR (default ``out/bench``). Timings are
wall clock (``time.perf_counter``); the machine is shared, so compare ratios, not absolutes.
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import time
from pathlib import Path

import numpy as np

from feasibility import Load, Margins, Torso, Workspace, parallel
from feasibility.joint_truth import joint_space_valid

TAU_LIMITS_NM = ((-230.0, 230.0), (-230.0, 230.0))
BOX_M = 0.65
PAYLOAD_KG = 10.0
XZ_POINTS = 20_000


def _median_s(fn, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return float(np.median(times))


def run(n_points: int = 1_000_000, repeats: int = 5, seed: int = 0) -> dict:
    """Measure; returns a JSON-ready dict (times in ns per point / us per call, counts)."""
    if n_points < 1 or repeats < 1:
        raise ValueError(f"n_points and repeats must be >= 1, got {n_points}, {repeats}")
    rng = np.random.default_rng(seed)
    points = rng.uniform(-BOX_M, BOX_M, size=(n_points, 2))
    xz = points[: min(XZ_POINTS, n_points)]
    xs, zs = xz[:, 0].tolist(), xz[:, 1].tolist()
    torso, load = Torso.justin(), Load.lift(PAYLOAD_KG)
    cases = {}
    for label, margins in (("static", Margins.none()), ("margins", Margins())):
        ws = Workspace(torso, load, tau_limits_nm=TAU_LIMITS_NM, margins=margins)
        t0 = time.perf_counter()
        ok = ws.valid(points)                                   # cold: may build the cell table
        cold_s = time.perf_counter() - t0
        ws.valid(points)                                        # warm-up
        valid_s = _median_s(lambda: ws.valid(points), repeats)
        truth = joint_space_valid(torso, load, TAU_LIMITS_NM, margins, points)   # warm-up
        truth_s = _median_s(lambda: joint_space_valid(torso, load, TAU_LIMITS_NM, margins, points), repeats)
        check = ws.valid_xz
        xz_ok = [check(x, z) for x, z in zip(xs, zs)]           # warm-up
        xz_s = _median_s(lambda: [check(x, z) for x, z in zip(xs, zs)], repeats)
        cases[label] = {
            "margins": margins.as_dict(),
            "valid_ns_per_point": valid_s / n_points * 1e9,
            "valid_cold_ns_per_point": cold_s / n_points * 1e9,
            "truth_ns_per_point": truth_s / n_points * 1e9,
            "speedup_vs_truth": truth_s / valid_s,
            "valid_fraction": float(ok.mean()),
            "valid_not_truth": int(np.count_nonzero(ok & ~truth)),
            "truth_not_valid": int(np.count_nonzero(truth & ~ok)),
            "valid_xz_us_per_call": xz_s / len(xs) * 1e6,
            "valid_xz_mismatches": int(np.count_nonzero(np.asarray(xz_ok) != ok[: len(xs)])),
            "cell_table_built": ws.cell_table_built,
        }
    return {
        "benchmark": "feasibility",
        "n_points": n_points, "repeats": repeats, "seed": seed,
        "load": load.describe(), "tau_limits_nm": TAU_LIMITS_NM, "box_m": BOX_M,
        "threads": parallel.threads(), "chunk": parallel.chunk_points(),
        "cpu_count": os.cpu_count(), "loadavg_start": list(os.getloadavg()),
        "python": platform.python_version(), "numpy": np.__version__,
        "cases": cases,
    }


def table(result: dict) -> str:
    """Markdown table of ``run``'s result."""
    rows = ["| case | valid [ns/pt] | cold [ns/pt] | truth [ns/pt] | speed-up | valid | "
            "valid!truth | truth!valid | valid_xz [us] | xz mismatches |",
            "| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |"]
    for label, c in result["cases"].items():
        rows.append(f"| {label} | {c['valid_ns_per_point']:.1f} | {c['valid_cold_ns_per_point']:.1f} | "
                    f"{c['truth_ns_per_point']:.1f} | {c['speedup_vs_truth']:.1f}x | {c['valid_fraction']:.4f} | "
                    f"{c['valid_not_truth']} | {c['truth_not_valid']} | {c['valid_xz_us_per_call']:.2f} | "
                    f"{c['valid_xz_mismatches']} |")
    head = (f"Feasibility benchmark: {result['n_points']} points uniform in [-{result['box_m']}, "
            f"{result['box_m']}]^2 m, {result['load']}, +-230 N m, median of {result['repeats']} "
            f"(seed {result['seed']}, {result['threads']} threads, load average at start "
            f"{result['loadavg_start'][0]:.2f}).")
    notes = ("truth!valid counts points the clearance margin removes (the truth ignores it); "
             "valid!truth must be 0. cold = first call (includes building the cell table).")
    return "\n".join([head, "", *rows, "", notes])


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m benchmarks feasibility", description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path("out/bench"), help="output directory (default out/bench)")
    ap.add_argument("--n-points", type=int, default=1_000_000)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    result = run(args.n_points, args.repeats, args.seed)
    md = table(result)
    print(md)
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "feasibility.json").write_text(json.dumps(result, indent=2) + "\n")
    (args.out / "feasibility.md").write_text(md + "\n")
    print(f"wrote {args.out / 'feasibility.json'} and {args.out / 'feasibility.md'}")
    return 0
