"""Before and after, in one run: the shipped tasks and sweeps on an older commit and on this tree.

``python -m benchmarks commits [--base REF] [--repeats 7] [--sweeps small,scenes-small] [--out DIR]``

The base commit (default ``HEAD~1``) is checked out into a temporary ``git worktree``; both trees run
the same child measurement (``python -c`` with ``PYTHONPATH`` set to the tree, the same interpreter
and installed dependencies), interleaved base / this tree per repeat so that a shared machine's load
hits both alike. Per task (the default lift, 15 kg at 0.4 m, in-bin, under-table, the place-table
pick and place): status, the trajectory's duration [s] and the median wall time of ``solve_lift``
[ms] after a warm-up. Per shipped sweep (``torso bench NAME``): the runs, their success rate and
the mean duration of the successful ones. Printed as a table with the ratios; the verdicts are
that success and durations are unchanged or better and the time per lift at most 5 % worse.
Writes ``commits.json`` and ``commits.md`` to DIR (default ``out/bench``).
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

from benchmarks.report_files import publish
from benchmarks.targets import verdict_lines, verdicts as target_verdicts

ROOT = Path(__file__).resolve().parents[1]
TASKS = {"lift 10 kg at 0.5 m": {}, "lift 15 kg at 0.4 m": {"payload_kg": 15.0, "object_distance_m": 0.4},
         "in-bin": {"scene": "in-bin"}, "under-table": {"scene": "under-table"},
         "place-table pick and place": {"scene": "place-table", "place": "on-table"}}
"""The tasks timed (``LiftTask`` fields; the rest default)."""
CHILD = """
import json, sys, time
from torso_planner.tasks.lift import LiftTask, solve_lift
kw = json.loads(sys.argv[1]); n = int(sys.argv[2])
task = LiftTask(**kw)
r = solve_lift(task)
times = []
for _ in range(n):
    t0 = time.perf_counter(); solve_lift(task); times.append(time.perf_counter() - t0)
