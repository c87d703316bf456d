"""Pick (and place) in a scene: the TCP paths of every motion phase, each certified (docs/scenes.md §6).

Phases (states (q1, x, z); q1 faces the object, then the place target):

1. ``approach``: stand -> grasp pose, upper body only, the object an obstacle of the torso;
2. ``lift-off``: grasp pose -> ``lift_off_m`` straight up, payload held. The payload leaves its
   support (the floor or the solid it stands on), so its distance to the support starts at 0;
   this edge is certified apart (``vertical_support_edge``): the links and chest by conservative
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
from torso_planner.world.distance import prism_box_distance, prism_cylinder_distance
from torso_planner.world.edge_check import CertifiedEdgeChecker
from torso_planner.world.obstacles import Obstacles
from torso_planner.world.payload import PayloadHold
from torso_planner.world.robot_model import RobotCollisionModel, RobotParts
from torso_planner.world.scene import Scene, support_of

from torso_planner.tasks.grasp import choose_grasp
from torso_planner.plan.joint_path import JointPath
from torso_planner.plan.joint_path import recheck
from torso_planner.plan.scene_joint_path import blend_corners, certify_phase_spline, scene_joint_path
from torso_planner.plan.registry import DEFAULT_PLANNER, check_planner_name
from torso_planner.plan.scene_plan import DEFAULT_MARGIN_M, DEFAULT_VERTEX_EXTRA_M, SceneCheck, ScenePlanResult, plan_in_scene
from torso_planner.status import Status
from torso_planner.plan.tcp_plan import segment_checker
from torso_planner.world import kernel

STAND_Q_DEG = (-10.0, 20.0)
"""Default standing pose (q2, q3) [deg] when the robot gives none (docs/model.md §3)."""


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


def vertical_support_edge(model: RobotCollisionModel, ws: Workspace, obstacles: Obstacles, support: str,
                          q1: float, tcp_low, rise_m: float, payload_offset_m, margin_m: float) -> tuple[bool, str]:
    """Certify the straight vertical TCP edge from ``tcp_low`` (x, z) up by ``rise_m`` with the payload held.

    Checks: the TCP segment is exact in ``ws``; links and chest (not the payload) keep ``margin_m``
    along the edge (conservative advancement); the payload keeps ``margin_m`` plus the self margin
    from the robot's own l2, l3 and chest (``_vertical_self_clearance``); the payload's swept box
    keeps ``margin_m`` from every obstacle except ``support`` (which it only leaves or approaches
    vertically). Returns (ok, reason).
    """
    x, z = float(tcp_low[0]), float(tcp_low[1])
    if not segment_checker(ws).valid_xz_segment(x, z, x, z + rise_m):
        return False, "the vertical edge leaves the load case's workspace"
    body = SceneClearance(model, obstacles, held=False)
    v = CertifiedEdgeChecker(body, margin_m).check((q1, x, z), (q1, x, z + rise_m))
    if not v.valid:
        return False, f"links or chest: {v.reason}"
    ok, why = _vertical_self_clearance(model, obstacles, q1, x, z, rise_m, payload_offset_m, margin_m)
    if not ok:
        return False, why
    parts = model.parts_tcp((q1, x, z), held=True, payload_offset_m=payload_offset_m)
    centre = parts.payload_centre.copy()
    centre[0, 2] += 0.5 * rise_m
    half = parts.payload_half_m + np.array([0.0, 0.0, 0.5 * rise_m])
    yaw = parts.yaw_rad
    names = obstacles.names
    m = obstacles.boxes.shape[0]
    for j, b in enumerate(obstacles.boxes):
        if names[j] != support and prism_box_distance(centre, half, yaw, b)[0] < margin_m:
            return False, f"the payload passes within {margin_m * 1e3:.0f} mm of {names[j]!r}"
    for k, c in enumerate(obstacles.cylinders):
        if names[m + k] != support and prism_cylinder_distance(centre, half, yaw, c)[0] < margin_m:
            return False, f"the payload passes within {margin_m * 1e3:.0f} mm of {names[m + k]!r}"
    if support != "floor" and centre[0, 2] - half[2] < margin_m:
        return False, "the payload passes within the margin of the floor"
    return True, ""


SELF_NEED_EXTRA_M = 0.001
"""Grasp and place poses keep this much [m] more than the states' payload-self clearance (rounding)."""
SELF_SAMPLES = 33
"""Samples of the payload-self distances along a vertical edge (their Lipschitz bound covers between)."""


