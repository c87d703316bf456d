"""The lift task in a scene: pick (and place) planned among obstacles, retimed and verified (docs/scenes.md §7).

``solve_scene_lift(task)`` (``solve_lift`` calls it when ``task.scene`` is set):

1. ``torso_planner.tasks.scene_task.plan_scene_task`` plans the motion phases in (q1, x, z) with certified edges
   and maps each to the joint path the retimer follows (q1 per vertex), whose cubic spline it
   certifies to keep half the clearance margin (the lift workspace is that of the payload
   interval's top, like the empty-world lift);
2. every motion phase is re-checked against its load case's workspace, retimed (robust,
   torque-rate limited) and verified densely by ``torso_planner.tasks.phase.retime_phase`` -- a slow planned phase
   retimed again through sparser waypoints or split at its sharp corners (each piece rest to rest
   with its own smoothing window), every replacement spline certified (``torso_planner.tasks.corner_split``) --, with the torques of
   its load: the upper body alone in ``approach`` and ``return``, the payload interval in the held
   phases (``lift-off``, ``lift``, ``carry``, ``set-down``);
3. the dwells: ``grasp`` (after the approach, the payload ramps on over the dwell) and, for a place
   target, ``release`` (after the set-down; the static torques hold with and without the payload,
   the hands opening; the file records the payload until the return starts);
4. the exported table is checked by ``torso check``'s code and re-verified against the scene at
   every sample (``torso_planner.verify.scene_verify``): clearance >= the margin (20 mm), the payload exempt only
   from its support while it stands on it.
"""
from __future__ import annotations

import logging
import time


from torso_planner.plan.objectives import TIME_OPTIMAL_VERTEX_COST_S
from torso_planner.status import Status
from torso_planner.tasks.lift_result import LiftResult, fail_result, sum_timings
from torso_planner.tasks.lift_task import LiftTask, task_models, task_phases
from torso_planner.tasks.phase_list import Dwell, Motion, finish_phases, run_phases
from torso_planner.tasks.scene_task import plan_scene_task
from torso_planner.verify.phase_context import phase_contexts
from torso_planner.verify.phase_loads import lift_phase_loads
from torso_planner.workspace import cache as models
from torso_planner.world.robot_model import RobotCollisionModel

log = logging.getLogger(__name__)

HELD_MOTIONS = ("lift-off", "lift", "carry", "set-down")
"""Motion phases planned with the payload in the hands."""


def collision_model(task: LiftTask):
    """The robot's collision model for the task (its description's geometry, the task's reach), holding
    the scene's object (its box, turned with the chest from the grasp on)."""
    scene = task.scene_obj()
    model = RobotCollisionModel.default(task.torso_model(), task.reach_model)
    return model.holding_object(None if scene is None else scene.object)


def vertex_cost_for(task: LiftTask) -> float | None:
    """The duration objective's constant per edge for the task's retiming: the default (0.05 s) when the
    phases are torque-rate limited, ``TIME_OPTIMAL_VERTEX_COST_S`` (0) when they are retimed
    time-optimally (``torso_planner.plan.objectives``: the kinks the constant avoids cost the time-optimal law
    little, and the estimate's gain is kept)."""
    return None if task.torque_rate_nm_s is not None else TIME_OPTIMAL_VERTEX_COST_S


def anchors(task: LiftTask) -> dict:
    """{dwell phase: (3,) point [m]} where the held payload's centre must be: the object at the grasp,
    the place target at the release."""
    sc = task.scene_obj()
    out = {"grasp": tuple(sc.object.centre_m)}
    if task.place is not None:
        out["release"] = tuple(sc.place(task.place).centre_m)
    return out


def solve_scene_lift(task: LiftTask, *, export_rate_hz: float = 1000.0) -> LiftResult:
    """Solve a lift (or pick and place) in ``task.scene``; never raises for expected failures."""
    t0 = time.perf_counter()
    timings: dict = {}
    scene = task.scene_obj()
    torso, margins, tau_limits, (rob_a, rob_l), (ws_a, ws_l) = task_models(task)
    tp = time.perf_counter()
    plan = plan_scene_task(scene, rob_l.payload_hi_kg, place=task.place, torso=torso, margins=margins,
                           reach=task.reach_model, planner=task.planner, seed=task.seed,
                           time_limit_s=task.time_limit_s, allow_direct=task.allow_direct,
                           stand_q_deg=task.stand_pose_deg, objective=task.objective,
                           vertex_cost_s=vertex_cost_for(task))
    timings["scene_plan_s"] = time.perf_counter() - tp

    def fail(status, reason, phases):
        r = fail_result(status, reason, task, None, phases, sum_timings(timings, phases), t0)
        return LiftResult(r.status, r.reason, task, None, r.phases, None, r.timings, scene_plan=plan)

    if not plan.ok:
        return fail(plan.status, plan.reason, [])
    dyn_a = models.dynamics(torso, 0.0)
    dyn_l_ends = tuple(models.dynamics(torso, m) for m in rob_l.payload_ends_kg)
    by_name = {p.name: p for p in plan.phases}
    listed = []
    for name in task_phases(task):
        if name in ("grasp", "release"):
            ends = dyn_l_ends if name == "grasp" else (dyn_a,) + dyn_l_ends
            listed.append(Dwell(name, task.payload_kg, ends, rob_l, task.grasp_dwell_s, (dyn_a, dyn_l_ends[-1])))
            continue
        sp = by_name[name]
        held = name in HELD_MOTIONS
        base = dict(name=name, payload_kg=task.payload_kg if held else 0.0, plan_timings={"total_s": sp.time_s},
                    n_validity_checks=0 if sp.plan is None else sp.plan.n_validity_checks,
                    planner_direct=bool(sp.straight_valid))
        # a planned phase may be split at its sharp corners (each piece rest to rest) when that
        # is shorter; the vertical edges have none (``torso_planner.tasks.corner_split``)
        split = sp.plan is not None and sp.margin_m is not None and task.torque_rate_nm_s is not None
        listed.append(Motion(name, base["payload_kg"], sp.path, sp.joint_path, ws_l if held else ws_a,
                             rob_l if held else rob_a, dyn_l_ends if held else dyn_a, base,
                             sp.clearance if split else None, sp.margin_m))
    phases = run_phases(listed, torso, task)
    if phases[-1].status is not Status.OK:
        return fail(phases[-1].status, phases[-1].reason, phases)
    holds = {p.name: p.clearance.model.hold(p.hold) for p in plan.phases if p.name in HELD_MOTIONS}
    contexts = phase_contexts(scene, collision_model(task), task_phases(task), holds, task.place)
    kw = rob_l.check_kwargs(task.payload_kg)
    fin = finish_phases(phases, torso, task, lift_phase_loads(task_phases(task), task.payload_kg,
                                                              kw["payload_tolerance_kg"]), export_rate_hz,
                        robust_kwargs=kw, collision=(contexts, anchors(task)))
    timings = dict(sum_timings(timings, phases), **fin.timings, total_s=time.perf_counter() - t0)
    ok = fin.status is Status.OK
    peak = tuple(float(max(p.verify.tau_ratios[i] for p in phases)) for i in range(2)) if ok else None
    log.info("lift in scene %s: %s %s", scene.name, fin.status, fin.reason)
    return LiftResult(fin.status, fin.reason, task, None, tuple(phases), fin.table if ok else None, timings, peak,
                      scene_plan=plan, collision=fin.collision, holds=holds)
