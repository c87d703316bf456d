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
* ``valid_xz`` per call (plain floats, the OMPL path);
* ``small_calls``: warm calls on one Workspace with a (2,) point and (1, 2), (10, 2) arrays [us per call,
  the fastest of 7 timings of 20,000 calls], beside two baselines of the same run: input validation alone (``validate.as_points`` on the same
  inputs, what every call paid before the kernels checked the values themselves) and ``valid_xz``.

``bandwidth`` is the memory-bandwidth bound of the 10^6-point figure, measured in the same run: a
numpy sum and a numpy copy of the same bytes (16 MB of points) [ns per point].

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
from torso_planner.validate import as_points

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


SMALL_CALLS = {"2": (2,), "1x2": (1, 2), "10x2": (10, 2)}
"""The inputs of ``small_calls``: a (2,) point and (1, 2), (10, 2) arrays (the first rows of the points)."""
CALLS_PER_TIMING = 20_000


def _per_call_us(fn, repeats: int) -> float:
    """The fastest of ``max(repeats, 7)`` timings of ``CALLS_PER_TIMING`` calls of ``fn`` [us per call] (as
    ``timeit`` reports: on a shared machine the other timings measure the other processes)."""
    times = []
    for _ in range(max(repeats, 7)):
        t0 = time.perf_counter()
        for _ in range(CALLS_PER_TIMING):
            fn()
        times.append(time.perf_counter() - t0)
    return min(times) / CALLS_PER_TIMING * 1e6


def _small_calls(ws: Workspace, points: np.ndarray, repeats: int) -> dict:
    """Warm ``Workspace.valid`` per call on each ``SMALL_CALLS`` input, with the baselines of the same run."""
    out = {}
    for key, shape in SMALL_CALLS.items():
        pts = np.ascontiguousarray(points[:shape[0]] if len(shape) == 2 else points[0])
        ws.valid(pts)
        out[key] = {"us_per_call": _per_call_us(lambda: ws.valid(pts), repeats),
                    "as_points_us": _per_call_us(lambda: as_points(pts), repeats)}
    x, z = float(points[0, 0]), float(points[0, 1])
    out["worst_us"] = max(out[k]["us_per_call"] for k in SMALL_CALLS)
    out["as_points_us"] = max(out[k]["as_points_us"] for k in SMALL_CALLS)
    out["valid_xz_us"] = _per_call_us(lambda: ws.valid_xz(x, z), repeats)
    return out


def _bandwidth(points: np.ndarray, repeats: int) -> dict:
    """The memory-bandwidth bound of a pass over ``points``: numpy sum and copy of the same bytes [ns per point]."""
    n = points.shape[0]
    return {"sum_ns_per_point": _median_s(points.sum, repeats) / n * 1e9,
            "copy_ns_per_point": _median_s(points.copy, repeats) / n * 1e9, "bytes": int(points.nbytes)}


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
        small = _small_calls(ws, points, repeats)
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
            "small_calls": small,
        }
    return {
        "benchmark": "feasibility",
        "n_points": n_points, "repeats": repeats, "seed": seed,
        "load": load.describe(), "tau_limits_nm": TAU_LIMITS_NM, "box_m": BOX_M,
        "backend": backend, "kernel_start_s": kernel_start_s,
        "threads": parallel.threads(), "chunk": parallel.chunk_points(),
        "cpu_count": os.cpu_count(), "loadavg_start": list(os.getloadavg()),
        "bandwidth": _bandwidth(points, max(repeats, 5)),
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
    return "\n".join([head, "", *rows, "", *size_rows, "", "Small-batch targets (first calls):", *verdicts, "",
                      *_small_call_lines(result), "", notes])


def _statement(value: float, *names: str) -> str:
    """"<= 2 us: PASS" for the first of ``names`` registered in ``benchmarks.targets``, or that none is."""
    for name in names:
        try:
            t = target(name)
        except KeyError:
            continue
        return f"{t.statement()}: {({True: 'PASS', False: 'MISS', None: 'no verdict'})[t.passes(value)]}"
    return "no target registered"


def _small_call_lines(result: dict) -> list[str]:
    """The small-call table (warm calls, with their baselines) and the 10^6-point figure beside the bandwidth bound."""
    bw = result["bandwidth"]
    lines = ["Small calls (warm, one Workspace) [us per call, fastest of 7 x 20,000 calls]; baselines of the same run: input validation alone "
             "(validate.as_points on the same input) and valid_xz on plain floats:", "",
             "| case | (2,) | (1, 2) | (10, 2) | worst | as_points alone (worst) | valid_xz | target |",
             "| --- | ---: | ---: | ---: | ---: | ---: | ---: | --- |"]
    for label, c in result["cases"].items():
        sc = c["small_calls"]
        lines.append(f"| {label} | {sc['2']['us_per_call']:.2f} | {sc['1x2']['us_per_call']:.2f} | "
                     f"{sc['10x2']['us_per_call']:.2f} | {sc['worst_us']:.2f} | {sc['as_points_us']:.2f} | "
                     f"{sc['valid_xz_us']:.2f} | {_statement(sc['worst_us'], f'small_call_us_{label}')} |")
    lines += ["", f"10^6 points: memory-bandwidth bound of the same {bw['bytes'] / 1e6:g} MB, numpy sum "
                  f"{bw['sum_ns_per_point']:.2f} / copy {bw['copy_ns_per_point']:.2f} ns/point; Workspace.valid "
                  + "; ".join(f"{label} {c['valid_ns_per_point']:.2f} ns/point "
                              f"({_statement(c['valid_ns_per_point'], f'valid_ns_1e6_{label}', f'valid_ns_{label}')})"
                              for label, c in result["cases"].items())]
    return lines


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
