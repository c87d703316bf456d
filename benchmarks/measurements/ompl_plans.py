"""OMPL on the lift's phase problems: RRTConnect with ``allow_direct=False``.

The lift takes the exact straight segment when it is valid and skips OMPL, so its plan time is
mostly the direct check; this measurement forces OMPL (``plan_tcp_path(..., allow_direct=False)``)
on the same approach and lift problems of every task that found a grasp, with the task's seed and
time limit. One ``Workspace`` pair per load case is reused across tasks.
"""
from __future__ import annotations

import numpy as np

from torso_planner.status import Status
from torso_planner.plan.tcp_plan import plan_tcp_path

from benchmarks.bench_tasks import task_workspaces
from benchmarks.clock import timed
from benchmarks.stats import summary, summary_ms
from benchmarks.measurements.lifts import MOTION_PHASES, lift_phase_plan_ms

PLANNER = "RRTConnect"


def measure_ompl(results: list) -> dict:
    """Plan each successful grasp's approach and lift problem with OMPL; statistics over the solved ones.

    Args:
        results: the ``LiftResult`` of every task (``measure_lifts``).
    """
    cache: dict = {}
    rows = []
    for res in results:
        task = res.task
        if res.grasp is None or not res.grasp.feasible:
            continue
        key = (task.payload_kg, str(task.margins))
        if key not in cache:
            cache[key] = task_workspaces(task)
        torso, ws_a, ws_l = cache[key]
        stand = torso.fk(np.radians(task.stand_q_deg))
        for name, ws, a, b in (("approach", ws_a, stand, res.grasp.tcp), ("lift", ws_l, res.grasp.tcp, stand)):
            plan, wall, cpu = timed(lambda: plan_tcp_path(ws, a, b, planner=PLANNER, seed=task.seed,
                                                          time_limit_s=task.time_limit_s, allow_direct=False,
                                                          measure_clearance=False))   # as the lift calls it
            rows.append({"seed": task.seed, "phase": name, "status": str(plan.status), "direct": plan.direct,
                         "wall_s": wall, "cpu_s": cpu,
                         "timings": dict(plan.timings), "n_validity_checks": plan.n_validity_checks,
                         "n_motion_checks": plan.n_motion_checks,
                         "states": None if plan.path is None else int(plan.path.shape[0]),
                         "post": plan.post})
    ok = [r for r in rows if r["status"] == str(Status.OK)]

    def col(k):
        return [r["timings"][k] for r in ok]
    rate = [r["n_validity_checks"] / r["timings"]["solve_s"] for r in ok if r["timings"]["solve_s"] > 0]
    return {
        "n_problems": len(rows), "n_ok": len(ok),
        "ompl_total_ms": summary_ms(col("total_s")), "ompl_solve_ms": summary_ms(col("solve_s")),
        "ompl_setup_ms": summary_ms(col("setup_s")), "ompl_simplify_ms": summary_ms(col("simplify_s")),
        "ompl_smooth_ms": summary_ms(col("smooth_s")), "ompl_recheck_ms": summary_ms(col("recheck_s")),
        "ompl_metrics_ms": summary_ms(col("metrics_s")),
        "ompl_cpu_ms": summary_ms([r["cpu_s"] for r in ok]),
        "validity_checks": summary([r["n_validity_checks"] for r in ok]),
        "motion_checks": summary([r["n_motion_checks"] for r in ok]),
        "checks_per_s_in_solve": summary(rate),
        "by_phase": {n: summary_ms([r["timings"]["total_s"] for r in ok if r["phase"] == n]) for n in MOTION_PHASES},
        "problems": rows,
    }


def plan_figures(lift: dict, ompl: dict) -> dict:
    """The 2-D plan times side by side [ms]: the lift's phases (direct shortcut) and OMPL forced.

    ``ompl_setup_solve_ms`` is OMPL's setup + solve only (no re-checks, simplification, metrics).
    """
    return {"lift_phase_plan_ms": lift_phase_plan_ms(lift),
            "ompl_total_ms": ompl["ompl_total_ms"], "ompl_solve_ms": ompl["ompl_solve_ms"],
            "ompl_setup_solve_ms": summary_ms([r["timings"]["setup_s"] + r["timings"]["solve_s"]
                                               for r in ompl["problems"] if r["status"] == str(Status.OK)])}
