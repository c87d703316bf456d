"""Plan a TCP path in (q1, x, z) inside a workspace *and* among the obstacles of a scene (docs/scenes.md §6).

Validity of a state (q1, x, z): q1 in its range, (x, z) valid in the load case's ``Workspace``
(margins included) and the robot's clearance to the scene at least ``margin_m + vertex_extra_m``
(``torso_planner.world.clearance.SceneClearance``: l2, l3, chest and, when held, the payload box).

Validity of an edge (the straight segment between two states, what OMPL interpolates): both ends
valid, the TCP segment exactly inside the workspace (``torso_planner.workspace.segments.SegmentChecker``) and
every point of it at least ``margin_m`` from the obstacles, proved by conservative advancement
(``torso_planner.world.edge_check.CertifiedEdgeChecker``). States are asked for ``vertex_extra_m`` more than
edges, so the advancement out of a vertex starts with a step of at least ``vertex_extra_m / V``.
No edge is accepted on samples alone, so a returned path keeps ``margin_m`` everywhere. An edge whose
certified clearance comes within ``grazing_m`` (1 mm) of ``margin_m`` is rejected as not certified (it
ends the advancement's slow approach to an obstacle; ``torso_planner.world.edge_check``). ``SceneCheck`` remembers
the end states it found valid and its edge verdicts, so the re-checks below cost little for edges the
planner or the simplifier already had decided.

Planner settings in a scene (``make_scene_planner``, ``ROOT_AT_NARROW_END``): RRTConnect's range, a
projection of BKPIECE1 onto (x, z), KPIECE1 rooted at the end nearer to the obstacles; the
measurements behind them are in the docstrings of those constants (``python -m benchmarks scene_plan``).

Pipeline (as ``torso_planner.plan.tcp_plan.plan_tcp_path``, with these validators): start and goal tested
(the status names the constraint or the obstacle), the straight segment returned without OMPL if it
is valid, else OMPL within the time limit, then simplification and B-spline smoothing, each
re-checked edge by edge (a post-processed path that fails falls back to the previous one).

Objectives (``objective=``, ``torso_planner.plan.objectives``, docs/scenes.md §8): ``"duration"`` (an estimate of
the retimed duration of the load case: joint speed limits through the IK Jacobian and the static
torque headroom), ``"length"`` (OMPL's path length in (q1, x, z)) or None (the planner's default;
OMPL's optimizing planners then minimise path length). The feasibility planners (RRTConnect,
KPIECE1, ...) ignore it and return their first solution; the optimizing ones (``registry.OPTIMIZING``)
use the whole time limit. With an objective the path simplifier gets it too, a simplified path
is kept only when it is valid *and* not costlier than the raw one, then random shortcuts under the
objective (``shortcut_under_objective``) and a vertex reduction under it (``reduce_vertices_under_objective``:
a vertex goes when the edge replacing it is certified and not costlier, the straightest first; the
optimizing planners' paths kept 8-14 vertices with small kinks that the lift's torque-rate limited
retiming pays for, docs/scenes.md §8); the B-spline smoothing is kept
whenever it is valid (it rounds the corners, which the edge-additive estimate cannot see but the
retimer does: a sharp corner of the joint spline forces a near stop).
"""
from __future__ import annotations

import itertools
import logging
import math
import time
from dataclasses import dataclass, field

import numpy as np
from ompl import base as ob
from ompl import geometric as og
from ompl import util as ou

from torso_planner.workspace.workspace import Workspace
from torso_planner.errors import InvalidInputError
from torso_planner.validate import finite_scalar
from torso_planner.world import kernel
from torso_planner.world.clearance import SceneClearance
from torso_planner.world.edge_check import CertifiedEdgeChecker

from torso_planner.plan.ompl_adapter import DIM_NAMES_3D, reach_bounds, set_state, state_to_array
from torso_planner.plan.objectives import DurationModel, check_objective_name, edge_cost, make_objective, path_cost
from torso_planner.plan.registry import DEFAULT_PLANNER, PYTHON_OBJECTIVE_UNSUPPORTED, check_planner_name, make_planner
from torso_planner.status import Status
from torso_planner.plan.tcp_plan import GOAL_THRESHOLD, _set_seed_quietly, segment_checker

log = logging.getLogger(__name__)

