"""Plan a TCP path in (q1, x, z) inside a workspace *and* among the obstacles of a scene (docs/scenes.md §6).

Validity (``torso_planner.plan.scene_check.SceneCheck``): a state (q1, x, z) is valid when q1 is in its range,
(x, z) in the load case's ``Workspace`` and the robot's clearance to the scene at least ``margin_m +
vertex_extra_m``; an edge when both ends are, its TCP segment lies exactly inside the workspace and
every point of it keeps ``margin_m``, proved by conservative advancement (no edge is accepted on
samples alone, so a returned path keeps ``margin_m`` everywhere). ``SceneCheck`` remembers the end
states it found valid and its edge verdicts, so the re-checks cost little for edges the planner or the
simplifier already had decided. Planner settings in a scene (RRTConnect's range, a projection of
BKPIECE1 onto (x, z), KPIECE1 rooted at the end nearer to the obstacles): ``torso_planner.plan.scene_ompl``.

Pipeline: ``torso_planner.plan.pipeline.run_pipeline`` with ``SceneValidity`` (start and goal tested, the straight
edge, OMPL, simplification and smoothing with ``SMOOTH_STEPS``, each re-checked edge by edge).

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

from torso_planner.errors import InvalidInputError
from torso_planner.status import Status
from torso_planner.validate import finite_scalar

from torso_planner.plan.objective_simplify import (SHORTCUT_ATTEMPTS, _cost_function, _edge_cost_function,
                                                   reduce_vertices_under_objective, shortcut_under_objective)
from torso_planner.plan.objectives import check_objective_name
from torso_planner.plan.ompl_run import check_max_iterations, checked_seed
from torso_planner.plan.pipeline import OmplProblem, PlanOptions, run_pipeline
from torso_planner.plan.registry import DEFAULT_PLANNER, PYTHON_OBJECTIVE_UNSUPPORTED, check_planner_name
from torso_planner.plan.scene_check import SceneCheck
from torso_planner.plan.scene_ompl import scene_problem, scene_space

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




class SceneValidity:
    """The pipeline's validity (``torso_planner.plan.pipeline``) of ``plan_in_scene``: (q1 [rad], x, z [m])
    states and edges decided by ``check``, OMPL set up with the scene planners' settings.

    Args:
        check: the scene's validity of states and edges.
        q1_slack_rad: the planning space's q1 interval: the ends' q1 widened by this [rad] (None: the q1 range).
        objective: "duration", "length" or None; vertex_cost_s: the duration objective's cost per edge [s] or None.
    """

    dim = 3
    smooth_steps = SMOOTH_STEPS
    direct_reason = "direct: the straight edge start -> goal is valid (planner not called)"
    zero_length_reason = "direct: AORRTC reported a zero-length path; the straight edge is valid"
    raw_invalid_reason = "the raw {planner} path failed the edge re-check"
    timeout_approximation = False

    def __init__(self, check: SceneCheck, q1_slack_rad: float | None, objective: str | None, vertex_cost_s: float | None):
        self.check, self.q1_slack_rad, self.objective, self.vertex_cost_s = check, q1_slack_rad, objective, vertex_cost_s
        self.state_problem, self.valid_edge, self.valid_path = check.state_problem, check.valid_edge, check.valid_path
        self.cost_of = _cost_function(objective, check, vertex_cost_s)
        """(K, 3) path -> the objective's cost of it (NaN without an objective)."""

    def ompl_problem(self, start: np.ndarray, goal: np.ndarray, planner: str, range_m: float | None) -> OmplProblem:
        """``scene_space`` and ``scene_problem``: the phase's space, validators and planner, set up."""
        space = scene_space(self.check, start, goal, self.q1_slack_rad)
        return scene_problem(space, self.check, start, goal, planner, self.objective, range_m, self.vertex_cost_s)

    def simplify_under_objective(self, pts: np.ndarray, seed: int) -> np.ndarray:
        """Random shortcuts, then a vertex reduction, of a (K, 3) path, each kept when it lowers the
        objective's cost (``pts`` itself when nothing improved)."""
        edge_cost = _edge_cost_function(self.objective, self.check, pts[0], pts[-1], self.vertex_cost_s)
        cand = shortcut_under_objective(self.check, pts, edge_cost, np.random.default_rng(seed), SHORTCUT_ATTEMPTS)
        return reduce_vertices_under_objective(self.check, cand, edge_cost)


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
    validity = SceneValidity(check, q1_slack_rad, objective, vertex_cost_s)
    ev0 = check.edges.n_evaluations
    options = PlanOptions(planner, seed, time_limit_s, simplify, smooth, allow_direct, range_m, max_iterations)
    out = run_pipeline(validity, start_a, goal_a, options)
    if out.ok:
        for n in out.notes:
            log.info("plan_in_scene: %s", n)   # expected outcomes of post-processing, also in the reason
    path = out.path
    sampled = math.nan if path is None else check.sampled_clearance(path)
    timings = dict(out.timings, total_s=time.perf_counter() - t0)
    return ScenePlanResult(out.status, out.reason, path, planner, seed, timings=timings,
                           n_validity_checks=out.n_validity_checks_solve, n_motion_checks=out.n_motion_checks_solve,
                           n_edge_evaluations=check.edges.n_evaluations - ev0, direct=out.direct,
                           straight_valid=out.straight_valid, post=out.post, sampled_clearance_m=sampled,
                           margin_m=check.margin_m, objective=objective,
                           cost=math.nan if path is None else validity.cost_of(path), n_motion_costs=out.n_motion_costs,
                           rooted_at_goal=out.rooted_at_goal)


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
