"""Pick (and place) in a scene: the TCP paths of every motion phase, each certified (docs/scenes.md §6).

Phases (states (q1, x, z); q1 faces the object, then the place target):

1. ``approach``: stand -> grasp pose, upper body only, the object an obstacle of the torso;
2. ``lift-off``: grasp pose -> ``lift_off_m`` straight up, payload held. The payload leaves its
   support (the floor or the solid it stands on), so its distance to the support starts at 0;
   this edge is certified apart (``torso_planner.tasks.vertical_edge``): the links and chest by conservative
   advancement, the payload's swept box (the box extended up by ``lift_off_m``) against every
   obstacle but the support;
3. ``lift``: lift-off pose -> stand, payload held. While the torso rises, the arms bring the payload
   from the grasp's offset to the carry offset (``CollisionGeometry.payload_forward_m/up_m``), in
   proportion to the TCP's rise (``torso_planner.world.payload.PayloadHold`` with the progress measured along z):
   moving back at one height keeps the payload where the grasp held it; if the payload at the
   carry offset collides at the standing pose (with the robot's own base, say), the lift ends at
   the valid pose nearest to it (5 mm grid, within 0.4 m);
4. with a place target: ``carry``: that pose -> pre-place pose (``lift_off_m`` above the place
   pose), the arms going from the carry offset to the place offset; ``set-down`` (the mirror of
   lift-off onto the target's support, fixed offset) and ``return``: place pose -> stand, upper
   body only, the placed object an obstacle.

Grasp and place poses are ``torso_planner.tasks.grasp.choose_grasp``'s (workspace-optimal within the arms'
reach disc around the object or the place target; scene-blind): a pose in collision is a status
naming the obstacle. Every offset the hands take lies in the reach disc (its ends do, the disc is
convex). Expected failures are statuses with a reason.

The phases are TCP paths with certified edges; retiming them is ``torso_planner.tasks.phase``'s job (the lift
task, see the integration note in docs/scenes.md §6).
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace

import numpy as np

from torso_planner.model.load import Load
from torso_planner.model.margins import Margins
from torso_planner.model.torso import Torso
from torso_planner.workspace.workspace import Workspace
from torso_planner.errors import InvalidInputError
from torso_planner.model.reach import ReachModel
from torso_planner.validate import finite_scalar
from torso_planner.world.clearance import SceneClearance
from torso_planner.world.obstacles import Obstacles
from torso_planner.world.payload import PayloadHold
from torso_planner.world.robot_model import RobotCollisionModel
from torso_planner.world.scene import Scene, support_of

from torso_planner.tasks.grasp import choose_grasp
from torso_planner.plan.joint_path import JointPath
from torso_planner.plan.joint_path import recheck
from torso_planner.plan.scene_joint_path import blend_corners, certify_phase_spline, scene_joint_path
from torso_planner.plan.registry import DEFAULT_PLANNER, check_planner_name
from torso_planner.plan.scene_check import DEFAULT_MARGIN_M, DEFAULT_VERTEX_EXTRA_M, SceneCheck
from torso_planner.plan.scene_plan import ScenePlanResult, plan_in_scene
from torso_planner.status import Status
from torso_planner.tasks.vertical_edge import vertical_support_edge



@dataclass(frozen=True)
class ScenePhase:
    """One motion phase: name, status, reason, path (K, 3) (q1, x, z) or None, whether the payload is
    held, whether the straight edge was valid, the planner's result (None for the certified vertical
    edges), the joint path the retimer would follow (``torso_planner.plan.scene_joint_path``) and whether its
    cubic spline was certified to keep half the clearance margin (None: not checked), and the
    clearance margin [m] its edges were certified with (``margin_m``; a replacement spline along the
    same edges, a piece of a phase split at a corner by ``torso_planner.tasks.corner_split``, is certified to keep
    all of it; None: splines not checked)."""

    name: str
    status: Status
    reason: str
    path: np.ndarray | None
    held: bool
    straight_valid: bool
    plan: ScenePlanResult | None = None
    time_s: float = 0.0
    joint_path: JointPath | None = None
    spline_certified: bool | None = None
    clearance: SceneClearance | None = None
    hold: object | None = None
    support: str | None = None
    margin_m: float | None = None


@dataclass(frozen=True)
class SceneTaskResult:
    """Outcome of ``plan_scene_task``: the phases in order (the first failed phase ends the list).

    Attributes:
        status, reason: ``Status.OK`` when every phase is planned; else the failing phase's.
        phases: the ``ScenePhase`` list.
        grasp_tcp: (2,) grasp pose (x, z) [m] or None.
        payload_offset_m: (forward, up) of the payload centre from the TCP once held [m] or None.
        support: name of the object's support ("floor" or a solid).
        timings: total_s.
    """

    status: Status
    reason: str
    phases: tuple[ScenePhase, ...]
    grasp_tcp: np.ndarray | None = None
    payload_offset_m: tuple[float, float] | None = None
    support: str = ""
    timings: dict = field(default_factory=dict)

    @property
    def ok(self) -> bool:
        return self.status is Status.OK

    @property
    def straight_invalid_fraction(self) -> float:
        """Fraction of the *planned* phases whose straight edge is invalid (NaN without phases)."""
        planned = [p for p in self.phases if p.plan is not None]
        return float(np.mean([not p.straight_valid for p in planned])) if planned else math.nan


SELF_NEED_EXTRA_M = 0.001
"""Grasp and place poses keep this much [m] more than the states' payload-self clearance (rounding)."""


