"""Batch feasibility benchmark: ``Workspace.valid`` per call and per point vs the joint-space truth.

Load case: ``Load.lift(10)`` (upper body + 10 kg, 568 N straight down) at +-230 N m, on points
uniform in the box [-0.65, 0.65]^2 m (seeded). Two margin settings: ``Margins.none()`` (the
paper's static region) and ``Margins()`` (the documented defaults). For each, in the same process:

* ``sizes``: for batches of 1 (a single (2,) point), 10, ..., 10^6 points, the time of the
  *first* call on a fresh Workspace (no warm-up: a new Workspace for every repetition), the median
  of warm calls on one Workspace, and the joint-space truth (``torso_planner.workspace.joint_truth``) on the
  same points -- per call [us] and per point [ns];
* the 10^6-point figures of the summary (``valid_ns_per_point``, ``truth_ns_per_point``,
  ``speedup_vs_truth``), disagreements with the truth (the truth ignores the clearance margin, so
  only "analytic valid but truth invalid" counts as an error) and with the numpy reference;
* the numpy path (``compiled.backend("numpy")``: what runs without numba -- chunked numpy with
  the cell table past 2^19 points, the per-point test up to 16 points) at 10^3 and 10^6 points;
* ``valid_xz`` per call (plain floats, the OMPL path).

The process-level start-up of the compiled kernel (importing numba, loading or compiling the
kernels) is measured once and reported apart (``kernel_start_s``).

    python -m benchmarks feasibility [--out DIR] [--n-points N] [--repeats R] [--seed S] [--quick]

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

from torso_planner.model.load import Load
from torso_planner.model.margins import Margins
from torso_planner.model.torso import Torso
from torso_planner.workspace.workspace import Workspace
from torso_planner.workspace import compiled, parallel
from torso_planner.workspace.joint_truth import joint_space_valid

from benchmarks.targets import target

TAU_LIMITS_NM = ((-230.0, 230.0), (-230.0, 230.0))
BOX_M = 0.65
PAYLOAD_KG = 10.0
XZ_POINTS = 20_000
SIZES = (1, 10, 100, 1_000, 10_000, 100_000, 1_000_000)
SMALL_BATCH_FIGURES = ("fixed_cost_us", "worst_ns_per_point_from_1000", "ns_per_point_1e6")
"""The figures of ``cases.<case>.small_batch_targets`` and their targets in ``benchmarks.targets``."""
_TARGET_OF = {"fixed_cost_us": "fixed_cost_us", "worst_ns_per_point_from_1000": "first_call_ns_from_1000",
              "ns_per_point_1e6": "first_call_ns_1e6"}


def _median_s(fn, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return float(np.median(times))


def _first_call_s(make_ws, pts, repeats: int) -> float:
    """Median over ``repeats`` fresh Workspaces of the time of their first ``valid`` call."""
    times = []
    for _ in range(repeats):
        ws = make_ws()
        t0 = time.perf_counter()
        ws.valid(pts)
        times.append(time.perf_counter() - t0)
    return float(np.median(times))


def _repeats_for(n: int, repeats: int) -> int:
    return max(repeats, min(400, 200_000 // n))


def _sizes(make_ws, torso, load, margins, points, sizes, repeats) -> dict:
    out = {}
    for n in sizes:
        pts = points[0] if n == 1 else points[:n]
        r = _repeats_for(n, repeats)
        first = _first_call_s(make_ws, pts, r)
        ws = make_ws()
        warm = _median_s(lambda: ws.valid(pts), r)
        tr = max(3, min(r, 50))
        truth = _median_s(lambda: joint_space_valid(torso, load, TAU_LIMITS_NM, margins, pts), tr)
        out[str(n)] = {"first_us": first * 1e6, "warm_us": warm * 1e6, "truth_us": truth * 1e6,
                       "first_ns_per_point": first / n * 1e9, "warm_ns_per_point": warm / n * 1e9,
                       "truth_ns_per_point": truth / n * 1e9}
    return out


def _judge(sizes: dict, case: str) -> dict:
    """The issue's small-batch figures on first calls, each with its verdict (``benchmarks.targets``)."""
    big = [v["first_ns_per_point"] for k, v in sizes.items() if int(k) >= 1000]
    figures = {"fixed_cost_us": sizes["1"]["first_us"] if "1" in sizes else float("nan"),
               "worst_ns_per_point_from_1000": max(big) if big else float("nan"),
               "ns_per_point_1e6": sizes.get("1000000", {}).get("first_ns_per_point", float("nan"))}
    out = dict(figures)
    for key, value in figures.items():
        t = target(f"{_TARGET_OF[key]}_{case}")
        out[f"{key}_target"] = f"{t.comparison} {t.limit:g} {t.unit}"
        out[f"{key}_pass"] = t.passes(value)
    return out