DEFAULT_MARGIN_M = 0.02
"""Clearance every point of a planned path keeps from the obstacles [m] (an assumption of this project)."""
DEFAULT_VERTEX_EXTRA_M = 0.005
"""Extra clearance asked of states (vertices) over edges [m]."""
DEFAULT_Q1_SLACK_RAD = math.radians(20.0)
"""The planning space's q1 interval: the start's and goal's q1 widened by this on each side (within the
q1 range) [rad]; None plans over the whole q1 range."""
DEFAULT_GRAZING_M = 1e-3
"""Grazing tolerance of the certified edges [m] (``SceneCheck``): an edge passing within it of the
margin is rejected, so accepted edges keep ``margin_m`` (certified) and rejected ones cost a few
clearance evaluations instead of 25 to 40."""
KNOWN_STATES = 100_000
"""End states remembered as valid by ``SceneCheck.valid_edge`` (the set is emptied when full)."""
KNOWN_EDGES = 100_000
"""Edge verdicts remembered by ``SceneCheck.valid_motion`` (emptied when full)."""
SAMPLE_SPACING = 0.005
"""Spacing (state-space units) of the *reported* sampled clearance along a path (not used to decide)."""


class SceneCheck:
    """State and edge validity for one load case (``ws``) and one grasp state (``clearance``).

    Args:
        ws: the workspace of the load case (torque limits, margins).
        clearance: robot model, obstacles, held or not (and the payload offset).
        margin_m: clearance kept along every edge [m] (>= 0).
        vertex_extra_m: extra clearance asked of states [m] (> 0).
        grazing_m: an edge whose certified clearance comes within this of ``margin_m`` is rejected
            as not certified (``torso_planner.world.edge_check``: it ends the slow convergence of the advancement on
            edges that enter an obstacle; it never accepts an edge) [m] (>= 0).
    """

    def __init__(self, ws: Workspace, clearance: SceneClearance, *, margin_m: float = DEFAULT_MARGIN_M,
                 vertex_extra_m: float = DEFAULT_VERTEX_EXTRA_M, grazing_m: float = DEFAULT_GRAZING_M):
        if not isinstance(ws, Workspace):
            raise InvalidInputError("ws", f"expected a Workspace, got {type(ws).__name__}")
        if not isinstance(clearance, SceneClearance):
            raise InvalidInputError("clearance", f"expected a SceneClearance, got {type(clearance).__name__}")
        self.ws = ws
        self.clearance = clearance
        self.margin_m = finite_scalar(margin_m, "margin_m", nonnegative=True)
        self.vertex_extra_m = finite_scalar(vertex_extra_m, "vertex_extra_m", positive=True)
        self.state_margin_m = self.margin_m + self.vertex_extra_m
        self.segments = segment_checker(ws)
        self.edges = CertifiedEdgeChecker(clearance, self.margin_m, grazing_m=grazing_m)
        self._valid_xz = ws.valid_xz
        self._q1_within = ws.torso.q1_within
        self._args = clearance.kernel_args
        self._known: set = set()
        self._edge_verdicts: dict = {}

    # ------------------------------------------------------------------- fast paths (plain floats)
    def valid_state(self, q1: float, x: float, z: float) -> bool:
        if not (self._q1_within(q1) and self._valid_xz(x, z)):
            return False
        return kernel.clearance_tcp(q1, x, z, *self._args)[0] >= self.state_margin_m

    def valid_edge(self, a, b) -> bool:
        """Ends valid, the TCP segment exact in the workspace, the collision clearance certified
        (the same verdict for a -> b and b -> a).

        End states found valid are remembered (exact float tuples, at most ``KNOWN_STATES`` of them):
        a tree planner checks many edges out of the same vertex, and RRTConnect's start tree leaves
        the test of the new state to the motion validator (measured under the table: 80 % of its
        motion checks end there).
        """
        a = (float(a[0]), float(a[1]), float(a[2]))
        b = (float(b[0]), float(b[1]), float(b[2]))
        known = self._known
        for s in (a, b):
            if s not in known:
                if not self.valid_state(s[0], s[1], s[2]):
                    return False
                if len(known) >= KNOWN_STATES:
                    known.clear()
                known.add(s)
        return self.valid_motion(a, b)

    def valid_motion(self, a, b) -> bool:
        """The edge test without the end states: q1 range, certified collision clearance, exact
        workspace segment; asked in a canonical direction so that both directions agree.

        Verdicts are remembered per edge (exact float tuples, at most ``KNOWN_EDGES``): the re-check of
        a post-processed path asks again for edges the planner or the simplifier already had decided
        by this same test (measured: a fifth of a phase's time went to such repeats)."""
        a = (float(a[0]), float(a[1]), float(a[2]))
        b = (float(b[0]), float(b[1]), float(b[2]))
        if b < a:
            a, b = b, a
        key = a + b
        verdict = self._edge_verdicts.get(key)
        if verdict is None:
            # collision first: it rejects far more edges than the workspace segment (under the table 45 %
            # of the motion checks past the end states against < 1 %), so a rejection skips the segment test
            verdict = (self._q1_within(a[0]) and self._q1_within(b[0]) and self.edges.valid_ordered(a, b)
                       and self.segments.valid_xz_segment(a[1], a[2], b[1], b[2]))
            if len(self._edge_verdicts) >= KNOWN_EDGES:
                self._edge_verdicts.clear()
            self._edge_verdicts[key] = verdict
        return verdict

    def valid_path(self, pts: np.ndarray) -> bool:
        pts = np.asarray(pts, float)
        return pts.shape[0] >= 2 and all(self.valid_edge(pts[i], pts[i + 1]) for i in range(pts.shape[0] - 1))

    # ------------------------------------------------------------------- explanations
    def state_problem(self, s) -> str | None:
        """None when the state is valid, else '<constraint or obstacle>: <amount>'."""
        q1, x, z = (float(v) for v in s)
        if not self._q1_within(q1):
            lo, hi = self.ws.torso.q1_range_rad
            return f"q1_range: q1 = {math.degrees(q1):.2f} deg outside [{math.degrees(lo):g}, {math.degrees(hi):g}] deg"
        if not self._valid_xz(x, z):
            v = self.ws.explain((x, z))
            return f"{v.constraint}: {v.message}"
        c = self.clearance.contact((q1, x, z), tcp=True)
        if c.clearance_m < self.state_margin_m:
            if c.self_pair:                  # the payload against the robot's own solid: its own margin
                return (f"collision: {c.part} is {c.distance_m * 1e3:.1f} mm from the robot's {c.obstacle} "
                        f"(required {(self.state_margin_m + c.self_margin_m) * 1e3:.1f} mm: "
                        f"{self.state_margin_m * 1e3:.1f} mm + the {c.self_margin_m * 1e3:g} mm self margin)")
            return (f"collision: {c.part} is {c.clearance_m * 1e3:.1f} mm from obstacle {c.obstacle!r} "
                    f"(required {self.state_margin_m * 1e3:.1f} mm)")
        return None

    def nearest_valid_state(self, q1: float, xz, *, radius_m: float = 0.4, step_m: float = 0.005):
        """The valid state (q1, x, z) nearest in (x, z) to ``xz`` on a ``step_m`` grid within ``radius_m``
        (``xz`` itself when valid), or None. Used for goals that the held payload makes invalid."""
        x0, z0 = float(xz[0]), float(xz[1])
        if self.valid_state(q1, x0, z0):
            return np.array([q1, x0, z0])
        n = int(math.ceil(radius_m / step_m))
        g = np.arange(-n, n + 1) * step_m
        gx, gz = np.meshgrid(g, g, indexing="ij")
        d = np.hypot(gx, gz).ravel()
        order = np.argsort(d, kind="stable")
        pts = np.column_stack([gx.ravel()[order] + x0, gz.ravel()[order] + z0])[d[order] <= radius_m]
        ok = self.ws.valid(pts) & (np.hypot(pts[:, 0], pts[:, 1]) < self.ws.torso.l2_m + self.ws.torso.l3_m)
        if not self._q1_within(q1):
            return None
        for x, z in pts[ok]:
            if kernel.clearance_tcp(q1, x, z, *self._args)[0] >= self.state_margin_m:
                return np.array([q1, x, z])
        return None

    def collision_clearance(self, s) -> float:
        """Collision clearance of one state (q1, x, z) [m] (-inf out of the links' reach)."""
        return float(kernel.clearance_tcp(float(s[0]), float(s[1]), float(s[2]), *self._args)[0])

    def sampled_clearance(self, pts: np.ndarray) -> float:
        """Smallest collision clearance sampled along a path [m] (for reports only; edges are certified)."""
        pts = np.asarray(pts, float)
        dense = [pts[:1]]
        for a, b in zip(pts[:-1], pts[1:]):
            n = max(2, int(math.ceil(np.linalg.norm(b - a) / SAMPLE_SPACING)) + 1)
            dense.append(a + np.linspace(0.0, 1.0, n)[1:, None] * (b - a))
        return float(self.clearance.clearance(np.vstack(dense), tcp=True).min())


