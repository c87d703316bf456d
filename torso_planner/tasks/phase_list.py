"""A task as an ordered list of phases, and the one runner every task uses.

A builder (the lift from the floor: ``torso_planner.tasks.lift``; a lift or pick and place in a scene:
``torso_planner.tasks.scene_lift``; a list of moves: ``torso_planner.tasks.plan_moves``) plans its motions
and gives the list of its phases, each with its load case and its motion:

* ``Motion``: a planned rest-to-rest motion (its TCP path, the joint path the retimer follows, the
  workspace of its load case to re-check the spline against, the robustness and the load models
  its torques must keep, and -- in a scene -- the clearance its replacement splines must keep);
* ``Dwell``: a rest at the previous motion's end pose while the payload moves over (the grasp, the
  release, a transfer between two moves);
* a ``PhaseResult`` that already failed (a plan that found no path): the runner stops there.

``run_phases`` retimes and verifies them in order (``retime_split_phase``, ``dwell_phase``) and
stops at the first that fails; ``finish_phases`` assembles the table, checks it with the code of
``torso check`` (the payload of every phase, the torque rate everywhere) and re-checks its collisions
at every sample when the task has a scene.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from torso_planner.plan.joint_path import JointPath
from torso_planner.plan.scene_check import DEFAULT_MARGIN_M
from torso_planner.retime.robust import Robustness
from torso_planner.status import Status
from torso_planner.tasks.corner_split import retime_split_phase
from torso_planner.tasks.dwell import dwell_phase
from torso_planner.tasks.lift_result import assemble_table
from torso_planner.tasks.phase import PhaseResult
from torso_planner.verify.check import CheckResult, check_table
from torso_planner.verify.scene_verify import verify_collisions
from torso_planner.workspace import cache as models
from torso_planner.workspace.workspace import Workspace


@dataclass(frozen=True)
class Motion:
    """A planned motion phase.

    Attributes:
        name: the phase name; payload_kg: the payload it carries [kg].
        path: its planned TCP path, (K, 2) (x, z) or (K, 3) (q1 [rad], x, z) [m].
        joint_path: the joint path the retimer follows; ws: the workspace its spline is re-checked in.
        robust: what its torques must tolerate; dyn: the load model(s) of its payload interval.
        base: ``PhaseResult`` fields known from planning (plan timings, validity checks, direct).
        clearance, margin_m: in a scene, the ``SceneClearance`` and margin [m] a replacement spline must
            keep (then a slow phase may be retimed through sparser waypoints or split at its corners);
            None: retimed as planned.
    """

    name: str
    payload_kg: float
    path: np.ndarray
    joint_path: JointPath
    ws: Workspace
    robust: Robustness
    dyn: object
    base: dict = field(default_factory=dict)
    clearance: object = None
    margin_m: float | None = None


@dataclass(frozen=True)
class Dwell:
    """A rest at the previous motion's end pose of ``dwell_s`` [s] while the payload goes over.

    Attributes:
        ends: the load models whose static torques must be inside the limits; robust: whose shift applies.
        transfer: (model before, model after) of the load transfer's torque rate.
        setting: the task field of the dwell; context: put before a torque violation's message.
    """

    name: str
    payload_kg: float
    ends: tuple
    robust: Robustness
    dwell_s: float
    transfer: tuple
    setting: str = "grasp_dwell_s"
    context: str = ""


def run_phases(phases, torso, task) -> list[PhaseResult]:
    """The ``PhaseResult`` of every phase of the list in order, up to the first that fails (included).

    ``task``: the retiming settings (``accel_limit_rad_s2``, ``gridpoints``, ``torque_rate_nm_s``)."""
    out: list[PhaseResult] = []
    limits = torso.tau_limits_nm
    for p in phases:
        if isinstance(p, Dwell):
            ph = dwell_phase(p.name, out[-1].joint_path.q[-1], torso, p.ends, limits, p.robust, p.dwell_s,
                             (*p.transfer, task.torque_rate_nm_s), p.payload_kg, setting=p.setting, context=p.context)
        elif isinstance(p, Motion):
            ph = retime_split_phase(p.name, p.path, p.joint_path, p.clearance, p.margin_m, p.dyn, torso, limits, task,
                                    p.payload_kg, p.robust, ws=p.ws, base=p.base)
        else:
            ph = p
        out.append(ph)
        if ph.status is not Status.OK:
            break
    return out


@dataclass(frozen=True)
class Finished:
    """The checked table of a task whose phases all passed (``finish_phases``).

    Attributes:
        status, reason: ``Status.OK``, or ``VERIFY_FAILED`` naming the check that failed.
        table: the ``TrajectoryTable`` (also when it failed: for the record, never returned as ok).
        check: the ``CheckResult`` of ``torso check``'s code; collision: the dense collision re-check or None.
        timings: check_s, collision_s [s].
    """

    status: Status
    reason: str
    table: object
    check: CheckResult
    collision: object
    timings: dict


def finish_phases(phases, torso, task, phase_loads, rate_hz: float, *, robust_kwargs: dict | None = None,
                  collision=None) -> Finished:
    """Assemble the table of ``phases`` at ``rate_hz`` [Hz], check it against ``phase_loads`` (the
    payload of every phase) with the task's torque-rate and acceleration limits and ``robust_kwargs``
    (``check_table``'s force_margin_n, headroom_nm, payload_tolerance_kg), and re-check it against
    ``collision`` = (phase contexts, anchors) at every sample (None: the task has no scene)."""
    table = assemble_table(torso, phases, lambda m: models.dynamics(torso, m), rate_hz)
    tc = time.perf_counter()
    final = check_table(table, torso, min_rate_hz=min(rate_hz, 100.0), phase_loads=phase_loads,
                        torque_rate_limit_nm_s=task.torque_rate_nm_s, accel_limit_rad_s2=task.accel_limit_rad_s2,
                        **(robust_kwargs or {}))
    timings = {"check_s": time.perf_counter() - tc}
    coll = None
    if collision is not None:
        tk = time.perf_counter()
        contexts, anchors = collision
        coll = verify_collisions(table.t_s, table.phase, table.q, contexts, DEFAULT_MARGIN_M, anchors=anchors)
        timings["collision_s"] = time.perf_counter() - tk
    if not final.ok:
        return Finished(Status.VERIFY_FAILED, f"exported trajectory failed its check: {final.violations[0].message}",
                        table, final, coll, timings)
    if coll is not None and not coll.ok:
        return Finished(Status.VERIFY_FAILED, f"exported trajectory failed its collision re-check: {coll.message}",
                        table, final, coll, timings)
    return Finished(Status.OK, "", table, final, coll, timings)
