"""Dispatcher: ``python -m benchmarks NAME [options]``; ``python -m benchmarks --list``.

Sub-benchmarks are imported lazily by module path, so one benchmark's dependencies (OMPL,
TOPP-RA, Dask) are not needed to run another.
"""
from __future__ import annotations

import importlib
import sys

BENCHMARKS: dict[str, str] = {
    "feasibility": "benchmarks.bench_feasibility",
    "planner": "benchmarks.bench_planner",
    "sweep": "torso_planner.sweep.cli",
    "throughput": "benchmarks.bench_throughput",
    "execution": "benchmarks.bench_execution",
    "capability": "benchmarks.bench_capability",
    "robust": "benchmarks.bench_robust",
    "rate_optimal": "benchmarks.bench_rate_optimal",
    "collision": "benchmarks.bench_collision",
    "scene_lift": "benchmarks.bench_scene_lift",
    "scene_plan": "benchmarks.bench_scene_plan",
    "corner_split": "benchmarks.bench_corner_split",
    "objective": "benchmarks.bench_objective",
    "summary": "benchmarks.summary",
    "commits": "benchmarks.bench_commits",
    "startup": "benchmarks.bench_startup",
}
ALL = ("feasibility", "planner", "throughput", "execution", "capability", "collision", "scene_lift", "scene_plan",
       "summary")
"""What ``python -m benchmarks all [--out DIR]`` runs, in order."""


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or argv[0] in ("-h", "--help", "--list"):
        print("usage: python -m benchmarks NAME [options]   (NAME --help for its options)")
        print("benchmarks: " + ", ".join(sorted(BENCHMARKS)) + ", all (" + ", ".join(ALL) + ")")
        return 0 if argv else 2
    name, rest = argv[0], argv[1:]
    if name == "all":
        codes = [int(importlib.import_module(BENCHMARKS[n]).main(list(rest)) or 0) for n in ALL]
        return max(codes)
    if name not in BENCHMARKS:
        print(f"unknown benchmark {name!r}; choices: {', '.join(sorted(BENCHMARKS))}", file=sys.stderr)
        return 2
    module = importlib.import_module(BENCHMARKS[name])
    return int(module.main(rest) or 0)


if __name__ == "__main__":
    sys.exit(main())