class SceneValidityChecker(ob.StateValidityChecker):
    """OMPL validity checker of a ``SceneCheck`` (states (q1, x, z)); keeps no reference to ``si``."""

    def __init__(self, si, check: SceneCheck):
        super().__init__(si)
        self._valid = check.valid_state
        self.n_checks = 0

    def isValid(self, state) -> bool:  # noqa: N802 (OMPL name)
        self.n_checks += 1
        return bool(self._valid(state[0], state[1], state[2]))


class SceneMotionValidator(ob.MotionValidator):
    """OMPL motion validator: exact workspace segment and certified collision clearance of an edge."""

    def __init__(self, si, check: SceneCheck):
        super().__init__(si)
        self._check = check
        self.n_checks = 0

    def checkMotion(self, s1, s2) -> bool:  # noqa: N802 (OMPL name)
        # both end states too: OMPL planners (RRTConnect's start tree, for one) rely on the motion
        # validator to test the new state (as OMPL's own DiscreteMotionValidator does)
        self.n_checks += 1
        return bool(self._check.valid_edge((s1[0], s1[1], s1[2]), (s2[0], s2[1], s2[2])))


@dataclass(frozen=True)
class ScenePlanResult:
    """Outcome of ``plan_in_scene``.

    Attributes:
        status: ``Status.OK``, ``START_INVALID``, ``GOAL_INVALID``, ``TIMEOUT`` or ``PATH_INVALID``.
        reason: explanation (the constraint or obstacle for invalid states; the post-processing kept).
        path: (K, 3) (q1 [rad], x, z [m]) read-only, or None unless ok.
        planner, seed: as requested.
        timings: seconds: setup_s, solve_s, simplify_s, smooth_s, recheck_s, total_s.
        n_validity_checks, n_motion_checks: OMPL calls of the two validators.
        n_edge_evaluations: clearance evaluations of the certified edge checks (all edges checked).
        direct: the straight start -> goal edge was valid and returned without OMPL.
        straight_valid: whether the straight edge start -> goal is valid (both validators).
        post: "raw", "simplified" or "smoothed".
        sampled_clearance_m: smallest collision clearance sampled along the path [m] (report only).
        margin_m: the certified clearance along every edge [m].
        objective: the objective name planned with (None: the planner's default).
        cost: the objective's cost of the returned path (s for "duration", state-space length for
            "length"; NaN without an objective or a path).
        n_motion_costs: calls of the duration objective's ``motionCost`` (0 for the others).
        rooted_at_goal: OMPL planned from the goal to the start (``ROOT_AT_NARROW_END``); the path is
            returned from the start to the goal all the same.
    """

    status: Status
    reason: str
    path: np.ndarray | None
    planner: str
    seed: int
    timings: dict = field(default_factory=dict)
    n_validity_checks: int = 0
    n_motion_checks: int = 0
    n_edge_evaluations: int = 0
    direct: bool = False
    straight_valid: bool = False
    post: str = ""
    sampled_clearance_m: float = math.nan
    margin_m: float = math.nan
    objective: str | None = None
    cost: float = math.nan
    n_motion_costs: int = 0
    rooted_at_goal: bool = False

    @property
    def ok(self) -> bool:
        return self.status is Status.OK

    def check(self, check: SceneCheck) -> bool:
        """Re-check every edge (workspace exact, collision certified); False without a path."""
        return self.path is not None and check.valid_path(self.path)