def payload_chest_keep_clear(model: RobotCollisionModel, distance_m: float, centre_height_m: float, need_m: float):
    """``choose_grasp``'s ``keep_clear`` for a payload held where it stands: (slack, describe).

    The payload box's centre is the object's (``distance_m`` from the q1 axis, ``centre_height_m``
    above the floor); the chest block translates with the TCP (x, z). Both turn with q1 and the chest
    is wider than the box, so their distance is the one of two rectangles in the sagittal plane,
    exact, and 1-Lipschitz in the TCP; the slack is that distance less ``need_m``."""
    g = model.geometry
    hf = g.payload_half_depth_m + g.chest_half_depth_m
    hu = g.payload_half_height_m + g.chest_half_height_m
    up = centre_height_m - model.hip_height_m

    def slack(p):
        p = np.asarray(p, float).reshape(-1, 2)
        gf = np.abs(distance_m - p[:, 0] - g.chest_forward_m) - hf
        gu = np.abs(up - p[:, 1] - g.chest_up_m) - hu
        return np.hypot(np.maximum(gf, 0.0), np.maximum(gu, 0.0)) - need_m

    def describe(v):
        if v is None:
            return f"keeps the payload {need_m * 1e3:.0f} mm from the robot's chest"
        return f"the payload is {max(v + need_m, 0.0) * 1e3:.1f} mm from the robot's chest (needs {need_m * 1e3:.0f} mm)"
    return slack, describe