print(json.dumps({"status": str(r.status), "duration_s": r.duration_s, "times_s": times}))
"""
CALLS_PER_PROCESS = 3
"""Timed ``solve_lift`` calls per child process (after its warm-up call) and repeat."""
WORSE_TIME = 1.05
"""A lift may take at most this much longer than on the base commit."""


def _tree_env(tree: Path) -> dict:
    env = dict(os.environ, PYTHONPATH=str(tree), NUMBA_CACHE_DIR=str(tree / ".numba-cache"))
    env.pop("PYTHONHASHSEED", None)
    return env


def _measure_task(tree: Path, kw: dict, n: int) -> dict:
    out = subprocess.run([sys.executable, "-c", CHILD, json.dumps(kw), str(n)], env=_tree_env(tree), cwd=tree,
                         capture_output=True, text=True, timeout=1800)
    if out.returncode != 0:
        raise RuntimeError(f"{tree}: {out.stderr[-2000:]}")
    return json.loads(out.stdout.strip().splitlines()[-1])


def _sweep(tree: Path, name: str, work: Path) -> dict:
    """Runs, success rate and mean successful duration of ``torso bench NAME`` in ``tree``."""
    out_dir = work / f"{tree.name}-{name}"
    cmd = [sys.executable, "-m", "torso_planner.cli", "bench", name, "--jobs", "1", "--no-progress", "--no-plots",
           "--out", str(out_dir)]
    p = subprocess.run(cmd, env=_tree_env(tree), cwd=tree, capture_output=True, text=True, timeout=3600)
    runs = [json.loads(line) for line in (out_dir / "runs.jsonl").read_text().splitlines() if line.strip()] \
        if (out_dir / "runs.jsonl").is_file() else []
    ok = [r for r in runs if r.get("success")]
    return {"exit": p.returncode, "runs": len(runs), "success_rate": len(ok) / len(runs) if runs else float("nan"),
            "mean_duration_s": statistics.fmean(r["duration_s"] for r in ok) if ok else float("nan")}


def run(base: str, repeats: int, sweeps: list[str]) -> dict:
    with tempfile.TemporaryDirectory(prefix="bench-commits-") as tmp:
        work = Path(tmp)
        base_tree = work / "base"
        subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "--detach", str(base_tree), base], check=True,
                       capture_output=True, text=True)
        try:
            sha = subprocess.run(["git", "-C", str(base_tree), "rev-parse", "--short", "HEAD"], capture_output=True,
                                 text=True, check=True).stdout.strip()
            trees = {"base": base_tree, "this": ROOT}
            tasks = {}
            for label, kw in TASKS.items():
                res = {k: _measure_task(t, kw, 1) for k, t in trees.items()}       # warm-up and numba caches
                times = {k: [] for k in trees}
                for _ in range(repeats):                                            # interleaved
                    for k, t in trees.items():
                        times[k] += _measure_task(t, kw, CALLS_PER_PROCESS)["times_s"]
                tasks[label] = {k: {"status": res[k]["status"], "duration_s": res[k]["duration_s"],
                                    "median_ms": 1e3 * statistics.median(times[k])} for k in trees}
            sweep = {name: {k: _sweep(t, name, work) for k, t in trees.items()} for name in sweeps}
        finally:
            subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force", str(base_tree)],
                           capture_output=True, text=True)
    return {"base": base, "base_sha": sha, "repeats": repeats, "tasks": tasks, "sweeps": sweep}


def verdicts(res: dict) -> list[str]:
    out = []
    for label, r in res["tasks"].items():
        b, t = r["base"], r["this"]
        same = b["status"] == t["status"] and (t["duration_s"] <= b["duration_s"] * (1 + 1e-9) or b["status"] != "ok")
        fast = t["median_ms"] <= WORSE_TIME * b["median_ms"]
        out.append(f"{'PASS' if same and fast else 'FAIL'} {label}: status {b['status']} -> {t['status']}, duration "
                   f"{b['duration_s']:.4f} -> {t['duration_s']:.4f} s, median {b['median_ms']:.1f} -> "
                   f"{t['median_ms']:.1f} ms (x{t['median_ms'] / b['median_ms']:.3f}; <= x{WORSE_TIME:g} allowed)")
    for name, r in res["sweeps"].items():
        b, t = r["base"], r["this"]
        good = t["runs"] == b["runs"] and t["success_rate"] >= b["success_rate"] and \
            not t["mean_duration_s"] > b["mean_duration_s"] * (1 + 1e-9)
        out.append(f"{'PASS' if good else 'FAIL'} sweep {name}: {b['runs']} -> {t['runs']} runs, success "
                   f"{b['success_rate']:.3f} -> {t['success_rate']:.3f}, mean duration {b['mean_duration_s']:.4f} -> "
                   f"{t['mean_duration_s']:.4f} s")
    return out


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m benchmarks commits", description=__doc__.split("\n\n")[0])
    p.add_argument("--base", default="HEAD~1", help="the commit to compare with (HEAD~1)")
    p.add_argument("--repeats", type=int, default=7, help="timed repeats per task and tree (7)")
    p.add_argument("--sweeps", default="small,scenes-small", help="shipped sweeps to run in both trees ('' for none)")
    p.add_argument("--out", default="out/bench", help="directory of commits.json and commits.md")
    a = p.parse_args(argv)
    res = run(a.base, a.repeats, [s for s in a.sweeps.split(",") if s])
    res["targets"] = target_verdicts("commits", res)
    lines = verdicts(res)
    md = "\n".join([f"# Before / after: {res['base']} ({res['base_sha']}) vs this tree, {res['repeats']} "
                    "interleaved repeats", ""] + [f"- {x}" for x in lines] + [""] + verdict_lines("commits", res))
    publish(Path(a.out), "commits", res, md)
    return 0 if all(x.startswith("PASS") for x in lines) else 1