def _state(value, name: str) -> np.ndarray:
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InvalidInputError(name, f"expected (q1, x, z), got {value!r}") from exc
    if arr.shape != (3,) or not np.isfinite(arr).all():
        raise InvalidInputError(name, f"expected 3 finite numbers (q1 [rad], x, z [m]), got {value!r}")
    return arr


def plan_in_scene(check: SceneCheck, start, goal, *, planner: str = DEFAULT_PLANNER, seed: int = 0,
                  time_limit_s: float = 1.0, simplify: bool = True, smooth: bool = True,
                  allow_direct: bool = True, range_m: float | None = None,
                  max_iterations: int | None = None, q1_slack_rad: float | None = DEFAULT_Q1_SLACK_RAD,
                  objective: str | None = None, vertex_cost_s: float | None = None) -> ScenePlanResult:
    """Plan from ``start`` to ``goal`` ((3,) (q1 [rad], x, z [m])) valid for ``check``.

    Arguments as ``torso_planner.plan.tcp_plan.plan_tcp_path``; ``q1_slack_rad``: the planner samples q1 within
    the start's and goal's q1 widened by this on each side (None: the whole q1 range);
    ``objective``: ``"duration"``, ``"length"`` or None (module docstring); ``vertex_cost_s``: the
    duration objective's constant per edge [s] (None: ``torso_planner.plan.objectives.DEFAULT_VERTEX_COST_S``). Returns a
    ``ScenePlanResult``; expected failures are statuses, never exceptions (InvalidInputError for
    malformed arguments).
    """
    t0 = time.perf_counter()
    if not isinstance(check, SceneCheck):
        raise InvalidInputError("check", f"expected a SceneCheck, got {type(check).__name__}")
    check_planner_name(planner)
    check_objective_name(objective)
    if objective == "duration" and planner in PYTHON_OBJECTIVE_UNSUPPORTED:
        raise InvalidInputError("objective", f"'duration' cannot be used with {planner}: "
                                f"{PYTHON_OBJECTIVE_UNSUPPORTED[planner]}")
    start_a, goal_a = _state(start, "start"), _state(goal, "goal")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or not 0 <= seed < 2 ** 32 - 1:
        raise InvalidInputError("seed", f"expected an integer in [0, 2^32 - 1), got {seed!r}")
    seed = int(seed)
    time_limit_s = finite_scalar(time_limit_s, "time_limit_s", positive=True)
    if max_iterations is not None and (not isinstance(max_iterations, (int, np.integer)) or max_iterations < 1):
        raise InvalidInputError("max_iterations", f"expected a positive integer, got {max_iterations!r}")
    timings = {k: 0.0 for k in ("setup_s", "solve_s", "simplify_s", "smooth_s", "recheck_s")}
    ev0 = check.edges.n_evaluations
    common = dict(planner=planner, seed=seed, margin_m=check.margin_m, objective=objective)
    if vertex_cost_s is not None:
        vertex_cost_s = finite_scalar(vertex_cost_s, "vertex_cost_s", nonnegative=True)
    cost_of = _cost_function(objective, check, vertex_cost_s)

    def result(status, reason, **kw):
        timings["total_s"] = time.perf_counter() - t0
        path = kw.pop("path", None)
        if path is not None:
            path = np.array(path, dtype=float)
            path.setflags(write=False)
        if path is not None and "cost" not in kw:
            kw["cost"] = cost_of(path)
        return ScenePlanResult(status, reason, path, timings=dict(timings),
                               n_edge_evaluations=check.edges.n_evaluations - ev0, **common, **kw)

    for what, s, st in (("start", start_a, Status.START_INVALID), ("goal", goal_a, Status.GOAL_INVALID)):
        problem = check.state_problem(s)
        if problem is not None:
            return result(st, f"{what} is infeasible: {problem}")

    tr = time.perf_counter()
    straight_ok = check.valid_edge(start_a, goal_a)
    timings["recheck_s"] += time.perf_counter() - tr
    straight = np.stack([start_a, goal_a])
    if allow_direct and straight_ok:
        return result(Status.OK, "direct: the straight edge start -> goal is valid (planner not called)",
                      path=straight, direct=True, straight_valid=True, post="raw",
                      sampled_clearance_m=check.sampled_clearance(straight))

    ts = time.perf_counter()
    _set_seed_quietly(seed + 1)
    lo, hi = (list(v) for v in reach_bounds(check.ws, True))
    if q1_slack_rad is not None:
        slack = finite_scalar(q1_slack_rad, "q1_slack_rad", nonnegative=True)
        lo[0] = max(lo[0], min(start_a[0], goal_a[0]) - slack)
        hi[0] = min(hi[0], max(start_a[0], goal_a[0]) + slack)
    space = ob.RealVectorStateSpace(3)
    bounds = ob.RealVectorBounds(3)
    bounds.low, bounds.high = lo, hi
    space.setBounds(bounds)
    for i, n in enumerate(DIM_NAMES_3D):
        space.setDimensionName(i, n)
    si = ob.SpaceInformation(space)
    vc = SceneValidityChecker(si, check)
    mv = SceneMotionValidator(si, check)
    si.setStateValidityChecker(vc)
    si.setMotionValidator(mv)
    si.setup()
    s_state, g_state = si.allocState(), si.allocState()
    # a single-tree planner is rooted at the end nearer to the obstacles (module constant ROOT_AT_NARROW_END)
    rooted_at_goal = planner in ROOT_AT_NARROW_END and objective is None and check.collision_clearance(goal_a) < \
        check.collision_clearance(start_a)
    set_state(s_state, goal_a if rooted_at_goal else start_a)
    set_state(g_state, start_a if rooted_at_goal else goal_a)
    pdef = ob.ProblemDefinition(si)
    pdef.setStartAndGoalStates(s_state, g_state, GOAL_THRESHOLD)
    obj = make_objective(objective, si, check.ws, start_a, goal_a, vertex_cost_s=vertex_cost_s)
    if obj is not None:
        pdef.setOptimizationObjective(obj)
    pl = make_scene_planner(planner, si, range_m)
    pl.setProblemDefinition(pdef)
    quiet = _quiet_ompl(obj is not None and objective == "duration")
    with quiet:
        pl.setup()
    timings["setup_s"] = time.perf_counter() - ts

    ts = time.perf_counter()
    ptc = ob.timedPlannerTerminationCondition(time_limit_s)
    if max_iterations is not None:
        counter, limit = itertools.count(), int(max_iterations)
        ptc = ob.plannerOrTerminationCondition(ptc, ob.PlannerTerminationCondition(lambda: next(counter) >= limit))
    with quiet:
        status = pl.solve(ptc)
    timings["solve_s"] = time.perf_counter() - ts
    counts = dict(n_validity_checks=vc.n_checks, n_motion_checks=mv.n_checks, straight_valid=straight_ok,
                  n_motion_costs=getattr(obj, "n_motion_costs", 0), rooted_at_goal=rooted_at_goal)
    if not (status == ob.PlannerStatus.EXACT_SOLUTION and pdef.hasExactSolution()):
        if planner == "AORRTC" and status == ob.PlannerStatus.INVALID_GOAL and straight_ok:
            return result(Status.OK, "direct: AORRTC reported a zero-length path; the straight edge is valid",
                          path=straight, direct=True, post="raw", sampled_clearance_m=check.sampled_clearance(straight),
                          **counts)
        return result(Status.TIMEOUT, f"no exact solution within {time_limit_s:g} s with {planner} (status {status})",
                      **counts)

    def to_numpy(p):
        arr = np.array([state_to_array(s, 3) for s in p.getStates()], dtype=float)
        arr[0], arr[-1] = start_a, goal_a
        return arr

    def recheck(arr):
        tr_ = time.perf_counter()
        ok_ = check.valid_path(arr)
        timings["recheck_s"] += time.perf_counter() - tr_
        return ok_

    def solution():
        """A copy of OMPL's solution, from the start to the goal."""
        p = og.PathGeometric(pdef.getSolutionPath())
        if rooted_at_goal:
            p.reverse()
        return p

    path = solution()
    raw = to_numpy(path)
    best, post, notes = raw, "raw", []
    ps = None
    if simplify or smooth:
        ps = og.PathSimplifier(si) if obj is None else og.PathSimplifier(si, pdef.getGoal(), obj)

    def better(cand, cur):
        """A post-processed candidate is kept only when not costlier (with an objective)."""
        return objective is None or cost_of(cand) <= cost_of(cur) * (1.0 + 1e-9)

    if simplify:
        tm = time.perf_counter()
        ps.reduceVertices(path)
        ps.collapseCloseVertices(path)
        for _ in range(5):
            if not ps.partialShortcutPath(path):
                break
        timings["simplify_s"] = time.perf_counter() - tm
        cand = to_numpy(path)
        if not recheck(cand):
            notes.append("the simplified path failed its re-check; kept the raw path")
            path = solution()
        elif not better(cand, best):
            notes.append(f"the simplified path costs more ({objective}); kept the raw path")
            path = solution()
        else:
            best, post = cand, "simplified"
        if objective is not None:
            tm = time.perf_counter()
            cand = shortcut_under_objective(check, best, _edge_cost_function(objective, check, start_a, goal_a, vertex_cost_s),
                                            np.random.default_rng(seed), SHORTCUT_ATTEMPTS)
            timings["simplify_s"] += time.perf_counter() - tm
            if cand is not best:
                best, post = cand, "simplified"
            tm = time.perf_counter()
            cand = reduce_vertices_under_objective(check, best, _edge_cost_function(objective, check, start_a, goal_a, vertex_cost_s))
            timings["simplify_s"] += time.perf_counter() - tm
            if cand is not best:
                best, post = cand, "simplified"
    if smooth:
        # B-spline smoothing (3 steps; after a failed re-check, 1 step: it moves the vertices less)
        for steps in SMOOTH_STEPS:
            tm = time.perf_counter()
            path = _ompl_path(si, best)
            ps.smoothBSpline(path, steps)
            timings["smooth_s"] += time.perf_counter() - tm
            cand = to_numpy(path)
            if recheck(cand):
                best, post = cand, "smoothed"
                break
        else:
            notes.append(f"the smoothed path failed its re-check; kept the {post} path")
    if post == "raw" and not recheck(raw):
        return result(Status.PATH_INVALID, f"the raw {planner} path failed the edge re-check", **counts)
    for n in notes:
        log.info("plan_in_scene: %s", n)   # expected outcomes of post-processing, also in the reason
    reason = (f"{planner} found a path ({post}, {best.shape[0]} states{', planned from the goal' if rooted_at_goal else ''})"
              + ("; " + "; ".join(notes) if notes else ""))
    return result(Status.OK, reason, path=best, post=post, sampled_clearance_m=check.sampled_clearance(best), **counts)


