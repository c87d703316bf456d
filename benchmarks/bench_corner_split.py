"""Retimed durations of scene lifts with and without ``torso_planner.tasks.corner_split`` (sparse spline or split at corners).

``python -m benchmarks.bench_corner_split [--seeds 5] [--payload 10]``

For each shipped scene (in-bin, under-table, place-table on-table, place-shelf on-shelf,
mobile-base) and seed, ``solve_lift`` runs twice in the same process, interleaved: the baseline
with corner_split disabled (every phase retimed as planned, one smoothing window: the behaviour
before) and the default (a sparser spline or a split at corners where shorter). Prints per scene the median / max task duration
(sum of the phase durations, tasks that both solve) of both, the phase whose duration changed most,
the number of tasks each solves, and the wall-clock medians of ``solve_lift`` (shared machine: timings are
noisy; durations are deterministic). Also the empty-world default lift, which never splits.
"""
from __future__ import annotations

import argparse
import logging
import statistics
import time

import torso_planner.tasks.scene_lift as scene_lift
from torso_planner.tasks.lift import LiftTask, solve_lift

CASES = (("in-bin", None), ("under-table", None), ("place-table", "on-table"), ("place-shelf", "on-shelf"),
         ("mobile-base", None))


def _run(task, split: bool):
    """``solve_lift(task)``; with ``split`` False every scene phase is retimed as planned (one window,
    the planner's waypoints: the behaviour before ``torso_planner.tasks.corner_split``)."""
    saved = scene_lift.retime_split_phase
    if not split:
        scene_lift.retime_split_phase = lambda name, path, jp, clearance, *a, **k: saved(name, path, jp, None, *a, **k)
    try:
        t0 = time.perf_counter()
        r = solve_lift(task)
        wall = time.perf_counter() - t0
    finally:
        scene_lift.retime_split_phase = saved
    return r, wall


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m benchmarks.bench_corner_split", description=__doc__.split("\n\n")[0])
    p.add_argument("--seeds", type=int, default=5, help="seeds 0..N-1 per scene (5)")
    p.add_argument("--payload", type=float, default=10.0, help="payload [kg] (10)")
    a = p.parse_args(argv)
    logging.getLogger("planner").setLevel(logging.ERROR)
    print(f"{'scene':<24} {'seeds':>5} {'whole med/max [s]':>18} {'split med/max [s]':>18} "
          f"{'ok whole/split':>14} {'wall whole/split [ms]':>22}  largest phase change")
    for scene, place in CASES + ((None, None),):
        before, after, wb, wa, diff, change = [], [], [], [], 0, (0.0, "")
        ok0 = ok1 = 0
        for seed in range(a.seeds if scene else 1):
            task = LiftTask(payload_kg=a.payload, seed=seed) if scene is None else \
                LiftTask(scene=scene, place=place, payload_kg=a.payload, seed=seed)
            r0, w0 = _run(task, False)
            r1, w1 = _run(task, True)
            wb.append(w0)
            wa.append(w1)
            diff += int(r0.status is not r1.status)
            ok0, ok1 = ok0 + int(r0.ok), ok1 + int(r1.ok)
            if r0.ok and r1.ok:
                before.append(sum(ph.duration_s for ph in r0.phases))
                after.append(sum(ph.duration_s for ph in r1.phases))
                for x, y in zip(r0.phases, r1.phases):
                    if x.duration_s - y.duration_s > change[0]:
                        change = (x.duration_s - y.duration_s,
                                  f"seed {seed} {x.name}: {x.duration_s:.3f} -> {y.duration_s:.3f} s")
        label = "empty world" if scene is None else scene + (f" ({place})" if place else "")
        fmt = lambda v: f"{statistics.median(v):.3f} / {max(v):.3f}" if v else "-"  # noqa: E731
        print(f"{label:<24} {len(before):>5} {fmt(before):>18} {fmt(after):>18} {f'{ok0}/{ok1}':>14} "
              f"{1e3 * statistics.median(wb):>10.0f} / {1e3 * statistics.median(wa):<9.0f}  {change[1] or 'none'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
