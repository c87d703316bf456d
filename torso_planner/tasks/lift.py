"""The lift-from-floor task: stand -> approach (upper body only) -> grasp (load switch) -> lift.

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
from dataclasses import dataclass, fields

import numpy as np

from torso_planner.model.load import Load
from torso_planner.model.margins import Margins
from torso_planner.model.torso import Torso
from torso_planner.validate import boolean, integer, number, text

from torso_planner.workspace import cache as models
from torso_planner.verify.check_basis import MAX_PAYLOAD_KG
from torso_planner.errors import InvalidInputError
from torso_planner.tasks.grasp import GraspChoice, ReachModel, choose_grasp
from torso_planner.tasks.phase import PhaseResult, motion_phase
from torso_planner.plan.registry import check_planner_name
from torso_planner.retime.robust import DEFAULT_PAYLOAD_TOLERANCE, DEFAULT_TORQUE_RATE_NM_S, Robustness
from torso_planner.verify.sidecar import phases_of
from torso_planner.status import Status
from torso_planner.verify.table import TrajectoryTable
from torso_planner.verify.verify import VerifyReport, verify

log = logging.getLogger(__name__)


MAX_DISTANCE_M = 100.0
"""Largest |object distance| accepted [m] (anything beyond the arms is unreachable anyway)."""
MAX_TAU_LIMIT_NM = 1e6
"""Largest torque limit accepted [N m]."""
MAX_TIME_LIMIT_S = 3600.0
"""Largest planning time limit per phase [s]."""
MIN_DWELL_S, MAX_DWELL_S = 0.05, 60.0
"""Range of the grasp dwell [s]: hands need time to close, and the exported table grows with it."""
MAX_ACCEL_RAD_S2 = 1e6
"""Largest joint acceleration limit accepted [rad/s^2]."""
MAX_GRIDPOINTS = 20000
"""Most TOPP-RA gridpoints per phase (time and memory grow linearly)."""


@dataclass(frozen=True)
class LiftTask:
    """Parameters of one lift (all have defaults; units in the names).

    Attributes:
        object_distance_m: horizontal distance of the object from the hip axis.
        payload_kg: nominal mass of the object.
        payload_tolerance_kg: the payload is known to +- this [kg] (None: 10 % of ``payload_kg``);
            with ``robust`` the retimed lift keeps the torques inside the limits for every payload
            in the interval (``torso_planner.retime.robust``), and the grasp pose is valid for its upper end.
        torque_rate_limit_nm_s: bound on |d tau2/dt|, |d tau3/dt| within each motion phase [N m/s]:
            the TOPP-RA time law is averaged over a window (``torso_planner.retime.smooth``) so that the
            torques are continuous and each phase starts and ends at rest with zero acceleration.
            "default": ``DEFAULT_TORQUE_RATE_NM_S`` when ``robust`` and the margins keep torque headroom
            (``tau_margin_nm > 0``), none otherwise; None: no bound.
        robust: True (default): robust retiming (payload interval, the margins' ``force_margin_n``
            as a bound on an external TCP force and their ``tau_margin_nm`` as controller
            headroom); False: time-optimal for the nominal model only.
        object_azimuth_deg: direction of the object about the vertical axis; q1 turns toward it
            during the approach and stays there.
        tau_limit_nm: symmetric motor limit for tau2 and tau3 (None: the robot's).
        margins: "default", "none" or a Margins.
        planner, seed, time_limit_s: OMPL planner by name, seed, time limit per phase.
        allow_direct: take the straight TCP segment when the exact motion validator accepts it,
            without calling OMPL (False: always plan with OMPL, e.g. to compare planners).
        stand_q_deg: standing pose (q2, q3) [deg], start and end of the task (None: the robot's,
            ``Torso.stand_q_deg``, filled in at construction; ``to_dict`` writes None for it again,
            so a task file keeps following its robot).
        grasp_dwell_s: time at rest at the grasp pose after the load switch, in [0.05, 60] s.
        accel_limit_rad_s2: optional symmetric joint acceleration limit for q1..q3 in the retiming
            [rad/s^2] (None: only speed and torque limits).
        gridpoints: TOPP-RA gridpoints per phase.
        torso: the robot: a shipped name ("justin"), a robot file path, or a ``Torso`` (a table in
            a task file); ``robot()`` builds it.
        reach: the reach model of the grasp (None: the robot's, ``Torso.reach``, filled in at
            construction like ``stand_q_deg``).
        scene: None (the empty world: today's lift from the floor at ``object_distance_m``,
            ``object_azimuth_deg``), or a scene with an object to pick: a shipped scene name
            ("in-bin"), a scene file path, or a scene table (``torso_planner.world.Scene.from_dict``; a ``Scene``
            is accepted too). The scene's object replaces ``object_distance_m`` and
            ``object_azimuth_deg`` (ignored then); the phases are planned in (q1, x, z) among its
            obstacles (``torso_planner.tasks.scene_lift``, docs/scenes.md §7).
        place: None (lift the object back to the standing pose) or the name of a place target of
            the scene (pick and place: the load switches at the grasp and at the release).
        objective: with a scene, the OMPL optimization objective of every phase: None (the planner's
            default), "duration" (an estimate of the retimed duration, ``torso_planner.plan.objectives``) or
            "length"; it matters with an optimizing planner (RRTstar, BITstar, ...), feasibility
            planners return their first solution (docs/scenes.md §8).

    ``dataclasses.replace`` keeps the filled-in stand pose and reach of the old robot; change the
    robot with ``with_overrides`` (or ``from_dict``), which takes the new robot's.
    """

    object_distance_m: float = 0.5
    payload_kg: float = 10.0
    payload_tolerance_kg: float | None = None
    robust: bool = True
    torque_rate_limit_nm_s: float | str | None = "default"
    object_azimuth_deg: float = 0.0
    tau_limit_nm: float | None = None
    margins: str | Margins = "default"
    planner: str = "RRTConnect"
    seed: int = 0
    time_limit_s: float = 1.0
    allow_direct: bool = True
    stand_q_deg: tuple[float, float] | None = None
    grasp_dwell_s: float = 0.5
    accel_limit_rad_s2: float | None = None
    gridpoints: int = 200
    torso: str | Torso = "justin"
    reach: ReachModel | None = None
    scene: object = None
    place: str | None = None
    objective: str | None = None

    def __post_init__(self):
        # Typed, bounded fields: task files are user input (no "5" -> 5 kg, no "no" -> True), and
        # every duration-like value has an upper bound so that no task can ask for unbounded memory.
        set_ = lambda name, v: object.__setattr__(self, name, v)  # noqa: E731
        set_("object_distance_m", number(self.object_distance_m, "object_distance_m", lo=-MAX_DISTANCE_M,
                                         hi=MAX_DISTANCE_M, unit="m"))
        set_("payload_kg", number(self.payload_kg, "payload_kg", lo=0.0, hi=MAX_PAYLOAD_KG, unit="kg"))
        if self.payload_tolerance_kg is not None:
            set_("payload_tolerance_kg", number(self.payload_tolerance_kg, "payload_tolerance_kg", lo=0.0,
                                                hi=MAX_PAYLOAD_KG, unit="kg"))
        set_("robust", boolean(self.robust, "robust"))
        if self.torque_rate_limit_nm_s is not None and self.torque_rate_limit_nm_s != "default":
            set_("torque_rate_limit_nm_s", number(self.torque_rate_limit_nm_s, "torque_rate_limit_nm_s", lo=0.0,
                                                  lo_open=True, hi=1e7, unit="N m/s"))
        set_("object_azimuth_deg", number(self.object_azimuth_deg, "object_azimuth_deg", lo=-3600.0, hi=3600.0,
                                          unit="deg"))
        if self.tau_limit_nm is not None:
            set_("tau_limit_nm", number(self.tau_limit_nm, "tau_limit_nm", lo=0.0, lo_open=True,
                                        hi=MAX_TAU_LIMIT_NM, unit="N m"))
        if isinstance(self.margins, str):
            Margins.named(self.margins)
        elif isinstance(self.margins, dict):
            set_("margins", Margins.from_dict(self.margins))
        elif not isinstance(self.margins, Margins):
            raise InvalidInputError("margins", f"expected 'default', 'none' or a table of Margins fields, "
                                               f"got {self.margins!r}")
        check_planner_name(text(self.planner, "planner"))     # an excluded planner keeps its reason
        set_("seed", integer(self.seed, "seed", lo=0, hi=2 ** 31 - 1))
        set_("time_limit_s", number(self.time_limit_s, "time_limit_s", lo=0.0, lo_open=True, hi=MAX_TIME_LIMIT_S,
                                    unit="s"))
        set_("allow_direct", boolean(self.allow_direct, "allow_direct"))
        set_("grasp_dwell_s", number(self.grasp_dwell_s, "grasp_dwell_s", lo=MIN_DWELL_S, hi=MAX_DWELL_S, unit="s"))
        if self.accel_limit_rad_s2 is not None:
            set_("accel_limit_rad_s2", number(self.accel_limit_rad_s2, "accel_limit_rad_s2", lo=0.0, lo_open=True,
                                              hi=MAX_ACCEL_RAD_S2, unit="rad/s^2"))
        set_("gridpoints", integer(self.gridpoints, "gridpoints", lo=10, hi=MAX_GRIDPOINTS))
        if self.stand_q_deg is not None:
            if isinstance(self.stand_q_deg, (str, bytes, dict)) or not hasattr(self.stand_q_deg, "__len__") \
                    or len(self.stand_q_deg) != 2:
                raise InvalidInputError("stand_q_deg", f"expected (q2, q3) in deg, got {self.stand_q_deg!r}")
            set_("stand_q_deg", tuple(number(v, "stand_q_deg", lo=-360.0, hi=360.0, unit="deg")
                                      for v in self.stand_q_deg))
        if isinstance(self.reach, dict):
            set_("reach", ReachModel.from_dict(self.reach))
        elif self.reach is not None and not isinstance(self.reach, ReachModel):
            raise InvalidInputError("reach", f"expected a table of ReachModel fields, got {self.reach!r}")
        if isinstance(self.torso, dict):
            from torso_planner.model.robot_file import torso_from_dict
            set_("torso", torso_from_dict(self.torso, "task.torso"))
        elif not isinstance(self.torso, Torso):
            text(self.torso, "torso")
        robot = self.robot()                        # a bad name or file fails here, by name
        if self.reach is None and robot.reach is None:
            raise InvalidInputError("reach", f"the robot {robot.name!r} has no reach model ([reach] table of its "
                                             "file) and the task gives none")
        if self.stand_q_deg is None and robot.stand_q_deg is None:
            raise InvalidInputError("stand_q_deg", f"the robot {robot.name!r} has no standing pose ([stand] table "
                                                   "of its file) and the task gives none")
        set_("_scene", _resolve_scene(self.scene, self.place))
        if self.objective is not None:
            from torso_planner.plan.objectives import check_objective_name
            check_objective_name(text(self.objective, "objective"))
            if self._scene is None:
                raise InvalidInputError("objective", f"an optimization objective ({self.objective!r}) is used when "
                                                     "planning in a scene (--scene FILE|NAME); the empty world's "
                                                     "phases are straight segments or feasibility plans")
        if isinstance(self.scene, dict):
            set_("scene", self._scene)
        # the robot's numbers, filled in (not fields of their own: to_dict writes None for them again)
        set_("_from_robot", tuple(n for n in ("stand_q_deg", "reach") if getattr(self, n) is None))
        if self.stand_q_deg is None:
            set_("stand_q_deg", robot.stand_q_deg)
        if self.reach is None:
            set_("reach", robot.reach)

    # ------------------------------------------------------------ derived
    def robot(self) -> Torso:
        """The robot description of the task (its file is read once per version: cached)."""
        return Torso.load(self.torso)

    def scene_obj(self):
        """The task's ``torso_planner.world.Scene`` (loaded once, at construction), or None for the empty world."""
        return self._scene

    @property
    def stand_pose_deg(self) -> tuple[float, float]:
        """The standing pose (q2, q3) [deg]: the task's, else the robot's (= ``stand_q_deg``)."""
        return self.stand_q_deg

    @property
    def reach_model(self) -> ReachModel:
        """The reach model of the grasp: the task's, else the robot's (= ``reach``)."""
        return self.reach

    def torso_model(self) -> Torso:
        """The robot with the task's torque limit applied (``tau_limit_nm``)."""
        t = self.robot()
        if self.tau_limit_nm is not None:
            lim = float(self.tau_limit_nm)
            t = t.with_tau_limits(((-lim, lim), (-lim, lim)))
        return t

    def robustness(self, payload_kg: float | None = None) -> Robustness:
        """What the retimed phases must tolerate when carrying ``payload_kg`` (default: the task's;
        0 for the approach, whose upper body is known)."""
        m = float(self.payload_kg if payload_kg is None else payload_kg)
        if not self.robust:
            return Robustness.nominal(m)
        tol = 0.0 if m == 0.0 else (DEFAULT_PAYLOAD_TOLERANCE * m if self.payload_tolerance_kg is None
                                     else self.payload_tolerance_kg)
        return Robustness.of(m, tol, self.margins_obj())

    @property
    def torque_rate_nm_s(self) -> float | None:
        """The torque-rate bound applied [N m/s] (None: none), resolving "default"."""
        if self.torque_rate_limit_nm_s == "default":
            # an averaged (rate-limited) law needs torque headroom to leave a pose whose static torque
            # sits at the limit: with no torque margin (the paper's exact region) the default is none
            return DEFAULT_TORQUE_RATE_NM_S if self.robust and self.margins_obj().tau_margin_nm > 0 else None
        return self.torque_rate_limit_nm_s

    def load_cases(self) -> tuple[Load, Load]:
        """(approach, lift) load cases of the workspaces the task is planned in: the upper body alone,
        and the upper body with the top of the payload interval (the grasp and the lift must hold
        for every payload of the interval; the workspace shrinks as the payload grows)."""
        torso = self.torso_model()
        return Load.carried(torso), Load.carried(torso, self.robustness().payload_hi_kg)

    def phase_load(self, phase: str) -> Load:
        """The load case of a phase's workspace: ``approach`` -> the upper body; ``grasp``/``lift`` ->
        the interval's top."""
        a, lift = self.load_cases()
        return a if phase == "approach" else lift

    def margins_obj(self) -> Margins:
        return Margins.named(self.margins) if isinstance(self.margins, str) else self.margins

    def to_dict(self) -> dict:
        d = {f.name: getattr(self, f.name) for f in fields(self)}
        d["margins"] = self.margins if isinstance(self.margins, str) else self.margins.as_dict()
        from_robot = getattr(self, "_from_robot", ())
        d["stand_q_deg"] = None if "stand_q_deg" in from_robot else list(self.stand_q_deg)
        d["reach"] = None if "reach" in from_robot else self.reach.as_dict()
        if isinstance(self.torso, Torso):
            from torso_planner.model.robot_file import torso_to_dict
            d["torso"] = torso_to_dict(self.torso)
        if self.scene is not None and not isinstance(self.scene, str):
            d["scene"] = self.scene.as_dict()
        if self.objective is None:      # written only when set: the ids of tasks without one stay as they were
            del d["objective"]
        return d

    @classmethod
    def from_dict(cls, d: dict) -> "LiftTask":
        known = {f.name for f in fields(cls)}
        extra = set(d) - known
        if extra:
            raise InvalidInputError("task", f"unknown field(s) {', '.join(sorted(extra))}; known: {', '.join(sorted(known))}")
        return cls(**d)


def _resolve_scene(scene, place):
    """The validated ``Scene`` of a task (None for the empty world); the place target must be one of it."""
    if scene is None:
        if place is not None:
            raise InvalidInputError("place", f"a place target ({place!r}) needs a scene with place targets "
                                             "(--scene FILE|NAME)")
        return None
    from torso_planner.world import Scene, load_scene
    if isinstance(scene, Scene):
        sc = scene
    elif isinstance(scene, dict):
        sc = Scene.from_dict(scene)
    elif isinstance(scene, str):
        sc = load_scene(text(scene, "scene"))
    else:
        raise InvalidInputError("scene", f"expected a shipped scene name, a scene file or a scene table, got {scene!r}")
    if sc.object is None:
        raise InvalidInputError("scene", f"scene {sc.name!r} has no [object] to pick")
    if place is not None:
        if not sc.places:
            raise InvalidInputError("place", f"scene {sc.name!r} has no place targets, so {place!r} is not one of them "
                                             "(pick and place needs a scene with [[place]] targets, e.g. place-table)")
        sc.place(text(place, "place"))              # an unknown target fails here, naming the scene's targets
    return sc


@dataclass(frozen=True)
class LiftResult:
    """Outcome of ``solve_lift``.

    Attributes:
        status, reason: overall status; the reason names the phase and the constraint.
        task: the task solved.
        grasp: the grasp-pose choice (None if the start was invalid).
        phases: the phase results in order (approach, grasp, lift; in a scene approach, grasp,
            lift-off, lift[, carry, set-down, release, return]), as far as they got.
        table: the verified trajectory sampled at ``export_rate_hz`` (None unless ok).
        timings: seconds per step: grasp_s, plan_s, retime_s, verify_s, total_s.
        peak_tau_ratio: (tau2, tau3) peak |tau| / limit over the phases (None unless ok).
        scene_plan: in a scene, the ``torso_planner.tasks.scene_task.SceneTaskResult`` (TCP paths per phase).
        collision: in a scene, the dense collision re-check of the table
            (``torso_planner.verify.scene_verify.CollisionCheck``).
        holds: in a scene, {phase: ``torso_planner.world.payload.PayloadHold``} of the held motion phases.
    """

    status: Status
    reason: str
    task: LiftTask
    grasp: GraspChoice | None
    phases: tuple[PhaseResult, ...]
    table: TrajectoryTable | None
    timings: dict
    peak_tau_ratio: tuple[float, float] | None = None
    scene_plan: object | None = None
    collision: object | None = None
    holds: dict | None = None

    @property
    def ok(self) -> bool:
        return self.status is Status.OK

    @property
    def duration_s(self) -> float:
        return sum(p.duration_s for p in self.phases)

    def check(self, rate_hz: float | None = None) -> VerifyReport:
        """Re-verify the returned trajectory from scratch with ``torso check``'s code (joint limits,
        coupling, speeds, recomputed torques, payload per phase, consistency).

        ``rate_hz``: None checks the returned table; a rate re-samples the retimed phases at that
        rate first (e.g. 5000 Hz for a denser look than the export).
        """
        if self.table is None:
            raise InvalidInputError("result", f"has no trajectory (status {self.status})")
        from torso_planner.verify.check import check_table
        torso = self.task.torso_model()
        table = self.table
        if rate_hz is not None:
            rate = number(rate_hz, "rate_hz", lo=1.0, hi=1e5, unit="Hz")
            table = _assemble(torso, self.phases, (models.dynamics(torso, 0.0), models.dynamics(torso, float(self.task.payload_kg))),
                              rate)
        return check_table(table, torso, task_payload_kg=float(self.task.payload_kg),
                           min_rate_hz=min(100.0, float(rate_hz or 100.0)), phases=task_phases(self.task),
                           **self.task.robustness().check_kwargs(self.task.payload_kg)).report

    def summary(self) -> dict:
        """A JSON-ready summary: status, reason, durations, peak torque ratio, timings."""
        return {
            "status": str(self.status), "reason": self.reason,
            "object_distance_m": self.task.object_distance_m, "payload_kg": self.task.payload_kg,
            "grasp_tcp_m": None if self.grasp is None else [round(float(v), 4) for v in self.grasp.tcp],
            "phases": [{"name": p.name, "status": str(p.status), "duration_s": round(p.duration_s, 4),
                        "payload_kg": p.payload_kg, "direct": p.planner_direct,
                        "validity_checks": p.n_validity_checks} for p in self.phases],
            "duration_s": round(self.duration_s, 4),
            "peak_tau_ratio": None if self.peak_tau_ratio is None else [round(v, 4) for v in self.peak_tau_ratio],
            "timings_s": {k: round(v, 6) for k, v in self.timings.items()},
        } | ({} if self.task.scene is None else {
            "scene": self.task.scene_obj().name, "place": self.task.place,
            "collision": None if self.collision is None else {
                "ok": self.collision.ok, "min_clearance_m": round(self.collision.min_clearance_m, 6),
                "min_evaluated_m": round(self.collision.min_evaluated_m, 6),
                "required_m": self.collision.required_m, "phase": self.collision.phase,
                "part": self.collision.part, "obstacle": self.collision.obstacle}})


def _fail(status, reason, task, grasp, phases, timings, t0):
    timings = dict(timings, total_s=time.perf_counter() - t0)
    log.info("lift %s: %s", status, reason)
    return LiftResult(status, reason, task, grasp, tuple(phases), None, timings)


def task_models(task: LiftTask):
    """The models a task is solved with: (torso, margins, torque limits, (robustness of the approach,
    of the lift), (workspace of the approach load case, of the lift load case))."""
    torso = task.torso_model()
    margins = task.margins_obj()
    tau_limits = torso.tau_limits_nm
    load_a, load_l = task.load_cases()
    return (torso, margins, tau_limits, (task.robustness(0.0), task.robustness()),
            (models.workspace(torso, load_a, tau_limits, margins), models.workspace(torso, load_l, tau_limits, margins)))


def solve_lift(task: LiftTask, *, export_rate_hz: float = 1000.0) -> LiftResult:
    """Solve a lift task; never raises for expected failures (see ``LiftResult.status``)."""
    if task.scene is not None:
        from torso_planner.tasks.scene_lift import solve_scene_lift
        return solve_scene_lift(task, export_rate_hz=export_rate_hz)
    t0 = time.perf_counter()
    timings: dict = {}
    torso, margins, tau_limits, (rob_a, rob_l), (ws_a, ws_l) = task_models(task)
    lo, hi = torso.q1_range_rad
    az = _azimuth_in_range(math.radians(task.object_azimuth_deg), lo, hi)
    if az is None:
        return _fail(Status.GOAL_UNREACHABLE, f"object azimuth {task.object_azimuth_deg:g} deg (mod 360) is outside "
                     f"the q1 range [{math.degrees(lo):g}, {math.degrees(hi):g}] deg", task, None, [], timings, t0)
    stand_q = np.radians(task.stand_pose_deg)
    stand = torso.fk(stand_q)
    for ws, case in ((ws_a, "approach"), (ws_l, "lift")):
        if not ws.valid(stand):
            return _fail(Status.START_INVALID, f"start is infeasible for the {case} load case: {ws.explain(stand).message}",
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
        return _fail(Status.GOAL_UNREACHABLE, reason, task, grasp, [], timings, t0)

    dyn_a = models.dynamics(torso, 0.0)
    dyn_l = models.dynamics(torso, float(task.payload_kg))
    dyn_l_ends = tuple(models.dynamics(torso, m) for m in rob_l.payload_ends_kg)
    phases = []
    approach = motion_phase("approach", ws_a, dyn_a, torso, tau_limits, stand, grasp.tcp, 0.0, az, task, 0.0, rob_a)
    phases.append(approach)
    if approach.status is not Status.OK:
        return _fail(approach.status, approach.reason, task, grasp, phases, _sum_timings(timings, phases), t0)
    # the grasp: at rest at the grasp pose, holding the payload; static torques must be inside the limits
    qg = approach.joint_path.q[-1]
    dwell_rep = verify(np.array([0.0, task.grasp_dwell_s]), np.vstack([qg, qg]), np.zeros((2, 3)), np.zeros((2, 3)),
                       torso, dyn_l_ends, tau_limits, tau_shift_nm=rob_l.shift_nm(torso, np.vstack([qg, qg])[:, 1:3]))
    grasp_phase = PhaseResult(name="grasp", payload_kg=task.payload_kg,
                              status=Status.OK if dwell_rep.ok else Status.VERIFY_FAILED,
                              reason="" if dwell_rep.ok else f"grasp: {dwell_rep.violations[0].message}",
                              duration_s=task.grasp_dwell_s, verify=dwell_rep)
    phases.append(grasp_phase)
    if not dwell_rep.ok:
        return _fail(Status.VERIFY_FAILED, grasp_phase.reason, task, grasp, phases, _sum_timings(timings, phases), t0)
    lift = motion_phase("lift", ws_l, dyn_l_ends, torso, tau_limits, grasp.tcp, stand, az, az, task, task.payload_kg,
                         rob_l)
    phases.append(lift)
    if lift.status is not Status.OK:
        return _fail(lift.status, lift.reason, task, grasp, phases, _sum_timings(timings, phases), t0)

    table = _assemble(torso, phases, (dyn_a, dyn_l), export_rate_hz)
    # the exported table is checked by the same code as `torso check` (coupling q4, FK of the TCP
    # columns, payload per phase, sampling, rest at the ends, recomputed torques, q/dq/ddq consistency)
    from torso_planner.verify.check import check_table
    tc = time.perf_counter()
    final = check_table(table, torso, task_payload_kg=float(task.payload_kg), min_rate_hz=min(export_rate_hz, 100.0),
                        torque_rate_limit_nm_s=task.torque_rate_nm_s, phases=task_phases(task),
                        **rob_l.check_kwargs(task.payload_kg))
    if not final.ok:
        v = final.violations[0]
        return _fail(Status.VERIFY_FAILED, f"exported trajectory failed its check: {v.message}", task, grasp, phases,
                     _sum_timings(timings, phases), t0)
    peak = tuple(float(max(p.verify.tau_ratios[i] for p in phases)) for i in range(2))
    timings = _sum_timings(timings, phases)
    timings["check_s"] = time.perf_counter() - tc
    timings["total_s"] = time.perf_counter() - t0
    return LiftResult(Status.OK, "", task, grasp, tuple(phases), table, timings, peak)


def _azimuth_in_range(az_rad: float, lo: float, hi: float) -> float | None:
    """The q1 angle equivalent to ``az_rad`` (mod 2 pi) inside [lo, hi] closest to 0, or None."""
    cands = [az_rad + 2.0 * math.pi * k for k in range(-3, 4)]
    ok = [a for a in cands if lo <= a <= hi]
    return min(ok, key=abs) if ok else None


def _sum_timings(timings, phases):
    out = dict(timings)
    out["plan_s"] = sum(p.plan_timings.get("total_s", 0.0) for p in phases)
    out["retime_s"] = sum(p.retime_s for p in phases)
    out["verify_s"] = sum((p.verify.elapsed_s if p.verify is not None else 0.0) for p in phases)
    return out


def task_phases(task: LiftTask) -> tuple[str, ...]:
    """The phase names of a task's trajectory, in order."""
    return phases_of(task.scene, task.place)


def _assemble(torso: Torso, phases, dyns, rate_hz: float) -> TrajectoryTable:
    """Concatenate the phases, sampled at ``rate_hz`` (each phase including its end point).

    ``dyns``: the models without and with the payload; a dwell holds the previous phase's end pose."""
    parts = []
    t_offset = 0.0
    prev_q = None
    for ph in phases:
        if ph.trajectory is not None:
            n = max(2, int(math.ceil(ph.duration_s * rate_hz)) + 1)
            tt = np.linspace(0.0, ph.duration_s, n)
            q, qd, qdd = ph.trajectory.sample(tt)
            prev_q = ph.joint_path.q[-1]
        else:   # the dwell, at the end of the previous motion
            n = max(2, int(math.ceil(ph.duration_s * rate_hz)) + 1)
            tt = np.linspace(0.0, ph.duration_s, n)
            q, qd, qdd = np.tile(prev_q, (n, 1)), np.zeros((n, 3)), np.zeros((n, 3))
        tau = dyns[0 if ph.payload_kg == 0.0 else 1].inverse_dynamics(q, qd, qdd)[:, 1:]
        part = [tt + t_offset, np.full(tt.shape, ph.name, dtype=object), np.full(tt.shape, ph.payload_kg),
                q, qd, qdd, tau]
        if parts:
            # Two phases meet at rest at one time stamp, where the acceleration jumps (e.g. from the
            # dwell's 0 to the lift's first push). Keep the sample whose acceleration is larger, so
            # that the jump is seen by the step after it; the other value is seen by its own phase's
            # neighbouring samples.
            prev = parts[-1]
            if np.abs(qdd[0]).max() > np.abs(prev[5][-1]).max():
                parts[-1] = [a[:-1] for a in prev]
            else:
                part = [a[1:] for a in part]
        parts.append(part)
        t_offset += ph.duration_s
    t = np.concatenate([p[0] for p in parts])
    q3 = np.vstack([p[3] for p in parts])
    qd3 = np.vstack([p[4] for p in parts])
    qdd3 = np.vstack([p[5] for p in parts])
    full = lambda a: np.column_stack([a, -(a[:, 1] + a[:, 2])])  # noqa: E731
    return TrajectoryTable(t_s=t, phase=np.concatenate([p[1] for p in parts]),
                           payload_kg=np.concatenate([p[2] for p in parts]),
                           tcp=torso.fk(q3[:, 1:]), q=full(q3), dq=full(qd3), ddq=full(qdd3),
                           tau=np.vstack([p[6] for p in parts]))


def with_overrides(task: LiftTask, **kw) -> LiftTask:
    """A copy of ``task`` with some fields replaced (None values are ignored); a stand pose or reach
    that came from the robot follows a new ``torso``."""
    over = {k: v for k, v in kw.items() if v is not None}
    d = task.to_dict()
    d.update(over)
    if isinstance(over.get("torso"), Torso):
        d["torso"] = over["torso"]
    if isinstance(over.get("margins"), Margins):
        d["margins"] = over["margins"]
    return LiftTask.from_dict(d)