def plan_scene_task(scene: Scene, payload_kg: float = 10.0, *, place: str | None = None, torso: Torso | None = None,
                    margins: Margins | None = None, reach: ReachModel | None = None, planner: str = DEFAULT_PLANNER,
                    seed: int = 0, time_limit_s: float = 1.0, margin_m: float = DEFAULT_MARGIN_M,
                    vertex_extra_m: float = DEFAULT_VERTEX_EXTRA_M, lift_off_m: float | None = None,
                    allow_direct: bool = True, stand_q_deg=None, max_iterations: int | None = None,
                    certify_splines: bool = True, blend_corners_m: float = 0.0,
                    objective: str | None = None, vertex_cost_s: float | None = None) -> SceneTaskResult:
    """Plan the phases of picking the scene's object (and placing it on target ``place``).

    Args:
        scene: a scene with an object.
        payload_kg: the object's mass [kg] (the lift load case is upper body + payload).
        place: a place target name of the scene, or None (lift back to the standing pose).
        torso, margins, reach: the robot (default Justin), workspace margins (default) and reach model
            (default: the robot's); the grasp height is the object's centre height.
        planner, seed, time_limit_s, max_iterations, allow_direct, objective, vertex_cost_s: per phase,
            as ``plan_in_scene``.
        margin_m, vertex_extra_m: collision clearance of edges and extra for states [m].
        lift_off_m: height of the certified vertical edges at grasp and set-down [m]
            (default ``margin_m + vertex_extra_m + 0.01``).
        stand_q_deg: standing pose (q2, q3) [deg] (default: the robot's, else justin's).
        certify_splines: map every phase to the joint path the retimer follows and certify that its
            cubic spline keeps ``margin_m / 2`` (links and chest only for the vertical edges, whose
            payload is covered by the swept box); a phase whose spline fails is ``PATH_INVALID``.
        blend_corners_m: the joint path of a planned phase with corners rounds them
            (``torso_planner.plan.scene_joint_path.blend_corners``, up to this radius [m]) when the rounded
            spline keeps the full ``margin_m`` and stays in the workspace; else it keeps the
            vertices (0, the default: never round). Sharp corners make the torque-rate limited
            retiming slow, but rounding does not always help: measured (10 kg, seed 0) the
            under-table lift retimes to 7.7 s with 0.05 m instead of 15.2 s, the place-shelf carry
            to 125 s instead of 15.6 s (its averaging window grows), so it is off by default. The lift
            task retimes slow phases again instead (``torso_planner.tasks.corner_split``: a sparser spline along
            the same edges or a split at the corners; under the table 1.98 s, seed 0).
    """
    t0 = time.perf_counter()
    if not isinstance(scene, Scene):
        raise InvalidInputError("scene", f"expected a Scene, got {type(scene).__name__}")
    if scene.object is None:
        raise InvalidInputError("scene", f"scene {scene.name!r} has no [object] to pick")
    check_planner_name(planner)
    payload_kg = finite_scalar(payload_kg, "payload_kg", nonnegative=True)
    torso = Torso.justin() if torso is None else torso
    margins = Margins() if margins is None else margins
    reach = reach or getattr(torso, "reach", None) or ReachModel()
    target = scene.place(place) if place is not None else None
    margin_m = finite_scalar(margin_m, "margin_m", nonnegative=True)
    blend_corners_m = finite_scalar(blend_corners_m, "blend_corners_m", nonnegative=True)
    lift_off_m = (margin_m + vertex_extra_m + 0.01) if lift_off_m is None else \
        finite_scalar(lift_off_m, "lift_off_m", positive=True)
    stand = stand_q_deg or getattr(torso, "stand_q_deg", None) or Torso.justin().stand_q_deg
    stand_xz = torso.fk(np.radians(np.asarray(stand, float)))
    model = RobotCollisionModel.default(torso, reach).holding_object(scene.object)
    task = _TaskPlanner(t0, scene, torso, reach, model,
                        Workspace(torso, Load.carried(torso), torso.tau_limits_nm, margins),
                        Workspace(torso, Load.carried(torso, payload_kg), torso.tau_limits_nm, margins), stand_xz,
                        margin_m, vertex_extra_m, lift_off_m, certify_splines, blend_corners_m,
                        dict(planner=planner, seed=seed, time_limit_s=time_limit_s, allow_direct=allow_direct,
                             max_iterations=max_iterations, objective=objective, vertex_cost_s=vertex_cost_s))
    return task.plan(target)


