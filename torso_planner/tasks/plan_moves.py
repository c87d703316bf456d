"""Plan, retime and verify a task of moves (``torso_planner.tasks.moves.Task``): ``plan_task``, ``plan_move``.

Each move is a phase of the one pipeline every task uses: planned in (q1, x, z) among the scene's
obstacles with certified edges (``plan_in_scene`` with a ``SceneCheck`` of the move's load case:
the workspace of the top of its payload interval, the robot's collision solids and, with a
payload, the robot file's payload box held at its carry offset), mapped to the joint path the
retimer follows and its spline certified to keep half the clearance margin, then retimed (robust,
torque-rate limited, split at sharp corners when shorter: ``retime_split_phase``) and verified
densely. Where the payload changes between two moves a ``transfer-<i>`` dwell at rest ramps it
(``torso_planner.tasks.load_transfer``): its static torques are checked at both ends of the two
payload intervals and its torque rate against the limit. The exported table is then checked by
``torso check``'s code, collisions at every sample included. Expected failures are statuses whose
reason names the move, the constraint and the amount; a trajectory that fails is never returned.
"""
from __future__ import annotations

import logging
import time
from dataclasses import dataclass

import numpy as np

from torso_planner.model.load import Load
from torso_planner.plan.scene_check import SceneCheck
from torso_planner.plan.scene_joint_path import certify_phase_spline, scene_joint_path
from torso_planner.plan.scene_plan import plan_in_scene
from torso_planner.status import Status
from torso_planner.tasks.lift_result import sum_timings
from torso_planner.tasks.moves import Move, Task, q1_rad
from torso_planner.tasks.phase import PhaseResult
from torso_planner.tasks.phase_list import Dwell, Motion, finish_phases, run_phases
from torso_planner.verify.phase_context import move_contexts
from torso_planner.verify.phase_loads import PhaseLoad
from torso_planner.workspace import cache as models
from torso_planner.world.clearance import SceneClearance
from torso_planner.world.obstacles import Obstacles
from torso_planner.world.robot_model import RobotCollisionModel

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class TaskResult:
    """Outcome of ``plan_task``.

    Attributes:
        status, reason: ``Status.OK`` or the first failing phase's status, the reason naming it.
        task: the task solved.
        phases: ``PhaseResult`` per phase in order (moves and transfers), as far as they got.
        phase_loads: the ``PhaseLoad`` of every phase of the task (what ``torso check`` holds the file to).
        table: the verified trajectory (``TrajectoryTable``) or None unless ok.
        timings: seconds: plan_s, retime_s, verify_s, check_s, collision_s, total_s.
        collision: the dense collision re-check of the table (``CollisionCheck``) or None.
    """

    status: Status
    reason: str
    task: Task
    phases: tuple
    phase_loads: tuple
    table: object = None
    timings: dict | None = None
    collision: object = None

    @property
    def ok(self) -> bool:
        return self.status is Status.OK

    @property
    def duration_s(self) -> float:
        return sum(p.duration_s for p in self.phases)

    def summary(self) -> dict:
        """A JSON-ready summary: status, reason, phases, duration, timings, collision."""
        c = self.collision
        return {"status": str(self.status), "reason": self.reason, "scene": self.task.scene_obj().name,
                "phases": [{"name": p.name, "status": str(p.status), "duration_s": round(p.duration_s, 4),
                            "payload_kg": p.payload_kg, "direct": p.planner_direct} for p in self.phases],
                "duration_s": round(self.duration_s, 4),
                "timings_s": {k: round(v, 6) for k, v in (self.timings or {}).items()},
                "collision": None if c is None else {"ok": c.ok, "min_clearance_m": round(c.min_clearance_m, 6),
                                                     "required_m": c.required_m, "phase": c.phase, "part": c.part,
                                                     "obstacle": c.obstacle}}


def task_phase_loads(task: Task) -> tuple[PhaseLoad, ...]:
    """The ``PhaseLoad`` of every phase: a move carries its payload, a transfer ramps from the previous
    move's to the next one's (its tolerance the larger of the two)."""
    out, moves, names = [], task.moves, task.phase_names
    k = 0
    for i, m in enumerate(moves):
        if i > 0 and m.payload_kg != moves[i - 1].payload_kg:
            a = moves[i - 1].payload_kg
            out.append(PhaseLoad(names[k], a, m.payload_kg, max(task.tolerance_kg(a), task.tolerance_kg(m.payload_kg))))
            k += 1
        out.append(PhaseLoad(names[k], m.payload_kg, m.payload_kg, task.tolerance_kg(m.payload_kg)))
        k += 1
    return tuple(out)


def plan_move(start, goal, payload_kg: float = 0.0, *, scene=None, **settings) -> TaskResult:
    """Move the TCP from ``start`` to ``goal`` ((x, z[, q1_deg]) [m, m, deg]) carrying ``payload_kg``,
    in ``scene`` (None: the empty world); ``settings``: further ``Task`` fields. A ``TaskResult``."""
    return plan_task(Task(moves=(Move(goal, start, payload_kg),), scene=scene, **settings))


def plan_task(task: Task, *, export_rate_hz: float = 1000.0) -> TaskResult:
    """Plan, retime and verify every move of ``task``; never raises for expected failures."""
    return _TaskRun(task, export_rate_hz).run()