ROOT_AT_NARROW_END = frozenset({"KPIECE1"})
"""Single-tree planners whose tree is rooted at the end of the phase with the smaller collision clearance
(without an objective; the returned path still runs from the start to the goal). KPIECE1 reaches its goal
only by a straight edge from a vertex its cell selection picks, so a goal in a narrow place (the pose over
a table or in a shelf, a carry phase's goal) is found late or never: rooted there, its tree leaves the
narrow place first and the open end is an easy edge. Measured over the place families' phases (2 seeds,
CPU): place-table p95 412 -> 5 ms and 10 timeouts (1 s) -> 0, place-shelf 72 -> 5 ms, 3 -> 0 timeouts;
in-bin and under-table unchanged. The bidirectional RRTConnect and BKPIECE1 gained nothing."""
SCENE_RANGE_M = {"RRTConnect": 0.15}
"""Extension length (``setRange``, state-space units: rad for q1, m for x and z) of the planners planning
in a scene when ``range_m`` is None; the others keep OMPL's default (20 % of the space's extent, about
0.37 for a phase at one azimuth). The Python motion validator cannot report the valid part of a rejected
edge (ompl 2.0.1 leaves ``lastValid`` empty), so every rejected extension is lost whole: with the default
range RRTConnect needed up to 3300 motion checks under the table (p95 over 96 phases: 31 ms CPU), with
0.15 at most about 200 (5 ms); shorter (0.05, 0.1) or longer (0.2, 0.3) was no better over the in-bin,
under-table and place families. KPIECE1 and BKPIECE1 were slower or failed more with a shorter range."""
SCENE_PROJECTION_CELL_M = {"BKPIECE1": 0.05}
"""Planners given an orthogonal projection of the state onto the TCP plane (x, z) with square cells of this
size [m] instead of OMPL's default (a random linear projection of (q1, x, z) onto 2-D): the obstacles'
structure is in the TCP plane. BKPIECE1 under the table: p95 18 ms CPU instead of 32 (in-bin 10 vs 10,
place-table 15 vs 16 ms); KPIECE1 got worse on the place families with it, so it keeps the default."""