def run(n_points: int = 1_000_000, repeats: int = 5, seed: int = 0, sizes=SIZES) -> dict:
    """Measure; returns a JSON-ready dict (times in ns per point / us per call, counts)."""
    if n_points < 1 or repeats < 1:
        raise ValueError(f"n_points and repeats must be >= 1, got {n_points}, {repeats}")
    sizes = tuple(n for n in sizes if n <= n_points)
    rng = np.random.default_rng(seed)
    points = rng.uniform(-BOX_M, BOX_M, size=(n_points, 2))
    xz = points[: min(XZ_POINTS, n_points)]
    xs, zs = xz[:, 0].tolist(), xz[:, 1].tolist()
    torso, load = Torso.justin(), Load.lift(PAYLOAD_KG)
    t0 = time.perf_counter()
    backend = "compiled" if compiled.available() else "numpy"
    Workspace(torso, load).valid(points[:2])                   # loads (or compiles) the kernels once
    kernel_start_s = time.perf_counter() - t0
    cases = {}
    for label, margins in (("static", Margins.none()), ("margins", Margins())):
        def make_ws():
            return Workspace(torso, load, tau_limits_nm=TAU_LIMITS_NM, margins=margins)

        ws = make_ws()
        t0 = time.perf_counter()
        ok = ws.valid(points)                                   # cold: the first call on this Workspace
        cold_s = time.perf_counter() - t0
        valid_s = _median_s(lambda: ws.valid(points), repeats)
        truth = joint_space_valid(torso, load, TAU_LIMITS_NM, margins, points)   # warm-up
        truth_s = _median_s(lambda: joint_space_valid(torso, load, TAU_LIMITS_NM, margins, points), repeats)
        reference = ws.valid_reference(points)
        with compiled.backend("numpy"):                         # the numpy path (without numba)
            np_ws = make_ws()
            np_small = points[:1000]
            np_small_s = _first_call_s(make_ws, np_small, _repeats_for(1000, repeats))
            np_cold_s = _median_s(lambda: make_ws().valid(points), 1)
            for _ in range(2):
                np_ws.valid(points)                             # past the cell table's threshold
            np_warm_s = _median_s(lambda: np_ws.valid(points), repeats)
        check = ws.valid_xz
        xz_ok = [check(x, z) for x, z in zip(xs, zs)]           # warm-up
        xz_s = _median_s(lambda: [check(x, z) for x, z in zip(xs, zs)], repeats)
        by_size = _sizes(make_ws, torso, load, margins, points, sizes, repeats)
        cases[label] = {
            "margins": margins.as_dict(),
            "valid_ns_per_point": valid_s / n_points * 1e9,
            "valid_cold_ns_per_point": cold_s / n_points * 1e9,
            "truth_ns_per_point": truth_s / n_points * 1e9,
            "speedup_vs_truth": truth_s / valid_s,
            "valid_fraction": float(ok.mean()),
            "valid_not_truth": int(np.count_nonzero(ok & ~truth)),
            "truth_not_valid": int(np.count_nonzero(truth & ~ok)),
            "valid_not_reference": int(np.count_nonzero(ok != reference)),
            "valid_xz_us_per_call": xz_s / len(xs) * 1e6,
            "valid_xz_mismatches": int(np.count_nonzero(np.asarray(xz_ok) != ok[: len(xs)])),
            "numpy_path": {"first_1000_ns_per_point": np_small_s / 1000 * 1e9,
                           "cold_ns_per_point": np_cold_s / n_points * 1e9,
                           "warm_ns_per_point": np_warm_s / n_points * 1e9},
            "sizes": by_size,
            "small_batch_targets": _judge(by_size, label),
        }
    return {
        "benchmark": "feasibility",
        "n_points": n_points, "repeats": repeats, "seed": seed,
        "load": load.describe(), "tau_limits_nm": TAU_LIMITS_NM, "box_m": BOX_M,
        "backend": backend, "kernel_start_s": kernel_start_s,
        "threads": parallel.threads(), "chunk": parallel.chunk_points(),
        "cpu_count": os.cpu_count(), "loadavg_start": list(os.getloadavg()),
        "python": platform.python_version(), "numpy": np.__version__, "numba": _numba_version(),
        "cases": cases,
    }


