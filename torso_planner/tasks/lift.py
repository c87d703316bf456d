"""The lift-from-floor task: stand -> approach (upper body only) -> grasp (the load ramps on) -> lift.

Building a task (``LiftTask``, serializable to JSON/TOML-like dicts) is separate from solving it
(``solve_lift``). Each phase is planned in TCP space with OMPL against the workspace of its load
case, mapped to joints by the unique IK, re-checked as a spline, retimed rest-to-rest by TOPP-RA
with the Pinocchio torques of its load, and verified densely (>= 1 kHz). The grasp is a dwell at
rest while holding the payload. A trajectory that fails verification is never returned as ok.
"""
from __future__ import annotations

import logging
import math
import time

import numpy as np

from torso_planner.plan.joint_path import tcp_to_joint_path
from torso_planner.plan.tcp_plan import plan_tcp_path
from torso_planner.status import Status
from torso_planner.tasks.grasp import choose_grasp
from torso_planner.tasks.lift_result import LiftResult, fail_result, sum_timings
from torso_planner.tasks.lift_task import LiftTask, task_models, task_phases, with_overrides
from torso_planner.tasks.phase import PhaseResult
from torso_planner.tasks.phase_list import Dwell, Motion, finish_phases, run_phases
from torso_planner.tasks.scene_lift import solve_scene_lift
from torso_planner.verify.phase_loads import lift_phase_loads
from torso_planner.workspace import cache as models

__all__ = ["LiftTask", "LiftResult", "solve_lift", "task_models", "task_phases", "with_overrides"]

log = logging.getLogger(__name__)


def solve_lift(task: LiftTask, *, export_rate_hz: float = 1000.0) -> LiftResult:
    """Solve a lift task; never raises for expected failures (see ``LiftResult.status``)."""
    if task.scene is not None:
        return solve_scene_lift(task, export_rate_hz=export_rate_hz)
    t0 = time.perf_counter()
    timings: dict = {}
    torso, margins, tau_limits, (rob_a, rob_l), (ws_a, ws_l) = task_models(task)
    lo, hi = torso.q1_range_rad
    az = _azimuth_in_range(math.radians(task.object_azimuth_deg), lo, hi)
    if az is None:
        return fail_result(Status.GOAL_UNREACHABLE, f"object azimuth {task.object_azimuth_deg:g} deg (mod 360) is outside "
                     f"the q1 range [{math.degrees(lo):g}, {math.degrees(hi):g}] deg", task, None, [], timings, t0)
    stand_q = np.radians(task.stand_pose_deg)
    stand = torso.fk(stand_q)
    for ws, case in ((ws_a, "approach"), (ws_l, "lift")):
        if not ws.valid(stand):
            return fail_result(Status.START_INVALID, f"start is infeasible for the {case} load case: {ws.explain(stand).message}",
                         task, None, [], timings, t0)

    tg = time.perf_counter()
    grasp = choose_grasp(task.reach_model, task.object_distance_m, ws_a, ws_l)
    timings["grasp_s"] = time.perf_counter() - tg
    if not grasp.feasible:
        reason = grasp.reason
        if rob_l.payload_hi_kg > task.payload_kg:
            reason += (f"; the lift case must hold for every payload of the interval {rob_l.payload_lo_kg:g}-"
                       f"{rob_l.payload_hi_kg:g} kg around the nominal {task.payload_kg:g} kg "
                       f"(--payload-tolerance-kg, --robust none)")
        return fail_result(Status.GOAL_UNREACHABLE, reason, task, grasp, [], timings, t0)

    dyn_a = models.dynamics(torso, 0.0)
    dyn_l_ends = tuple(models.dynamics(torso, m) for m in rob_l.payload_ends_kg)
    listed = [planned_motion("approach", ws_a, dyn_a, stand, grasp.tcp, (0.0, az), task, 0.0, rob_a),
              Dwell("grasp", task.payload_kg, dyn_l_ends, rob_l, task.grasp_dwell_s, (dyn_a, dyn_l_ends[-1])),
              planned_motion("lift", ws_l, dyn_l_ends, grasp.tcp, stand, (az, az), task, task.payload_kg, rob_l)]
    phases = run_phases(listed[:1] if isinstance(listed[0], PhaseResult) else listed, torso, task)
    if phases[-1].status is not Status.OK:
        return fail_result(phases[-1].status, phases[-1].reason, task, grasp, phases, sum_timings(timings, phases), t0)
    # the exported table is checked by the same code as `torso check` (coupling q4, FK of the TCP
    # columns, payload per phase, sampling, rest at the ends, recomputed torques, q/dq/ddq consistency)
    kw = rob_l.check_kwargs(task.payload_kg)
    fin = finish_phases(phases, torso, task, lift_phase_loads(task_phases(task), task.payload_kg,
                                                              kw["payload_tolerance_kg"]), export_rate_hz, robust_kwargs=kw)
    timings = dict(sum_timings(timings, phases), **fin.timings)
    if fin.status is not Status.OK:
        return fail_result(fin.status, fin.reason, task, grasp, phases, timings, t0)
    peak = tuple(float(max(p.verify.tau_ratios[i] for p in phases)) for i in range(2))
    timings["total_s"] = time.perf_counter() - t0
    return LiftResult(Status.OK, "", task, grasp, tuple(phases), fin.table, timings, peak)


def planned_motion(name, ws, dyn, start, goal, q1_rad, task, payload_kg, robust):
    """The ``Motion`` of a phase of the lift from the floor planned in (x, z) with ``ws`` from ``start``
    to ``goal`` (q1 from ``q1_rad[0]`` to ``q1_rad[1]`` along the path), or its failed ``PhaseResult``."""
    plan = plan_tcp_path(ws, start, goal, planner=task.planner, seed=task.seed, time_limit_s=task.time_limit_s,
                         measure_clearance=False, allow_direct=task.allow_direct)
    base = dict(name=name, payload_kg=payload_kg, plan_timings=dict(plan.timings),
                n_validity_checks=plan.n_validity_checks, planner_direct=bool(plan.direct))
    if plan.status is not Status.OK:
        return PhaseResult(status=plan.status, reason=f"{name}: {plan.reason}", **base)
    jp = tcp_to_joint_path(ws.torso, plan.path, q1_start_rad=q1_rad[0], q1_end_rad=q1_rad[1])
    return Motion(name, payload_kg, plan.path, jp, ws, robust, dyn, base)


def _azimuth_in_range(az_rad: float, lo: float, hi: float) -> float | None:
    """The q1 angle equivalent to ``az_rad`` (mod 2 pi) inside [lo, hi] closest to 0, or None."""
    cands = [az_rad + 2.0 * math.pi * k for k in range(-3, 4)]
    ok = [a for a in cands if lo <= a <= hi]
    return min(ok, key=abs) if ok else None


