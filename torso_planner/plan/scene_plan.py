"""Plan a TCP path in (q1, x, z) inside a workspace *and* among the obstacles of a scene (docs/scenes.md §6).

Validity of a state (q1, x, z): q1 in its range, (x, z) valid in the load case's ``Workspace``
(margins included) and the robot's clearance to the scene at least ``margin_m + vertex_extra_m``
(``torso_planner.world.clearance.SceneClearance``: l2, l3, chest and, when held, the payload box;
``torso_planner.plan.scene_check.SceneCheck``).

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

Planner settings in a scene (``torso_planner.plan.scene_ompl``: ``make_scene_planner``,
``ROOT_AT_NARROW_END``): RRTConnect's range, a projection of BKPIECE1 onto (x, z), KPIECE1 rooted at
the end nearer to the obstacles; the measurements behind them are in the docstrings of those
constants (``python -m benchmarks scene_plan``).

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
objective (``shortcut_under_objective``) and a vertex reduction under it (``reduce_vertices_under_objective``,
both in ``torso_planner.plan.objective_simplify``:
a vertex goes when the edge replacing it is certified and not costlier, the straightest first; the
optimizing planners' paths kept 8-14 vertices with small kinks that the lift's torque-rate limited
retiming pays for, docs/scenes.md §8); the B-spline smoothing is kept
whenever it is valid (it rounds the corners, which the edge-additive estimate cannot see but the
retimer does: a sharp corner of the joint spline forces a near stop).
"""
from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass, field

import numpy as np
from ompl import base as ob
from ompl import geometric as og

from torso_planner.errors import InvalidInputError
from torso_planner.status import Status
from torso_planner.validate import finite_scalar

from torso_planner.plan.objective_simplify import (SHORTCUT_ATTEMPTS, _cost_function, _edge_cost_function,
                                                   reduce_vertices_under_objective, shortcut_under_objective)
from torso_planner.plan.objectives import check_objective_name
from torso_planner.plan.ompl_adapter import state_to_array
from torso_planner.plan.ompl_run import check_max_iterations, checked_seed, set_seed_quietly
from torso_planner.plan.registry import DEFAULT_PLANNER, PYTHON_OBJECTIVE_UNSUPPORTED, check_planner_name
from torso_planner.plan.scene_check import SceneCheck
from torso_planner.plan.scene_ompl import SceneProblem, ompl_path, scene_problem, scene_space

log = logging.getLogger(__name__)