def _numba_version() -> str | None:
    try:
        import numba
    except ImportError:
        return None
    return numba.__version__


def table(result: dict) -> str:
    """Markdown tables of ``run``'s result."""
    rows = ["| case | valid [ns/pt] | cold [ns/pt] | truth [ns/pt] | speed-up | valid | "
            "valid!truth | truth!valid | valid!reference | valid_xz [us] | xz mismatches | numpy path warm / cold [ns/pt] |",
            "| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |"]
    for label, c in result["cases"].items():
        npp = c["numpy_path"]
        rows.append(f"| {label} | {c['valid_ns_per_point']:.1f} | {c['valid_cold_ns_per_point']:.1f} | "
                    f"{c['truth_ns_per_point']:.1f} | {c['speedup_vs_truth']:.1f}x | {c['valid_fraction']:.4f} | "
                    f"{c['valid_not_truth']} | {c['truth_not_valid']} | {c['valid_not_reference']} | "
                    f"{c['valid_xz_us_per_call']:.2f} | {c['valid_xz_mismatches']} | "
                    f"{npp['warm_ns_per_point']:.1f} / {npp['cold_ns_per_point']:.1f} |")
    size_rows = ["| case | points | first call [us] | first [ns/pt] | warm [ns/pt] | truth [us] | truth [ns/pt] |",
                 "| --- | ---: | ---: | ---: | ---: | ---: | ---: |"]
    verdicts = []
    for label, c in result["cases"].items():
        for n, s in c["sizes"].items():
            size_rows.append(f"| {label} | {int(n):,} | {s['first_us']:.1f} | {s['first_ns_per_point']:.1f} | "
                             f"{s['warm_ns_per_point']:.1f} | {s['truth_us']:.1f} | {s['truth_ns_per_point']:.1f} |")
        j = c["small_batch_targets"]
        ok = {True: "PASS", False: "MISS", None: "no verdict"}
        verdicts.append(
            f"- {label}: fixed cost {j['fixed_cost_us']:.2f} us ({j['fixed_cost_us_target']}: "
            f"{ok[j['fixed_cost_us_pass']]}); worst from 1000 points {j['worst_ns_per_point_from_1000']:.1f} ns/pt "
            f"({j['worst_ns_per_point_from_1000_target']}: {ok[j['worst_ns_per_point_from_1000_pass']]}); at 1e6 "
            f"{j['ns_per_point_1e6']:.1f} ns/pt ({j['ns_per_point_1e6_target']}: {ok[j['ns_per_point_1e6_pass']]}); "
            f"numpy path, first call at 1000 points {c['numpy_path']['first_1000_ns_per_point']:.0f} ns/pt")
    head = (f"Feasibility benchmark: {result['n_points']} points uniform in [-{result['box_m']}, "
            f"{result['box_m']}]^2 m, {result['load']}, +-230 N m, median of {result['repeats']} "
            f"(seed {result['seed']}, backend {result['backend']}, {result['threads']} threads, load average at start "
            f"{result['loadavg_start'][0]:.2f}; kernel start-up in this process {result['kernel_start_s']:.2f} s).")
    notes = ("truth!valid counts points the clearance margin removes (the truth ignores it); "
             "valid!truth and valid!reference must be 0. cold = first call on a fresh Workspace. "
             "first call = median over fresh Workspaces (no warm-up); the truth runs on the same points.")
    return "\n".join([head, "", *rows, "", *size_rows, "", "Small-batch targets (first calls):", *verdicts, "", notes])


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m benchmarks feasibility", description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path("out/bench"), help="output directory (default out/bench)")
    ap.add_argument("--n-points", type=int, default=1_000_000)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--quick", action="store_true", help="sizes up to 10^4 points only (a smoke run)")
    args = ap.parse_args(argv)
    n = min(args.n_points, 10_000) if args.quick else args.n_points
    result = run(n, args.repeats, args.seed)
    md = table(result)
    print(md)
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "feasibility.json").write_text(json.dumps(result, indent=2) + "\n")
    (args.out / "feasibility.md").write_text(md + "\n")
    print(f"wrote {args.out / 'feasibility.json'} and {args.out / 'feasibility.md'}")
    return 0
