"""The one OMPL planning pipeline: start/goal tests, the straight edge, OMPL, post-processing re-checked edge by edge.

``run_pipeline(validity, start, goal, options)`` runs ``plan_tcp_path`` (``tcp_plan.WorkspaceValidity``) and
``plan_in_scene`` (``scene_plan.SceneValidity``): (1) start and goal tested (``START_INVALID`` /
``GOAL_INVALID`` with the validity's explanation); (2) a valid straight edge start -> goal returned
without OMPL (``direct``; it also avoids AORRTC's "zero-length path" quirk) unless ``allow_direct`` is
False; (3) OMPL seeded (``ou.RNG.setSeed(seed + 1)`` before any OMPL object exists), the problem built by
the validity (space, validity checker, exact motion validator, planner) and solved (``TIMEOUT`` without
an exact solution); (4) simplification (``reduceVertices``, ``collapseCloseVertices``, ``partialShortcutPath``,
then the validity's simplification under its objective) and smoothing (``smoothBSpline`` with each of the
validity's steps in turn), each re-checked edge by edge: a step whose path fails (or, with an objective,
costs more) falls back to the previous path, ``PATH_INVALID`` only if the raw path fails.

A validity has ``dim`` (state width), ``objective`` (name or None), ``smooth_steps``, its reasons
``direct_reason`` (the straight edge returned without OMPL), ``zero_length_reason`` (the same after
AORRTC's zero-length path), ``raw_invalid_reason`` (format fields ``planner``, ``notes``) and
``timeout_approximation`` (a timeout says how far the best approximate path ends), ``state_problem(s)`` (None when the (dim,) state is valid, else '<constraint>: <amount>'),
``valid_edge(a, b)``, ``valid_path(pts)`` ((K, dim): K >= 2 and every edge valid),
``ompl_problem(start, goal, planner, range_m)`` (an ``OmplProblem``) and, with an objective, ``cost_of(pts)``
and ``simplify_under_objective(pts, seed)``. No OMPL object leaves: the outcome holds numpy arrays.
"""
from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from ompl import base as ob
from ompl import geometric as og
from ompl import util as ou

from torso_planner.status import Status

from torso_planner.plan.ompl_adapter import set_state, state_to_array
from torso_planner.plan.ompl_run import set_seed_quietly, termination_condition

GOAL_THRESHOLD = 1e-9
"""Goal tolerance in state-space units; the goal state itself ends the path (it is snapped)."""

PIPELINE_TIMING_KEYS = ("setup_s", "solve_s", "simplify_s", "smooth_s", "recheck_s")
"""Keys of ``PipelineOutcome.timings`` [s]: OMPL setup (seed, space, checkers, planner), solve,
simplification, smoothing and the re-checks outside OMPL (the straight edge and every path re-check)."""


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


def ompl_path(si, arr: np.ndarray):
    """A ``PathGeometric`` through the (K, dim) states ``arr``."""
    states = []
    for row in arr:
        st_ = si.allocState()
        set_state(st_, row)
        states.append(st_)
    return og.PathGeometric(si, states)


@dataclass
class OmplProblem:
    """One OMPL problem start -> goal, its planner set up (``OmplProblem.set_up``): the ``SpaceInformation``,
    ``ProblemDefinition``, planner, OMPL objective (None: the planner's default), whether OMPL plans from
    the goal to the start, the log muting of setup and solve, and the checkers of ``si`` (they count
    their calls in ``n_checks``)."""

    si: object
    pdef: object
    planner: object
    objective: object | None
    rooted_at_goal: bool
    quiet: _quiet_ompl
    validity_checker: object = None
    motion_validator: object = None

    @classmethod
    def set_up(cls, space, start: np.ndarray, goal: np.ndarray, new_planner: Callable, objective=None,
               rooted_at_goal: bool = False, quiet: bool = False) -> OmplProblem:
        """The problem on ``space`` = (si, validity checker, motion validator), set up (si already is):
        (dim,) ``start`` and ``goal`` (swapped for OMPL when ``rooted_at_goal``), the OMPL ``objective``
        (or None) and the planner ``new_planner(si)``; ``quiet``: OMPL's warnings muted in setup and solve."""
        si, vc, mv = space
        s_state, g_state = si.allocState(), si.allocState()
        set_state(s_state, goal if rooted_at_goal else start)
        set_state(g_state, start if rooted_at_goal else goal)
        pdef = ob.ProblemDefinition(si)
        pdef.setStartAndGoalStates(s_state, g_state, GOAL_THRESHOLD)
        if objective is not None:
            pdef.setOptimizationObjective(objective)
        pl = new_planner(si)
        pl.setProblemDefinition(pdef)
        muted = _quiet_ompl(quiet)
        with muted:
            pl.setup()
        return cls(si, pdef, pl, objective, rooted_at_goal, muted, vc, mv)

    def solve(self, time_limit_s: float, max_iterations: int | None):
        """OMPL's status of ``solve`` within the time limit (and ``max_iterations`` polls)."""
        ptc = termination_condition(time_limit_s, max_iterations)
        with self.quiet:
            return self.planner.solve(ptc)

    def solution(self):
        """A copy of OMPL's solution, from the start to the goal."""
        p = og.PathGeometric(self.pdef.getSolutionPath())
        if self.rooted_at_goal:
            p.reverse()
        return p

    def counts(self) -> tuple[int, int]:
        """(validity checks, motion checks) OMPL asked for so far."""
        return self.validity_checker.n_checks, self.motion_validator.n_checks