DEFAULT_Q1_SLACK_RAD = math.radians(20.0)
"""The planning space's q1 interval: the start's and goal's q1 widened by this on each side (within the
q1 range) [rad]; None plans over the whole q1 range."""
SMOOTH_STEPS = (3, 1)
"""``smoothBSpline`` steps tried in turn until the smoothed path passes its re-check."""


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
    start_a, goal_a, seed, time_limit_s = _checked_arguments(check, start, goal, planner, seed, time_limit_s,
                                                             max_iterations, objective)
    if vertex_cost_s is not None:
        vertex_cost_s = finite_scalar(vertex_cost_s, "vertex_cost_s", nonnegative=True)
    run = _SceneRun(check, t0, dict(planner=planner, seed=seed, margin_m=check.margin_m, objective=objective),
                    _cost_function(objective, check, vertex_cost_s))
    for what, s, st in (("start", start_a, Status.START_INVALID), ("goal", goal_a, Status.GOAL_INVALID)):
        problem = check.state_problem(s)
        if problem is not None:
            return run.result(st, f"{what} is infeasible: {problem}")

    straight_ok = run.valid_edge(start_a, goal_a)
    straight = np.stack([start_a, goal_a])
    if allow_direct and straight_ok:
        return run.result(Status.OK, "direct: the straight edge start -> goal is valid (planner not called)",
                          path=straight, direct=True, straight_valid=True, post="raw",
                          sampled_clearance_m=check.sampled_clearance(straight))

    ts = time.perf_counter()
    set_seed_quietly(seed + 1)
    si, vc, mv = scene_space(check, start_a, goal_a, q1_slack_rad)
    problem = scene_problem(si, check, start_a, goal_a, planner, objective, range_m, vertex_cost_s)
    run.timings["setup_s"] = time.perf_counter() - ts
    ts = time.perf_counter()
    status = problem.solve(time_limit_s, max_iterations)
    run.timings["solve_s"] = time.perf_counter() - ts
    counts = dict(n_validity_checks=vc.n_checks, n_motion_checks=mv.n_checks, straight_valid=straight_ok,
                  n_motion_costs=getattr(problem.objective, "n_motion_costs", 0), rooted_at_goal=problem.rooted_at_goal)
    if not (status == ob.PlannerStatus.EXACT_SOLUTION and problem.pdef.hasExactSolution()):
        if planner == "AORRTC" and status == ob.PlannerStatus.INVALID_GOAL and straight_ok:
            return run.result(Status.OK, "direct: AORRTC reported a zero-length path; the straight edge is valid",
                              path=straight, direct=True, post="raw", sampled_clearance_m=check.sampled_clearance(straight),
                              **counts)
        return run.result(Status.TIMEOUT, f"no exact solution within {time_limit_s:g} s with {planner} (status {status})",
                          **counts)

    pp = _PostProcess(run, problem, start_a, goal_a, objective)
    best, post, notes = pp.apply(simplify, smooth, seed, vertex_cost_s)
    if post == "raw" and not run.recheck(pp.raw):
        return run.result(Status.PATH_INVALID, f"the raw {planner} path failed the edge re-check", **counts)
    for n in notes:
        log.info("plan_in_scene: %s", n)   # expected outcomes of post-processing, also in the reason
    reason = (f"{planner} found a path ({post}, {best.shape[0]} states{', planned from the goal' if problem.rooted_at_goal else ''})"
              + ("; " + "; ".join(notes) if notes else ""))
    return run.result(Status.OK, reason, path=best, post=post, sampled_clearance_m=check.sampled_clearance(best), **counts)


def _checked_arguments(check, start, goal, planner, seed, time_limit_s, max_iterations, objective):
    """(start, goal, seed, time_limit_s) of ``plan_in_scene`` validated (InvalidInputError, UnknownNameError)."""
    if not isinstance(check, SceneCheck):
        raise InvalidInputError("check", f"expected a SceneCheck, got {type(check).__name__}")
    check_planner_name(planner)
    check_objective_name(objective)
    if objective == "duration" and planner in PYTHON_OBJECTIVE_UNSUPPORTED:
        raise InvalidInputError("objective", f"'duration' cannot be used with {planner}: "
                                f"{PYTHON_OBJECTIVE_UNSUPPORTED[planner]}")
    start_a, goal_a = _state(start, "start"), _state(goal, "goal")
    seed = checked_seed(seed)
    time_limit_s = finite_scalar(time_limit_s, "time_limit_s", positive=True)
    check_max_iterations(max_iterations)
    return start_a, goal_a, seed, time_limit_s


class _SceneRun:
    """The bookkeeping of one ``plan_in_scene`` call: its timings, re-checks and the result it returns."""

    def __init__(self, check: SceneCheck, t0: float, common: dict, cost_of):
        self.check, self.t0, self.common, self.cost_of = check, t0, common, cost_of
        self.timings = {k: 0.0 for k in ("setup_s", "solve_s", "simplify_s", "smooth_s", "recheck_s")}
        self.ev0 = check.edges.n_evaluations

    def valid_edge(self, a, b) -> bool:
        """``check.valid_edge``, its time added to ``recheck_s``."""
        tr = time.perf_counter()
        ok = self.check.valid_edge(a, b)
        self.timings["recheck_s"] += time.perf_counter() - tr
        return ok

    def recheck(self, arr) -> bool:
        """``check.valid_path``, its time added to ``recheck_s``."""
        tr = time.perf_counter()
        ok = self.check.valid_path(arr)
        self.timings["recheck_s"] += time.perf_counter() - tr
        return ok

    def result(self, status, reason, **kw) -> ScenePlanResult:
        self.timings["total_s"] = time.perf_counter() - self.t0
        path = kw.pop("path", None)
        if path is not None:
            path = np.array(path, dtype=float)
            path.setflags(write=False)
        if path is not None and "cost" not in kw:
            kw["cost"] = self.cost_of(path)
        return ScenePlanResult(status, reason, path, timings=dict(self.timings),
                               n_edge_evaluations=self.check.edges.n_evaluations - self.ev0, **self.common, **kw)