def make_scene_planner(name: str, si, range_m: float | None = None):
    """``registry.make_planner`` with the scene defaults (``SCENE_RANGE_M`` when ``range_m`` is None,
    ``SCENE_PROJECTION_CELL_M``) for a ``SpaceInformation`` over (q1, x, z)."""
    if range_m is None:
        range_m = SCENE_RANGE_M.get(name)
    pl = make_planner(name, si, range_m)
    cell = SCENE_PROJECTION_CELL_M.get(name)
    if cell is not None:
        pl.setProjectionEvaluator(ob.RealVectorOrthogonalProjectionEvaluator(si.getStateSpace(), [cell, cell], [1, 2]))
    return pl


class _quiet_ompl:  # noqa: N801 (a context manager)
    """OMPL's log at LOG_ERROR inside (process-global, restored after): with a Python objective the
    informed samplers warn on every solve that it has no cost-to-go heuristic (ompl 2.0.1 binds no
    way to give one); no other warning is expected there."""

    def __init__(self, active: bool):
        self.active, self.level = active, None

    def __enter__(self):
        if self.active:
            self.level = ou.getLogLevel()
            ou.setLogLevel(ou.LOG_ERROR)
        return self

    def __exit__(self, *exc):
        if self.level is not None:
            ou.setLogLevel(self.level)
            self.level = None
        return False