@dataclass(frozen=True)
class PlanOptions:
    """The validated arguments of ``plan_tcp_path`` and ``plan_in_scene``: planner name, seed (>= 0; OMPL
    gets ``seed + 1``), solve limit [s], the post-processing steps, whether a valid straight edge is
    returned without OMPL, the planner range (state-space units, None: default) and termination polls."""

    planner: str
    seed: int
    time_limit_s: float
    simplify: bool = True
    smooth: bool = True
    allow_direct: bool = True
    range_m: float | None = None
    max_iterations: int | None = None


@dataclass(frozen=True)
class PipelineOutcome:
    """What ``run_pipeline`` found, which the entries turn into their results: status and reason as there,
    the (K, dim) read-only path (None unless ok), its post-processing, ``direct`` and ``straight_valid``
    (the straight edge start -> goal is valid; False when not tested), ``timings`` [s] (keys
    ``PIPELINE_TIMING_KEYS``), OMPL's validity and motion checks (post-processing included; ``_solve``:
    during the solve only), the objective's ``motionCost`` calls during the solve, whether OMPL planned
    from the goal, and the notes on post-processed paths not kept (also in the reason)."""

    status: Status
    reason: str
    path: np.ndarray | None
    post: str = ""
    direct: bool = False
    straight_valid: bool = False
    timings: dict = field(default_factory=dict)
    n_validity_checks: int = 0
    n_motion_checks: int = 0
    n_validity_checks_solve: int = 0
    n_motion_checks_solve: int = 0
    n_motion_costs: int = 0
    rooted_at_goal: bool = False
    notes: tuple[str, ...] = ()

    @property
    def ok(self) -> bool:
        return self.status is Status.OK


class _Run:
    """One ``run_pipeline`` call: its validity, ends, timings, OMPL problem and the outcome it returns."""

    def __init__(self, validity, start: np.ndarray, goal: np.ndarray, options: PlanOptions):
        self.validity, self.start, self.goal, self.options = validity, start, goal, options
        self.timings = {k: 0.0 for k in PIPELINE_TIMING_KEYS}
        self.problem: OmplProblem | None = None
        self.solved: dict = {}

    def timed(self, key: str, fn, *args):
        """``fn(*args)``, its time added to ``timings[key]``."""
        t = time.perf_counter()
        out = fn(*args)
        self.timings[key] += time.perf_counter() - t
        return out

    def valid_path(self, pts: np.ndarray) -> bool:
        return self.timed("recheck_s", self.validity.valid_path, pts)

    def states(self, path) -> np.ndarray:
        """An OMPL path as (K, dim) states with the exact start and goal."""
        arr = np.array([state_to_array(s, self.validity.dim) for s in path.getStates()], dtype=float)
        arr[0], arr[-1] = self.start, self.goal
        return arr

    def better(self, cand: np.ndarray, cur: np.ndarray) -> bool:
        """A post-processed candidate is kept only when not costlier (with an objective)."""
        v = self.validity
        return v.objective is None or v.cost_of(cand) <= v.cost_of(cur) * (1.0 + 1e-9)

    def outcome(self, status: Status, reason: str, path=None, **kw) -> PipelineOutcome:
        if path is not None:
            path = np.array(path, dtype=float)
            path.setflags(write=False)
        if self.problem is not None:
            kw["n_validity_checks"], kw["n_motion_checks"] = self.problem.counts()
        return PipelineOutcome(status, reason, path, timings=dict(self.timings), **self.solved, **kw)


