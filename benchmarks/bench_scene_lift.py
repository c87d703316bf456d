"""Lift in a scene end to end: ``torso lift --scene in-bin`` (the target: the median end-to-end lift with a scene).

``python -m benchmarks.bench_scene_lift [--scene in-bin] [--place TARGET] [--repeats 21] [--out DIR]``

Writes ``scene_lift.json`` and ``scene_lift.md`` to DIR (default ``out/bench``). Figures (keys of
the JSON): ``wall_ms.{baseline,scene,scene_export}.{median,p95,...}``, the same under ``cpu_ms``,
``scene_steps_median_ms`` and ``ratio_to_baseline``. The targets are those registered for
``scene_lift`` in ``benchmarks.targets`` (judged on ``solve_lift``, the project's "end to end":
grasp, plans, retiming, verification, the check of the exported table, here also the collision
re-check; the file writing is reported next to it).

Each repeat times, interleaved so that a shared machine's load hits both alike:

- the baseline: the empty-world lift (10 kg at 0.5 m, ``solve_lift(LiftTask())``);
- the lift in the scene: ``solve_lift(LiftTask(scene=...))`` (plan every phase among the obstacles,
  retime, verify densely, check the exported table, collision re-check at every sample);
- the same plus writing trajectory.csv and trajectory.json (``export_result`` without figures: what
  ``torso lift --scene ... --no-figures`` does after parsing its arguments).

Python start-up, imports and the numba kernel's first
compilation are not included (one warm-up call of each first). Prints wall and CPU medians / p95, the per-step medians of the scene lift, its
ratio to the baseline, and the verdicts of the registered targets.
"""
from __future__ import annotations

import argparse
import json
import statistics
import sys
import tempfile

from benchmarks.clock import timed
from benchmarks.report_files import publish
from benchmarks.stats import summary_ms
from benchmarks.targets import targets_of, verdict_lines, verdicts


def _args(argv):
    p = argparse.ArgumentParser(prog="python -m benchmarks.bench_scene_lift", description=__doc__.split("\n\n")[0])
    p.add_argument("--scene", default="in-bin", help="shipped scene name or scene file (in-bin)")
    p.add_argument("--place", default=None, help="place target of the scene (default: lift only)")
    p.add_argument("--repeats", type=int, default=21, help="timed repeats (21)")
    p.add_argument("--json", action="store_true", help="print the figures as one JSON object")
    p.add_argument("--out", default="out/bench", help="directory of scene_lift.json and scene_lift.md (out/bench)")
    return p.parse_args(argv)


def run(scene: str = "in-bin", place: str | None = None, repeats: int = 21) -> dict:
    from torso_planner.tasks.export import export_result
    from torso_planner.tasks.lift import LiftTask, solve_lift
    base_task, task = LiftTask(), LiftTask(scene=scene, place=place)
    for t in (base_task, task):                     # warm-up: caches, compiled kernels
        r = solve_lift(t)
        if not r.ok:
            raise SystemExit(f"bench_scene_lift: the task does not solve: {r.status}: {r.reason}")
    rows = {"baseline": [], "scene": [], "scene_export": []}
    cpu = {"baseline": [], "scene": [], "scene_export": []}
    steps: dict = {}
    with tempfile.TemporaryDirectory() as tmp:
        for _ in range(max(1, int(repeats))):
            b = timed(lambda: solve_lift(base_task))
            s = timed(lambda: solve_lift(task))
            e = timed(lambda: export_result(solve_lift(task), tmp, figures_too=False))
            for k, tt in (("baseline", b), ("scene", s), ("scene_export", e)):
                rows[k].append(tt.wall_s)
                cpu[k].append(tt.cpu_s)
            if not (b.value.ok and s.value.ok):
                raise SystemExit("bench_scene_lift: a repeat did not solve")
            for k, v in s.value.timings.items():
                steps.setdefault(k, []).append(v)
    out = {"scene": task.scene_obj().name, "place": place, "repeats": len(rows["scene"]),
           "wall_ms": {k: summary_ms(v) for k, v in rows.items()},
           "cpu_ms": {k: summary_ms(v) for k, v in cpu.items()},
           "scene_steps_median_ms": {k: statistics.median(v) * 1e3 for k, v in steps.items()}}
    out["ratio_to_baseline"] = out["wall_ms"]["scene"]["median"] / out["wall_ms"]["baseline"]["median"]
    if targets_of("scene_lift"):
        out["targets"] = verdicts("scene_lift", out)
    return out


def markdown(r: dict) -> str:
    lines = [f"# Lift in scene {r['scene']!r}" + (f", placed on {r['place']!r}" if r["place"] else ""), "",
             f"{r['repeats']} repeats, interleaved with the empty-world baseline (shared machine: compare within "
             "the run).", "", "| | wall median [ms] | wall p95 [ms] | CPU median [ms] |", "| --- | ---: | ---: | ---: |"]
    for k, label in (("baseline", "empty world (baseline)"), ("scene", "scene: solve_lift"),
                     ("scene_export", "scene: solve + CSV/JSON")):
        w, c = r["wall_ms"][k], r["cpu_ms"][k]
        lines.append(f"| {label} | {w['median']:.1f} | {w['p95']:.1f} | {c['median']:.1f} |")
    lines += ["", "Scene steps (median ms): " + ", ".join(f"{k[:-2]} {v:.1f}" for k, v in r["scene_steps_median_ms"].items()),
              "", f"Scene / baseline (wall medians): {r['ratio_to_baseline']:.2f}x", ""]
    lines += verdict_lines("scene_lift", r)
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    a = _args(list(sys.argv[1:] if argv is None else argv))
    r = run(a.scene, a.place, a.repeats)
    publish(a.out, "scene_lift", r, markdown(r))      # prints the markdown
    if a.json:
        print(json.dumps(r))
    return 0


if __name__ == "__main__":
    sys.exit(main())
