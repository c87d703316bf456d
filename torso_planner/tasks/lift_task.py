"""The lift-from-floor task as data: ``LiftTask`` (every parameter, serializable to JSON/TOML-like
dicts), its phases and the models it is solved with. Building a task is separate from solving it
(``torso_planner.tasks.lift.solve_lift``)."""
from __future__ import annotations

import math
from dataclasses import dataclass, fields


from torso_planner.errors import InvalidInputError
from torso_planner.model.load import Load
from torso_planner.model.margins import Margins
from torso_planner.model.robot_file import torso_to_dict
from torso_planner.model.torso import Torso
from torso_planner.retime.robust import Robustness
from torso_planner.tasks.grasp import ReachModel
from torso_planner.tasks.task_settings import (MAX_ACCEL_RAD_S2, MAX_DWELL_S, MAX_GRIDPOINTS, MAX_TAU_LIMIT_NM,
                                               MAX_TIME_LIMIT_S, MIN_DWELL_S, TaskSettings, check_settings)
from torso_planner.validate import number, text
from torso_planner.verify.check_basis import MAX_PAYLOAD_KG
from torso_planner.verify.sidecar import phases_of
from torso_planner.workspace import cache as models
from torso_planner.world import Scene, load_scene

__all__ = ["LiftTask", "object_position", "task_models", "task_phases", "with_overrides", "MAX_DISTANCE_M",
           "MAX_ACCEL_RAD_S2", "MAX_DWELL_S", "MAX_GRIDPOINTS", "MAX_TAU_LIMIT_NM", "MAX_TIME_LIMIT_S", "MIN_DWELL_S"]

MAX_DISTANCE_M = 100.0
"""Largest |object distance| accepted [m] (anything beyond the arms is unreachable anyway)."""


@dataclass(frozen=True)
class LiftTask(TaskSettings):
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
        retime_method: the torque-rate limited retiming: "optimal" (near time-optimal linear programs,
            ``torso_planner.retime.rate_lp``) or "smooth" (TOPP-RA's law averaged over the window its
            largest torque step needs); with an acceleration limit always "smooth".
        torso: the robot: a shipped name ("justin"), a robot file path, or a ``Torso`` (a table in
            a task file); ``robot()`` builds it.
        reach: the reach model of the grasp (None: the robot's, ``Torso.reach``, filled in at
            construction like ``stand_q_deg``).
        scene: None (the empty world: today's lift from the floor at ``object_distance_m``,
            ``object_azimuth_deg``), or a scene with an object to pick: a shipped scene name
            ("in-bin"), a scene file path, or a scene table (``torso_planner.world.Scene.from_dict``; a ``Scene``
            is accepted too). The scene's object replaces ``object_distance_m`` and
            ``object_azimuth_deg``: they are set to the object's distance and azimuth (rounded to
            1e-9 m and 1e-9 deg), whatever was given, so that a written task records where the
            object really is; the phases are planned in (q1, x, z) among its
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
    retime_method: str = "optimal"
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
        check_settings(self)
        set_("object_azimuth_deg", number(self.object_azimuth_deg, "object_azimuth_deg", lo=-3600.0, hi=3600.0,
                                          unit="deg"))
        set_("grasp_dwell_s", number(self.grasp_dwell_s, "grasp_dwell_s", lo=MIN_DWELL_S, hi=MAX_DWELL_S, unit="s"))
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
        robot = self.robot()                        # a bad name or file fails here, by name
        if self.reach is None and robot.reach is None:
            raise InvalidInputError("reach", f"the robot {robot.name!r} has no reach model ([reach] table of its "
                                             "file) and the task gives none")
        if self.stand_q_deg is None and robot.stand_q_deg is None:
            raise InvalidInputError("stand_q_deg", f"the robot {robot.name!r} has no standing pose ([stand] table "
                                                   "of its file) and the task gives none")
        set_("_scene", _resolve_scene(self.scene, self.place))
        if self._scene is not None:      # the scene places the object: the task records where it is
            distance_m, azimuth_deg = object_position(*self._scene.object.centre_m[:2])
            set_("object_distance_m", distance_m)
            set_("object_azimuth_deg", azimuth_deg)
        if self.objective is not None:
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

    def robustness(self, payload_kg: float | None = None) -> Robustness:
        """What the retimed phases must tolerate when carrying ``payload_kg`` (default: the task's;
        0 for the approach, whose upper body is known)."""
        return self.robustness_of(self.payload_kg if payload_kg is None else payload_kg)

    def payload_tolerance_applied_kg(self, payload_kg: float | None = None) -> float:
        """The payload tolerance [kg] the retiming applies when carrying ``payload_kg`` (default: the task's)."""
        return self.tolerance_kg(self.payload_kg if payload_kg is None else payload_kg)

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

    def to_dict(self) -> dict:
        d = {f.name: getattr(self, f.name) for f in fields(self)}
        d["margins"] = self.margins if isinstance(self.margins, str) else self.margins.as_dict()
        from_robot = getattr(self, "_from_robot", ())
        d["stand_q_deg"] = None if "stand_q_deg" in from_robot else list(self.stand_q_deg)
        d["reach"] = None if "reach" in from_robot else self.reach.as_dict()
        if isinstance(self.torso, Torso):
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


def object_position(x_m: float, y_m: float) -> tuple[float, float]:
    """(distance [m], azimuth [deg]) of an object centre (x, y) [m] from the q1 axis, each rounded to
    1e-9 (as a task in a scene, and a sweep's run, record it)."""
    return round(math.hypot(x_m, y_m), 9), round(math.degrees(math.atan2(y_m, x_m)), 9)


def _resolve_scene(scene, place):
    """The validated ``Scene`` of a task (None for the empty world); the place target must be one of it."""
    if scene is None:
        if place is not None:
            raise InvalidInputError("place", f"a place target ({place!r}) needs a scene with place targets "
                                             "(--scene FILE|NAME)")
        return None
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


def task_models(task: LiftTask):
    """The models a task is solved with: (torso, margins, torque limits, (robustness of the approach,
    of the lift), (workspace of the approach load case, of the lift load case))."""
    torso = task.torso_model()
    margins = task.margins_obj()
    tau_limits = torso.tau_limits_nm
    load_a, load_l = task.load_cases()
    return (torso, margins, tau_limits, (task.robustness(0.0), task.robustness()),
            (models.workspace(torso, load_a, tau_limits, margins), models.workspace(torso, load_l, tau_limits, margins)))


def task_phases(task: LiftTask) -> tuple[str, ...]:
    """The phase names of a task's trajectory, in order."""
    return phases_of(task.scene, task.place)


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