def _vertical_self_clearance(model: RobotCollisionModel, obstacles: Obstacles, q1: float, x: float, z: float,
                             rise_m: float, payload_offset_m, margin_m: float) -> tuple[bool, str]:
    """Certify that the held payload keeps ``margin_m`` plus the self margin from the robot's own l2,
    l3 and chest along the vertical TCP edge (x, z) -> (x, z + rise_m) at fixed hold (ok, reason).

    The payload-self distances are sampled at ``SELF_SAMPLES`` points; between two samples each can
    fall by at most its rate bound (``torso_planner.world.kernel.self_speed_bounds``: per unit of the edge
    parameter) times half the spacing, so the sampled minimum less that amount is a proven lower bound."""
    held = SceneClearance(model, obstacles, held=True, payload_offset_m=payload_offset_m)
    t = np.linspace(0.0, 1.0, SELF_SAMPLES)
    states = np.column_stack([np.full_like(t, q1), np.full_like(t, x), z + rise_m * t])
    table = held.self_table(states, tcp=True)                      # (N, 3): l2, l3, chest
    v_links, v_chest = kernel.self_speed_bounds(q1, x, z, q1, x, z + rise_m, held.params)
    slack = 0.5 / (SELF_SAMPLES - 1) * np.array([v_links, v_links, v_chest])
    need = margin_m + held.self_margin_m
    low = table.min(axis=0) - slack
    if (low >= need).all():
        return True, ""
    k = int(np.argmin(low - need))
    return False, (f"the payload passes within {max(low[k], 0.0) * 1e3:.1f} mm of the robot's "
                   f"{RobotParts.SELF_PAIRS[k]} (needs {need * 1e3:.0f} mm: {margin_m * 1e3:.0f} mm + the "
                   f"{held.self_margin_m * 1e3:.0f} mm self margin)")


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
        stand_q_deg: standing pose (q2, q3) [deg] (default: the robot's, else (-10, 20)).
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
    stand = stand_q_deg or getattr(torso, "stand_q_deg", None) or STAND_Q_DEG
    stand_xz = torso.fk(np.radians(np.asarray(stand, float)))
    model = RobotCollisionModel.default(torso, reach).holding_object(scene.object)
    approach_ws = Workspace(torso, Load.carried(torso), torso.tau_limits_nm, margins)
    lift_ws = Workspace(torso, Load.carried(torso, payload_kg), torso.tau_limits_nm, margins)
    obj = scene.object
    q1_obj = obj.azimuth_rad
    phases: list[ScenePhase] = []
    kw = dict(planner=planner, seed=seed, time_limit_s=time_limit_s, allow_direct=allow_direct,
              max_iterations=max_iterations, objective=objective, vertex_cost_s=vertex_cost_s)
    ckw = dict(margin_m=margin_m, vertex_extra_m=vertex_extra_m)

    def done(status, reason, **extra):
        return SceneTaskResult(status, reason, tuple(phases), timings={"total_s": time.perf_counter() - t0}, **extra)

    support = support_of(scene, obj.as_box())
    if not support:
        return done(Status.GOAL_UNREACHABLE, "the object stands on nothing (neither the floor nor a solid's top)")
    # the held payload must keep the states' clearance plus the self margin from the chest
    self_need = margin_m + vertex_extra_m + model.self_margin_m + SELF_NEED_EXTRA_M
    grasp = choose_grasp(replace(reach, grasp_height_m=obj.centre_m[2]), obj.distance_m, approach_ws, lift_ws,
                         keep_clear=payload_chest_keep_clear(model, obj.distance_m, obj.centre_m[2], self_need))
    if not grasp.feasible:
        return done(Status.GOAL_UNREACHABLE, f"no grasp pose: {grasp.reason}", support=support)
    g_xz = np.asarray(grasp.tcp, float)
    offset = (obj.distance_m - float(g_xz[0]), obj.centre_m[2] - reach.hip_height_m - float(g_xz[1]))
    info = dict(grasp_tcp=g_xz, payload_offset_m=offset, support=support)

    def spline(name, clearance, path, ws=None):
        """(joint path, certified, failure reason or ""); corners blended when that certifies (the
        full margin and, with ``ws``, the workspace), else the path's own vertices (half the margin)."""
        if certify_splines and ws is not None and blend_corners_m > 0.0 and path.shape[0] > 2:
            try:
                jb = scene_joint_path(torso, blend_corners(torso, path, radius_m=blend_corners_m))
            except InvalidInputError:            # a blend out of reach: keep the corners
                jb = None
            if jb is not None and recheck(ws, jb)[0] and certify_phase_spline(clearance, jb, margin_m).valid:
                return jb, True, ""
        jp = scene_joint_path(torso, path)
        if not certify_splines:
            return jp, None, ""
        v = certify_phase_spline(clearance, jp, 0.5 * margin_m)
        return jp, v.valid, "" if v.valid else f"{name}: the joint spline through the path is not certified: {v.reason}"

    def planned(name, check, a, b, held):
        ts = time.perf_counter()
        r = plan_in_scene(check, a, b, **kw)
        status, reason, jp, cert = r.status, f"{name}: {r.reason}", None, None
        if r.ok:
            jp, cert, why = spline(name, check.clearance, r.path, check.ws)
            if why:
                status, reason = Status.PATH_INVALID, why
        phases.append(ScenePhase(name, status, reason, r.path, held, r.straight_valid, r,
                                 time.perf_counter() - ts, jp, cert, check.clearance,
                                 check.clearance.payload_offset_m if held else None,
                                 margin_m=margin_m if certify_splines else None))
        return status is Status.OK

    def vertical(name, q1, low_xz, up: bool, sup: str, obstacles, off):
        ts = time.perf_counter()
        ok, why = vertical_support_edge(model, lift_ws, obstacles, sup, q1, low_xz, lift_off_m, off, margin_m)
        low = np.array([q1, low_xz[0], low_xz[1]])
        high = low + [0.0, 0.0, lift_off_m]
        path = np.stack([low, high] if up else [high, low])
        jp, cert, reason = None, None, f"{name}: " + ("certified vertical edge" if ok else why)
        body = SceneClearance(model, obstacles, held=False)
        if ok:
            jp, cert, swhy = spline(name, body, path)
            if swhy:
                ok, reason = False, swhy
        phases.append(ScenePhase(name, Status.OK if ok else Status.PATH_INVALID, reason, path if ok else None,
                                 True, ok, None, time.perf_counter() - ts, jp, cert, body, tuple(map(float, off)), sup))
        return ok

    scene_obst = Obstacles.from_scene(scene)
    carry = (model.geometry.payload_forward_m, model.geometry.payload_up_m)

    def held_check(hold):
        return SceneCheck(lift_ws, SceneClearance(model, scene_obst, held=True, payload_offset_m=hold), **ckw)

    approach = SceneCheck(approach_ws, SceneClearance(model, Obstacles.from_scene(scene, include_object=True)), **ckw)
    stand_obj = np.array([q1_obj, *stand_xz])
    grasp_state = np.array([q1_obj, *g_xz])
    if not planned("approach", approach, stand_obj, grasp_state, False):
        return done(phases[-1].status, phases[-1].reason, **info)
    if not vertical("lift-off", q1_obj, g_xz, True, support, scene_obst, offset):
        return done(phases[-1].status, phases[-1].reason, **info)
    lifted_state = grasp_state + [0.0, 0.0, lift_off_m]
    stand_held = held_check(PayloadHold(carry)).nearest_valid_state(q1_obj, stand_xz)
    if stand_held is None:
        return done(Status.GOAL_UNREACHABLE, "lift: no valid pose holding the payload within 0.4 m of the standing "
                    f"pose ({held_check(PayloadHold(carry)).state_problem(stand_obj)})", **info)
    # the arms bring the payload in as the TCP rises (progress by height): moving back at one height
    # keeps the payload where the grasp held it, so it can leave a table's underside first
    lift_hold = PayloadHold(offset, carry, (0.0, 0.0, float(lifted_state[2])), (0.0, 0.0, float(stand_held[2])))
    if not planned("lift", held_check(lift_hold), lifted_state, stand_held, True):
        return done(phases[-1].status, phases[-1].reason, **info)
    if target is None:
        return done(Status.OK, f"picked from the {support} in {len(phases)} phases", **info)

    # ------------------------------------------------------------------ place
    q1_t = _q1_in_range(torso, math.atan2(target.centre_m[1], target.centre_m[0]))
    if q1_t is None:
        return done(Status.GOAL_UNREACHABLE, f"place target {target.name!r}: its azimuth is outside the q1 range",
                    **info)
    d_t = math.hypot(target.centre_m[0], target.centre_m[1])
    placed_box = obj.as_box(target.centre_m, "object")
    t_support = support_of(scene, placed_box)
    if not t_support:
        return done(Status.GOAL_UNREACHABLE, f"place target {target.name!r}: the object would stand on nothing", **info)
    pg = choose_grasp(replace(reach, grasp_height_m=target.centre_m[2]), d_t, approach_ws, lift_ws,
                      keep_clear=payload_chest_keep_clear(model, d_t, target.centre_m[2], self_need))
    if not pg.feasible:
        return done(Status.GOAL_UNREACHABLE, f"place target {target.name!r} out of reach: {pg.reason}", **info)
    p_xz = np.asarray(pg.tcp, float)
    place_off = (d_t - float(p_xz[0]), target.centre_m[2] - reach.hip_height_m - float(p_xz[1]))
    pre = np.array([q1_t, p_xz[0], p_xz[1] + lift_off_m])
    carry_hold = PayloadHold(carry, place_off, tuple(stand_held), tuple(pre))
    if not planned("carry", held_check(carry_hold), stand_held, pre, True):
        return done(phases[-1].status, phases[-1].reason, **info)
    if not vertical("set-down", q1_t, p_xz, False, t_support, scene_obst, place_off):
        return done(phases[-1].status, phases[-1].reason, **info)
    placed = Obstacles.from_solids(list(scene.solids) + [placed_box])
    retreat = SceneCheck(approach_ws, SceneClearance(model, placed), **ckw)
    if not planned("return", retreat, np.array([q1_t, *p_xz]), np.array([q1_t, *stand_xz]), False):
        return done(phases[-1].status, phases[-1].reason, **info)
    return done(Status.OK, f"picked from the {support}, placed on {t_support!r} in {len(phases)} phases", **info)


def _q1_in_range(torso: Torso, az: float) -> float | None:
    lo, hi = torso.q1_range_rad
    best = None
    for k in range(-2, 3):
        a = az + 2.0 * math.pi * k
        if lo <= a <= hi and (best is None or abs(a) < abs(best)):
            best = a
    return best