class _PostProcess:
    """Simplification and B-spline smoothing of OMPL's solution, each re-checked edge by edge (a
    post-processed path that fails, or with an objective costs more, falls back to the previous one)."""

    def __init__(self, run: _SceneRun, problem: SceneProblem, start: np.ndarray, goal: np.ndarray,
                 objective: str | None):
        self.run, self.problem, self.start, self.goal, self.objective = run, problem, start, goal, objective
        self.path = problem.solution()
        self.raw = self.to_numpy(self.path)
        self.best, self.post, self.notes = self.raw, "raw", []
        self.ps = None

    def to_numpy(self, p) -> np.ndarray:
        arr = np.array([state_to_array(s, 3) for s in p.getStates()], dtype=float)
        arr[0], arr[-1] = self.start, self.goal
        return arr

    def better(self, cand, cur) -> bool:
        """A post-processed candidate is kept only when not costlier (with an objective)."""
        return self.objective is None or self.run.cost_of(cand) <= self.run.cost_of(cur) * (1.0 + 1e-9)

    def apply(self, simplify: bool, smooth: bool, seed: int, vertex_cost_s: float | None):
        """(best path, "raw" / "simplified" / "smoothed", notes) after the steps asked for."""
        if simplify or smooth:
            si, obj = self.problem.si, self.problem.objective
            self.ps = og.PathSimplifier(si) if obj is None else og.PathSimplifier(si, self.problem.pdef.getGoal(), obj)
        if simplify:
            self._simplify()
            if self.objective is not None:
                self._simplify_under_objective(seed, vertex_cost_s)
        if smooth:
            self._smooth()
        return self.best, self.post, self.notes

    def _simplify(self) -> None:
        ps, timings = self.ps, self.run.timings
        tm = time.perf_counter()
        ps.reduceVertices(self.path)
        ps.collapseCloseVertices(self.path)
        for _ in range(5):
            if not ps.partialShortcutPath(self.path):
                break
        timings["simplify_s"] = time.perf_counter() - tm
        cand = self.to_numpy(self.path)
        if not self.run.recheck(cand):
            self.notes.append("the simplified path failed its re-check; kept the raw path")
            self.path = self.problem.solution()
        elif not self.better(cand, self.best):
            self.notes.append(f"the simplified path costs more ({self.objective}); kept the raw path")
            self.path = self.problem.solution()
        else:
            self.best, self.post = cand, "simplified"

    def _simplify_under_objective(self, seed: int, vertex_cost_s: float | None) -> None:
        """Random shortcuts, then a vertex reduction, each kept when it lowers the objective's cost."""
        check, timings = self.run.check, self.run.timings
        tm = time.perf_counter()
        cand = shortcut_under_objective(check, self.best, self._edge_cost(vertex_cost_s), np.random.default_rng(seed),
                                        SHORTCUT_ATTEMPTS)
        timings["simplify_s"] += time.perf_counter() - tm
        if cand is not self.best:
            self.best, self.post = cand, "simplified"
        tm = time.perf_counter()
        cand = reduce_vertices_under_objective(check, self.best, self._edge_cost(vertex_cost_s))
        timings["simplify_s"] += time.perf_counter() - tm
        if cand is not self.best:
            self.best, self.post = cand, "simplified"

    def _edge_cost(self, vertex_cost_s: float | None):
        return _edge_cost_function(self.objective, self.run.check, self.start, self.goal, vertex_cost_s)

    def _smooth(self) -> None:
        # B-spline smoothing (3 steps; after a failed re-check, 1 step: it moves the vertices less)
        for steps in SMOOTH_STEPS:
            tm = time.perf_counter()
            self.path = ompl_path(self.problem.si, self.best)
            self.ps.smoothBSpline(self.path, steps)
            self.run.timings["smooth_s"] += time.perf_counter() - tm
            cand = self.to_numpy(self.path)
            if self.run.recheck(cand):
                self.best, self.post = cand, "smoothed"
                break
        else:
            self.notes.append(f"the smoothed path failed its re-check; kept the {self.post} path")