@dataclass
class _TaskPlanner:
    """One pick (and place) being planned by ``plan_scene_task``: the robot, its two load cases'
    workspaces (``approach_ws``: upper body only; ``lift_ws``: with the payload), the standing TCP
    (x, z), the settings (``plan_kw``: ``plan_in_scene``'s) and the phases so far. Not a result
    (it grows while the phases are planned), hence not frozen."""

    t0: float
    scene: Scene
    torso: Torso
    reach: ReachModel
    model: RobotCollisionModel
    approach_ws: Workspace
    lift_ws: Workspace
    stand_xz: np.ndarray
    margin_m: float
    vertex_extra_m: float
    lift_off_m: float
    certify_splines: bool
    blend_corners_m: float
    plan_kw: dict
    phases: list = field(default_factory=list)

    def __post_init__(self):
        self.ckw = dict(margin_m=self.margin_m, vertex_extra_m=self.vertex_extra_m)
        self.scene_obst = Obstacles.from_scene(self.scene)
        self.carry = (self.model.geometry.payload_forward_m, self.model.geometry.payload_up_m)
        # the held payload must keep the states' clearance plus the self margin from the chest
        self.self_need = self.margin_m + self.vertex_extra_m + self.model.self_margin_m + SELF_NEED_EXTRA_M

    def done(self, status, reason, **extra) -> SceneTaskResult:
        return SceneTaskResult(status, reason, tuple(self.phases), timings={"total_s": time.perf_counter() - self.t0},
                               **extra)

    def failed(self, info: dict) -> SceneTaskResult:
        """The result ending at the last phase, which failed."""
        return self.done(self.phases[-1].status, self.phases[-1].reason, **info)

    def grasp_at(self, distance_m: float, centre_height_m: float):
        """``choose_grasp`` for a payload whose centre is ``distance_m`` from the q1 axis, ``centre_height_m`` high."""
        return choose_grasp(replace(self.reach, grasp_height_m=centre_height_m), distance_m, self.approach_ws,
                            self.lift_ws, keep_clear=payload_chest_keep_clear(self.model, distance_m, centre_height_m,
                                                                              self.self_need))

    def held_check(self, hold) -> SceneCheck:
        return SceneCheck(self.lift_ws, SceneClearance(self.model, self.scene_obst, held=True, payload_offset_m=hold),
                          **self.ckw)

    def plan(self, target) -> SceneTaskResult:
        """The pick's phases, then (``target``: a place target, or None) the place's."""
        obj = self.scene.object
        support = support_of(self.scene, obj.as_box())
        if not support:
            return self.done(Status.GOAL_UNREACHABLE,
                             "the object stands on nothing (neither the floor nor a solid's top)")
        grasp = self.grasp_at(obj.distance_m, obj.centre_m[2])
        if not grasp.feasible:
            return self.done(Status.GOAL_UNREACHABLE, f"no grasp pose: {grasp.reason}", support=support)
        g_xz = np.asarray(grasp.tcp, float)
        offset = (obj.distance_m - float(g_xz[0]), obj.centre_m[2] - self.reach.hip_height_m - float(g_xz[1]))
        info = dict(grasp_tcp=g_xz, payload_offset_m=offset, support=support)
        failed, stand_held = self.pick(g_xz, offset, support, info)
        if failed is not None:
            return failed
        if target is None:
            return self.done(Status.OK, f"picked from the {support} in {len(self.phases)} phases", **info)
        return self.place(target, stand_held, support, info)

    def pick(self, g_xz, offset, support: str, info: dict):
        """Approach, lift-off and lift from grasp pose ``g_xz`` holding the payload at ``offset``:
        (the failed result or None, the standing state holding the payload)."""
        q1_obj = self.scene.object.azimuth_rad
        approach = SceneCheck(self.approach_ws, SceneClearance(self.model, Obstacles.from_scene(self.scene,
                                                                                                include_object=True)),
                              **self.ckw)
        stand_obj = np.array([q1_obj, *self.stand_xz])
        grasp_state = np.array([q1_obj, *g_xz])
        if not self.planned("approach", approach, stand_obj, grasp_state, False):
            return self.failed(info), None
        if not self.vertical("lift-off", q1_obj, g_xz, True, support, self.scene_obst, offset):
            return self.failed(info), None
        lifted_state = grasp_state + [0.0, 0.0, self.lift_off_m]
        stand_held = self.held_check(PayloadHold(self.carry)).nearest_valid_state(q1_obj, self.stand_xz)
        if stand_held is None:
            return self.done(Status.GOAL_UNREACHABLE, "lift: no valid pose holding the payload within 0.4 m of the "
                             f"standing pose ({self.held_check(PayloadHold(self.carry)).state_problem(stand_obj)})",
                             **info), None
        # the arms bring the payload in as the TCP rises (progress by height): moving back at one height
        # keeps the payload where the grasp held it, so it can leave a table's underside first
        lift_hold = PayloadHold(offset, self.carry, (0.0, 0.0, float(lifted_state[2])),
                                (0.0, 0.0, float(stand_held[2])))
        if not self.planned("lift", self.held_check(lift_hold), lifted_state, stand_held, True):
            return self.failed(info), None
        return None, stand_held

    def place(self, target, stand_held, support: str, info: dict) -> SceneTaskResult:
        """Carry from ``stand_held``, set-down on place target ``target`` and return (after the pick)."""
        q1_t = _q1_in_range(self.torso, math.atan2(target.centre_m[1], target.centre_m[0]))
        if q1_t is None:
            return self.done(Status.GOAL_UNREACHABLE,
                             f"place target {target.name!r}: its azimuth is outside the q1 range", **info)
        d_t = math.hypot(target.centre_m[0], target.centre_m[1])
        placed_box = self.scene.object.as_box(target.centre_m, "object")
        t_support = support_of(self.scene, placed_box)
        if not t_support:
            return self.done(Status.GOAL_UNREACHABLE,
                             f"place target {target.name!r}: the object would stand on nothing", **info)
        pg = self.grasp_at(d_t, target.centre_m[2])
        if not pg.feasible:
            return self.done(Status.GOAL_UNREACHABLE, f"place target {target.name!r} out of reach: {pg.reason}", **info)
        p_xz = np.asarray(pg.tcp, float)
        place_off = (d_t - float(p_xz[0]), target.centre_m[2] - self.reach.hip_height_m - float(p_xz[1]))
        pre = np.array([q1_t, p_xz[0], p_xz[1] + self.lift_off_m])
        carry_hold = PayloadHold(self.carry, place_off, tuple(stand_held), tuple(pre))
        if not self.planned("carry", self.held_check(carry_hold), stand_held, pre, True):
            return self.failed(info)
        if not self.vertical("set-down", q1_t, p_xz, False, t_support, self.scene_obst, place_off):
            return self.failed(info)
        placed = Obstacles.from_solids(list(self.scene.solids) + [placed_box])
        retreat = SceneCheck(self.approach_ws, SceneClearance(self.model, placed), **self.ckw)
        if not self.planned("return", retreat, np.array([q1_t, *p_xz]), np.array([q1_t, *self.stand_xz]), False):
            return self.failed(info)
        return self.done(Status.OK, f"picked from the {support}, placed on {t_support!r} in {len(self.phases)} phases",
                         **info)

    def spline(self, name, clearance, path, ws=None):
        """(joint path, certified, failure reason or ""); corners blended when that certifies (the
        full margin and, with ``ws``, the workspace), else the path's own vertices (half the margin)."""
        if self.certify_splines and ws is not None and self.blend_corners_m > 0.0 and path.shape[0] > 2:
            try:
                jb = scene_joint_path(self.torso, blend_corners(self.torso, path, radius_m=self.blend_corners_m))
            except InvalidInputError:            # a blend out of reach: keep the corners
                jb = None
            if jb is not None and recheck(ws, jb)[0] and certify_phase_spline(clearance, jb, self.margin_m).valid:
                return jb, True, ""
        jp = scene_joint_path(self.torso, path)
        if not self.certify_splines:
            return jp, None, ""
        v = certify_phase_spline(clearance, jp, 0.5 * self.margin_m)
        return jp, v.valid, "" if v.valid else f"{name}: the joint spline through the path is not certified: {v.reason}"

    def planned(self, name, check, a, b, held) -> bool:
        """Plan phase ``name`` from state ``a`` to ``b`` (``plan_in_scene``) and append it; whether it is OK."""
        ts = time.perf_counter()
        r = plan_in_scene(check, a, b, **self.plan_kw)
        status, reason, jp, cert = r.status, f"{name}: {r.reason}", None, None
        if r.ok:
            jp, cert, why = self.spline(name, check.clearance, r.path, check.ws)
            if why:
                status, reason = Status.PATH_INVALID, why
        self.phases.append(ScenePhase(name, status, reason, r.path, held, r.straight_valid, r,
                                      time.perf_counter() - ts, jp, cert, check.clearance,
                                      check.clearance.payload_offset_m if held else None,
                                      margin_m=self.margin_m if self.certify_splines else None))
        return status is Status.OK

    def vertical(self, name, q1, low_xz, up: bool, sup: str, obstacles, off) -> bool:
        """Certify the vertical phase ``name`` at ``low_xz`` (up from it, or down to it) and append it;
        whether it is OK."""
        ts = time.perf_counter()
        ok, why = vertical_support_edge(self.model, self.lift_ws, obstacles, sup, q1, low_xz, self.lift_off_m, off,
                                        self.margin_m)
        low = np.array([q1, low_xz[0], low_xz[1]])
        high = low + [0.0, 0.0, self.lift_off_m]
        path = np.stack([low, high] if up else [high, low])
        jp, cert, reason = None, None, f"{name}: " + ("certified vertical edge" if ok else why)
        body = SceneClearance(self.model, obstacles, held=False)
        if ok:
            jp, cert, swhy = self.spline(name, body, path)
            if swhy:
                ok, reason = False, swhy
        self.phases.append(ScenePhase(name, Status.OK if ok else Status.PATH_INVALID, reason, path if ok else None,
                                      True, ok, None, time.perf_counter() - ts, jp, cert, body,
                                      tuple(map(float, off)), sup))
        return ok


def _q1_in_range(torso: Torso, az: float) -> float | None:
    lo, hi = torso.q1_range_rad
    best = None
    for k in range(-2, 3):
        a = az + 2.0 * math.pi * k
        if lo <= a <= hi and (best is None or abs(a) < abs(best)):
            best = a
    return best