def run_pipeline(validity, start: np.ndarray, goal: np.ndarray, options: PlanOptions) -> PipelineOutcome:
    """Plan from the (dim,) ``start`` to ``goal`` valid for ``validity`` (module docstring); expected
    failures are statuses. The arguments are validated by the caller."""
    run = _Run(validity, start, goal, options)
    for what, s, st in (("start", start, Status.START_INVALID), ("goal", goal, Status.GOAL_INVALID)):
        problem = validity.state_problem(s)
        if problem is not None:
            return run.outcome(st, f"{what} is infeasible: {problem}")

    planner = options.planner
    straight_ok = bool(run.timed("recheck_s", validity.valid_edge, start, goal))
    straight = np.stack([start, goal])
    if options.allow_direct and straight_ok:
        return run.outcome(Status.OK, validity.direct_reason, straight, post="raw", direct=True, straight_valid=True)

    ts = time.perf_counter()
    set_seed_quietly(options.seed + 1)
    problem = run.problem = validity.ompl_problem(start, goal, planner, options.range_m)
    run.timings["setup_s"] = time.perf_counter() - ts
    status = run.timed("solve_s", problem.solve, options.time_limit_s, options.max_iterations)
    run.solved = dict(zip(("n_validity_checks_solve", "n_motion_checks_solve"), problem.counts()),
                      rooted_at_goal=problem.rooted_at_goal, n_motion_costs=getattr(problem.objective, "n_motion_costs", 0))
    if not (status == ob.PlannerStatus.EXACT_SOLUTION and problem.pdef.hasExactSolution()):
        if planner == "AORRTC" and status == ob.PlannerStatus.INVALID_GOAL and straight_ok:
            return run.outcome(Status.OK, validity.zero_length_reason, straight, post="raw", direct=True, straight_valid=True)
        return run.outcome(Status.TIMEOUT, _timeout_reason(planner, status, problem, options.time_limit_s,
                                                           validity.timeout_approximation), straight_valid=straight_ok)

    path = problem.solution()
    raw = run.states(path)
    best, post, notes = _post_process(run, path, raw)
    tail = "; " + "; ".join(notes) if notes else ""
    if post == "raw" and not run.valid_path(raw):
        return run.outcome(Status.PATH_INVALID, validity.raw_invalid_reason.format(planner=planner, notes=tail),
                           straight_valid=straight_ok)
    rooted = ", planned from the goal" if problem.rooted_at_goal else ""
    return run.outcome(Status.OK, f"{planner} found a path ({post}, {best.shape[0]} states{rooted})" + tail, best,
                       post=post, straight_valid=straight_ok, notes=tuple(notes))


def _timeout_reason(planner: str, status, problem: OmplProblem, time_limit_s: float, approximation: bool) -> str:
    detail = ""
    if approximation:
        pdef = problem.pdef
        diff = pdef.getSolutionDifference() if pdef.hasApproximateSolution() else math.nan
        if math.isfinite(diff) and diff >= 0:
            detail = f", best approximate path ends {diff:.3g} from the goal"
    return f"no exact solution within {time_limit_s:g} s with {planner} (status {status}{detail})"


def _post_process(run: _Run, path, raw: np.ndarray):
    """(best path, "raw" / "simplified" / "smoothed", notes): simplification and smoothing of OMPL's
    ``path`` (whose states are ``raw``), each re-checked (a step whose path fails falls back)."""
    v, opts, problem = run.validity, run.options, run.problem
    best, post, notes = raw, "raw", []
    if opts.simplify or opts.smooth:
        si, obj = problem.si, problem.objective
        ps = og.PathSimplifier(si) if obj is None else og.PathSimplifier(si, problem.pdef.getGoal(), obj)
    if opts.simplify:
        tm = time.perf_counter()
        ps.reduceVertices(path)
        ps.collapseCloseVertices(path)
        for _ in range(5):
            if not ps.partialShortcutPath(path):
                break
        run.timings["simplify_s"] += time.perf_counter() - tm
        cand = run.states(path)
        if not run.valid_path(cand):
            notes.append("the simplified path failed its re-check; kept the raw path")
        elif not run.better(cand, best):
            notes.append(f"the simplified path costs more ({v.objective}); kept the raw path")
        else:
            best, post = cand, "simplified"
        if v.objective is not None:
            cand = run.timed("simplify_s", v.simplify_under_objective, best, opts.seed)
            if cand is not best:
                best, post = cand, "simplified"
    if opts.smooth:
        # B-spline smoothing of the best path so far; after a failed re-check, the next (smaller) step count
        for steps in v.smooth_steps:
            tm = time.perf_counter()
            path = ompl_path(problem.si, best)
            ps.smoothBSpline(path, steps)
            run.timings["smooth_s"] += time.perf_counter() - tm
            cand = run.states(path)
            if run.valid_path(cand):
                best, post = cand, "smoothed"
                break
        else:
            notes.append(f"the smoothed path failed its re-check; kept the {post} path")
    return best, post, notes