SMOOTH_STEPS = (3, 1)
"""``smoothBSpline`` steps tried in turn until the smoothed path passes its re-check."""


def _ompl_path(si, arr: np.ndarray):
    states = []
    for row in arr:
        st_ = si.allocState()
        set_state(st_, row)
        states.append(st_)
    return og.PathGeometric(si, states)


SHORTCUT_ATTEMPTS = 100
"""Random shortcuts tried under the objective after OMPL's simplifier (``shortcut_under_objective``)."""


def shortcut_under_objective(check: SceneCheck, path: np.ndarray, edge_cost, rng, attempts: int) -> np.ndarray:
    """Random partial shortcuts of a (K, 3) path kept when the new edge is valid (``check.valid_edge``:
    certified) and costs less than the part of the path it replaces (``edge_cost(a, b)`` per edge).

    OMPL's simplifier shortens by length; this is the same idea under any edge-additive objective
    (ompl 2.0.1 binds no objective-aware shortcut). Returns ``path`` itself when nothing improved.
    """
    pts = [np.asarray(p, float) for p in path]
    changed = False
    for _ in range(int(attempts)):
        if len(pts) < 3:
            break
        arr = np.asarray(pts)
        seg = np.linalg.norm(np.diff(arr, axis=0), axis=1)
        cum = np.concatenate([[0.0], np.cumsum(seg)])
        t1, t2 = np.sort(rng.uniform(0.0, cum[-1], 2))
        i, j = (int(np.clip(np.searchsorted(cum, t, side="right") - 1, 0, len(seg) - 1)) for t in (t1, t2))
        if j <= i:
            continue

        def at(t, k):
            f = 0.0 if seg[k] <= 0.0 else (t - cum[k]) / seg[k]
            if f < 0.05:                       # snap to the vertices near the ends of the edge
                return arr[k], True
            if f > 0.95:
                return arr[k + 1], True
            return arr[k] + f * (arr[k + 1] - arr[k]), False

        (p1, v1), (p2, v2) = at(t1, i), at(t2, j)
        inner = [p1] + pts[i + 1:j + 1] + [p2]
        old = sum(edge_cost(a, b) for a, b in zip(inner[:-1], inner[1:]))
        if edge_cost(p1, p2) >= old * (1.0 - 1e-9) or not check.valid_edge(p1, p2):
            continue
        head = pts[:i + 1] if not (v1 and np.array_equal(p1, pts[i])) else pts[:i]
        tail = pts[j + 1:] if not (v2 and np.array_equal(p2, pts[j + 1])) else pts[j + 2:]
        pts = head + [p1, p2] + tail
        changed = True
    if not changed:
        return path
    out = np.asarray(pts)
    keep = np.concatenate([[True], np.any(np.diff(out, axis=0) != 0.0, axis=1)])
    return out[keep]