class _TaskRun:
    """One ``plan_task`` call: the task's models and the result it returns."""

    def __init__(self, task: Task, export_rate_hz: float):
        self.t0 = time.perf_counter()
        self.task, self.rate_hz = task, float(export_rate_hz)
        self.torso = task.torso_model()
        self.margins = task.margins_obj()
        self.model = RobotCollisionModel.default(self.torso)
        self.scene = task.scene_obj()
        self.obstacles = Obstacles.from_scene(self.scene, include_object=self.scene.object is not None)
        self.loads = task_phase_loads(task)
        self.timings: dict = {"plan_s": 0.0}

    def result(self, status, reason, phases, table=None, collision=None) -> TaskResult:
        timings = sum_timings(self.timings, phases)
        timings["total_s"] = time.perf_counter() - self.t0
        log.info("task of %d moves: %s %s", len(self.task.moves), status, reason)
        return TaskResult(status, reason, self.task, tuple(phases), self.loads, table, timings, collision)

    def run(self) -> TaskResult:
        names = iter(self.task.phase_names)
        listed, q1_prev, pose = [], 0.0, None
        for i, move in enumerate(self.task.moves):
            start = move.start if move.start is not None else pose
            if i > 0 and move.payload_kg != self.task.moves[i - 1].payload_kg:
                listed.append(self.transfer(next(names), self.task.moves[i - 1].payload_kg, move.payload_kg))
            a = np.array([q1_rad(start, q1_prev), start[0], start[1]])
            b = np.array([q1_rad(move.goal, a[0]), move.goal[0], move.goal[1]])
            listed.append(self.move(next(names), move, a, b))
            if isinstance(listed[-1], PhaseResult):          # a move that could not be planned ends the list
                break
            q1_prev, pose = float(b[0]), (move.goal[0], move.goal[1], float(np.degrees(b[0])))
        phases = run_phases(listed, self.torso, self.task)
        if phases[-1].status is not Status.OK:
            return self.result(phases[-1].status, phases[-1].reason, phases)
        rob_kw = {"force_margin_n": self.margins.force_margin_n, "headroom_nm": self.margins.tau_margin_nm} \
            if self.task.robust else {}
        fin = finish_phases(phases, self.torso, self.task, self.loads, self.rate_hz, robust_kwargs=rob_kw,
                            collision=(move_contexts(self.scene, self.model, self.loads), {}))
        self.timings.update(fin.timings)
        return self.result(fin.status, fin.reason, phases, fin.table if fin.status is Status.OK else None,
                           fin.collision)

    def load_case(self, payload_kg: float):
        """(robustness, workspace of the interval's top, dynamics models of the interval's ends) of a payload."""
        rob = self.task.robustness(payload_kg)
        ws = models.workspace(self.torso, Load.carried(self.torso, rob.payload_hi_kg), self.torso.tau_limits_nm,
                              self.margins)
        return rob, ws, tuple(models.dynamics(self.torso, m) for m in rob.payload_ends_kg)

    def move(self, name: str, move: Move, a: np.ndarray, b: np.ndarray):
        """The ``Motion`` of one move from state ``a`` to ``b`` ((3,) q1 [rad], x, z [m]): planned among the
        obstacles, its joint spline certified; or its failed ``PhaseResult``."""
        task, m = self.task, move.payload_kg
        rob, ws, dyn = self.load_case(m)
        held = m > 0.0
        clearance = SceneClearance(self.model, self.obstacles, held=held,
                                   payload_offset_m=self.model.hold() if held else None)
        check = SceneCheck(ws, clearance)
        tp = time.perf_counter()
        plan = plan_in_scene(check, a, b, planner=task.planner, seed=task.seed, time_limit_s=task.time_limit_s,
                             allow_direct=task.allow_direct, objective=task.objective)
        self.timings["plan_s"] += time.perf_counter() - tp
        carrying = f" (carrying {m:g} kg" + (f", robust to {rob.payload_hi_kg:g} kg)" if rob.payload_hi_kg > m else ")")
        base = dict(name=name, payload_kg=m, plan_timings={"total_s": plan.timings.get("total_s", 0.0)},
                    n_validity_checks=plan.n_validity_checks, planner_direct=bool(plan.direct))
        if not plan.ok:
            return PhaseResult(status=plan.status, reason=f"{name}: {plan.reason}{carrying}", **base)
        jp = scene_joint_path(self.torso, plan.path)
        v = certify_phase_spline(clearance, jp, 0.5 * check.margin_m)
        if not v.valid:
            return PhaseResult(status=Status.PATH_INVALID, tcp_path=plan.path, joint_path=jp,
                               reason=f"{name}: the joint spline through the path is not certified: {v.reason}", **base)
        split = task.torque_rate_nm_s is not None
        return Motion(name, m, plan.path, jp, ws, rob, dyn, base, clearance if split else None, check.margin_m)

    def transfer(self, name: str, m_from: float, m_to: float) -> Dwell:
        """The dwell ``name`` at the previous move's end pose while the payload goes from ``m_from`` to ``m_to`` [kg]."""
        (rob_a, _, dyn_a), (rob_b, _, dyn_b) = self.load_case(m_from), self.load_case(m_to)
        rob = rob_a if rob_a.payload_hi_kg >= rob_b.payload_hi_kg else rob_b
        lo, hi = (dyn_a, dyn_b) if m_to >= m_from else (dyn_b, dyn_a)
        return Dwell(name, max(m_from, m_to), dyn_a + dyn_b, rob, self.task.transfer_dwell_s, (lo[0], hi[-1]),
                     setting="transfer_dwell_s",
                     context=f"the load changing from {m_from:g} to {m_to:g} kg at the end of the previous move: ")