def reduce_vertices_under_objective(check: SceneCheck, path: np.ndarray, edge_cost) -> np.ndarray:
    """Drop interior vertices of a (K, 3) path while the edge that replaces one is valid
    (``check.valid_edge``: certified) and not costlier than the two it replaces (``edge_cost(a, b)``),
    the straightest vertices first (least turn), until none can go. Returns ``path`` itself when
    nothing was dropped."""
    pts = [np.asarray(p, float) for p in path]
    changed = True
    dropped = False
    while changed and len(pts) > 2:
        changed = False
        turns = []
        for i in range(1, len(pts) - 1):
            u, w = pts[i] - pts[i - 1], pts[i + 1] - pts[i]
            nu, nw = float(np.linalg.norm(u)), float(np.linalg.norm(w))
            c = 1.0 if nu == 0.0 or nw == 0.0 else float(np.clip(u @ w / (nu * nw), -1.0, 1.0))
            turns.append((math.acos(c), i))
        for _, i in sorted(turns):
            a, v, b = pts[i - 1], pts[i], pts[i + 1]
            if edge_cost(a, b) <= (edge_cost(a, v) + edge_cost(v, b)) * (1.0 + 1e-9) and check.valid_edge(a, b):
                del pts[i]
                changed = dropped = True
                break
    return np.asarray(pts) if dropped else path


def _edge_cost_function(objective: str, check: SceneCheck, start, goal, vertex_cost_s=None):
    """(a, b) -> the objective's cost of the edge (the duration model of the phase start -> goal)."""
    if objective == "duration":
        p = DurationModel.from_workspace(check.ws, vertex_cost_s=vertex_cost_s).between(start, goal).params
        return lambda a, b: edge_cost(float(a[0]), float(a[1]), float(a[2]), float(b[0]), float(b[1]), float(b[2]), p)
    return lambda a, b: float(np.linalg.norm(np.asarray(b) - np.asarray(a)))


def _cost_function(objective: str | None, check: SceneCheck, vertex_cost_s=None):
    """(K, 3) path -> the objective's cost of it (NaN without an objective)."""
    if objective == "duration":
        model = DurationModel.from_workspace(check.ws, vertex_cost_s=vertex_cost_s)
        return lambda p: path_cost(model, p)
    if objective == "length":
        return lambda p: float(np.linalg.norm(np.diff(np.asarray(p, float), axis=0), axis=1).sum())
    return lambda p: math.nan
