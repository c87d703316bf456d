"""Plan a TCP path (x, z) or (q1, x, z) inside a ``Workspace`` with OMPL, exactly edge-checked.

Pipeline (re-check after every transformation):

1. validate the inputs; start and goal states are tested (``START_INVALID`` / ``GOAL_INVALID``
   with ``Workspace.explain``'s constraint and amount);
2. if the straight segment start -> goal is valid (exact ``SegmentChecker``), return it without
   calling OMPL (``direct=True``; avoids AORRTC's "zero-length path" quirk) unless
   ``allow_direct=False``;
3. seed OMPL (``ou.RNG.setSeed`` before any OMPL object is created), build the space, validity
   checker and exact motion validator, and solve within the time limit (``TIMEOUT`` without an
   exact solution);
4. simplify (``reduceVertices`` + ``collapseCloseVertices`` + ``partialShortcutPath``) and smooth
   (``smoothBSpline``), each followed by an exact re-check of every edge; a post-processed path
   that fails falls back to the previous one (``PATH_INVALID`` only if the raw path fails).

The result carries the path as a numpy array (no OMPL objects escape: notes §9).
"""
from __future__ import annotations

import logging
import math
import time
import weakref
from dataclasses import dataclass, field

import numpy as np
from ompl import base as ob
from ompl import geometric as og

from torso_planner.workspace.workspace import Workspace
from torso_planner.workspace.paths import min_clearance_along
from torso_planner.validate import finite_scalar
from torso_planner.errors import InvalidInputError

from torso_planner.workspace.segments import SegmentChecker
from torso_planner.plan.ompl_adapter import set_state, space_information, state_dim, state_to_array
from torso_planner.plan.ompl_run import check_max_iterations, checked_seed, set_seed_quietly, termination_condition
from torso_planner.plan.registry import DEFAULT_PLANNER, check_planner_name, make_planner
from torso_planner.status import Status

log = logging.getLogger(__name__)

GOAL_THRESHOLD = 1e-9
"""Goal tolerance in state-space units; the goal state itself ends the path (it is snapped)."""

CLEARANCE_SPACING_M = 0.01
"""Sample spacing along the path for ``min_clearance_m`` [m] (vertices always included)."""

TIMING_KEYS = ("setup_s", "solve_s", "simplify_s", "smooth_s", "recheck_s", "metrics_s", "total_s")
"""Keys of ``TcpPlanResult.timings`` [s]: OMPL setup (seed, space, checker, planner), solve,
simplification, smoothing, exact segment checks outside OMPL (the direct segment and every
re-check), length/clearance metrics, and the whole call."""

_checkers: "weakref.WeakKeyDictionary[Workspace, SegmentChecker]" = weakref.WeakKeyDictionary()


def segment_checker(ws: Workspace) -> SegmentChecker:
    """The (cached) exact segment checker of a workspace."""
    sc = _checkers.get(ws)
    if sc is None:
        sc = _checkers[ws] = SegmentChecker(ws)
    return sc


@dataclass(frozen=True)
class TcpPlanResult:
    """Outcome of ``plan_tcp_path``.

    Attributes:
        status: ``Status.OK``, ``START_INVALID``, ``GOAL_INVALID``, ``TIMEOUT`` or ``PATH_INVALID``.
        reason: human-readable explanation (constraint and amount for invalid states; which
            post-processing step was kept; "direct" when OMPL was not called).
        path: (K, 2) (x, z) [m] or (K, 3) (q1 [rad], x, z [m]) read-only array; None unless ok.
        planner: planner name requested.
        seed: OMPL seed used.
        timings: seconds per step, keys ``TIMING_KEYS``.
        n_validity_checks: OMPL state validity calls (``isValid``).
        n_motion_checks: OMPL motion validator calls (``checkMotion``).
        length_m: TCP path length in the x-z plane [m] (NaN unless ok).
        min_clearance_m: smallest ``Workspace.clearance`` on the path, sampled every
            ``CLEARANCE_SPACING_M`` and at the vertices [m] (NaN unless ok or when not measured).
        direct: True when the straight start -> goal segment was returned without OMPL.
        with_q1: True for (q1, x, z) states.
        post: which post-processing the returned path had: "raw", "simplified" or "smoothed".
    """

    status: Status
    reason: str
    path: np.ndarray | None
    planner: str
    seed: int
    timings: dict = field(default_factory=dict)
    n_validity_checks: int = 0
    n_motion_checks: int = 0
    length_m: float = math.nan
    min_clearance_m: float = math.nan
    direct: bool = False
    with_q1: bool = False
    post: str = ""

    @property
    def ok(self) -> bool:
        return self.status is Status.OK

    @property
    def tcp_path(self) -> np.ndarray | None:
        """(K, 2) TCP (x, z) part of the path [m], or None."""
        if self.path is None:
            return None
        return self.path[:, -2:]

    def check(self, ws: Workspace) -> bool:
        """Re-check every edge of the path exactly in ``ws`` (and the q1 range); False without a path."""
        if self.path is None:
            return False
        edges_ok = bool(segment_checker(ws).valid_path(self.path[:, -2:]).all())
        xz_ok = bool(np.all(ws.valid(self.path[:, -2:])))
        if self.with_q1:
            xz_ok &= bool(np.all(ws.torso.q1_within(self.path[:, 0])))
        return edges_ok and xz_ok


def _as_state(value, name: str, dim: int) -> np.ndarray:
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InvalidInputError(name, f"expected {dim} numbers, got {value!r}") from exc
    if arr.shape != (dim,):
        what = "(q1, x, z)" if dim == 3 else "(x, z)"
        raise InvalidInputError(name, f"expected shape ({dim},) {what}, got shape {arr.shape}")
    if not np.isfinite(arr).all():
        raise InvalidInputError(name, f"contains NaN or inf: {arr.tolist()}")
    return arr


def _state_problem(ws: Workspace, state: np.ndarray, with_q1: bool) -> str | None:
    """None when the state is valid, else '<constraint>: <message>'."""
    if with_q1:
        q1 = float(state[0])
        if not ws.torso.q1_within(q1):
            lo, hi = ws.torso.q1_range_rad
            return (f"q1_range: q1 = {math.degrees(q1):.2f} deg outside "
                    f"[{math.degrees(lo):g}, {math.degrees(hi):g}] deg")
    xz = state[-2:]
    if ws.valid_xz(float(xz[0]), float(xz[1])):                 # == ws.valid (tested), no numpy overhead
        return None
    v = ws.explain(xz)
    return f"{v.constraint}: {v.message}"


def _to_numpy(path, dim: int) -> np.ndarray:
    return np.array([state_to_array(s, dim) for s in path.getStates()], dtype=float)


def _path_ok(sc: SegmentChecker, ws: Workspace, pts: np.ndarray, with_q1: bool) -> bool:
    """Exact re-check: every vertex and every edge (q1 range at every vertex)."""
    if pts.shape[0] < 2:
        return False
    if with_q1 and not np.all(ws.torso.q1_within(pts[:, 0])):
        return False
    return bool(sc.valid_path(pts[:, -2:]).all())


def _metrics(ws: Workspace, pts: np.ndarray, clearance: bool = True) -> tuple[float, float]:
    xz = pts[:, -2:]
    seg = np.diff(xz, axis=0)
    lens = np.hypot(seg[:, 0], seg[:, 1])
    if not clearance:
        return float(lens.sum()), math.nan
    return float(lens.sum()), min_clearance_along(ws, xz, CLEARANCE_SPACING_M)


def _result(status, reason, planner, seed, timings, t0, **kw) -> TcpPlanResult:
    timings = dict(timings)
    for k in TIMING_KEYS:
        timings.setdefault(k, 0.0)
    timings["total_s"] = time.perf_counter() - t0
    path = kw.pop("path", None)
    if path is not None:
        path = np.array(path, dtype=float)
        path.setflags(write=False)
    return TcpPlanResult(status=status, reason=reason, path=path, planner=planner, seed=seed,
                         timings=timings, **kw)


def plan_tcp_path(ws: Workspace, start, goal, *, planner: str = DEFAULT_PLANNER, seed: int = 0,
                  time_limit_s: float = 1.0, simplify: bool = True, smooth: bool = True,
                  with_q1: bool = False, allow_direct: bool = True, range_m: float | None = None,
                  max_iterations: int | None = None, measure_clearance: bool = True) -> TcpPlanResult:
    """Plan a collision-free (workspace-valid) TCP path from ``start`` to ``goal``.

    Args:
        ws: the workspace of the load case (torque limits, margins).
        start, goal: (2,) (x, z) [m], or (3,) (q1 [rad], x, z [m]) when ``with_q1``.
        planner: a name from ``torso_planner.plan.registry.planner_names()``.
        seed: >= 0; OMPL is seeded with ``seed + 1`` (it rejects 0) by ``ou.RNG.setSeed`` before
            any OMPL object is created.
            Same seed and arguments -> identical path (optimizing planners: only with
            ``max_iterations``, since their iteration count depends on the clock otherwise).
        time_limit_s: planner time limit [s] (simplification and smoothing are extra).
        simplify: shortcut the raw path (exact motion validator, then re-checked).
        smooth: B-spline smoothing (exact motion validator, then re-checked).
        with_q1: plan in (q1, x, z); q1 interpolates linearly within its range.
        allow_direct: return a valid straight start -> goal segment without calling OMPL.
        range_m: planner extension range (state-space units), None for OMPL's default.
        max_iterations: also stop after this many termination-condition polls (deterministic).
        measure_clearance: compute ``min_clearance_m`` (``Workspace.clearance`` along the path,
            about 0.5 ms); False leaves it NaN (for timing the planner alone).

    Returns:
        ``TcpPlanResult``; expected failures are statuses, never exceptions.

    Raises:
        InvalidInputError / UnknownNameError: malformed arguments or unknown planner name.
    """
    t0 = time.perf_counter()
    start_a, goal_a, seed, time_limit_s = _checked_arguments(ws, start, goal, planner, seed, time_limit_s,
                                                             max_iterations, with_q1)
    run = _TcpRun(ws, start_a, goal_a, with_q1, t0, dict(planner=planner, seed=seed, with_q1=with_q1),
                  measure_clearance)
    for what, s, st in (("start", start_a, Status.START_INVALID), ("goal", goal_a, Status.GOAL_INVALID)):
        problem = _state_problem(ws, s, with_q1)
        if problem is not None:
            return run.fail(st, f"{what} is infeasible: {problem}")

    sc = run.sc = segment_checker(ws)
    straight = np.stack([start_a, goal_a])
    tr = time.perf_counter()
    direct_ok = bool(sc.valid(start_a[-2:], goal_a[-2:]))       # q1 ends are in range already
    run.timings["recheck_s"] = time.perf_counter() - tr
    if allow_direct and direct_ok:
        return run.finish(straight, "direct: the straight segment start -> goal is valid (planner not called)",
                          "raw", direct=True)

    # ------------------------------------------------------------ OMPL
    ts = time.perf_counter()
    set_seed_quietly(seed + 1)
    si, checker, mv, pdef, pl = _ompl_problem(ws, with_q1, sc, start_a, goal_a, planner, range_m)
    run.timings["setup_s"] = time.perf_counter() - ts
    ts = time.perf_counter()
    status = pl.solve(termination_condition(time_limit_s, max_iterations))
    run.timings["solve_s"] = time.perf_counter() - ts
    counts = dict(n_valid=checker.n_checks, n_motion=mv.n_checks)
    if not (status == ob.PlannerStatus.EXACT_SOLUTION and pdef.hasExactSolution()):
        if planner == "AORRTC" and status == ob.PlannerStatus.INVALID_GOAL and direct_ok:
            return run.finish(straight, "direct: AORRTC reported a zero-length path; the straight segment "
                                        "start -> goal is valid", "raw", direct=True, **counts)
        return run.fail(Status.TIMEOUT, _timeout_reason(planner, status, pdef, time_limit_s),
                        n_validity_checks=counts["n_valid"], n_motion_checks=counts["n_motion"])

    path = og.PathGeometric(pdef.getSolutionPath())
    raw = _to_numpy(path, run.dim)
    raw[0], raw[-1] = start_a, goal_a                              # snap (goal tolerance 1e-9)
    best, post, notes = _post_process(run, si, pdef, path, raw, simplify, smooth)
    if post == "raw" and not run.path_ok(raw):
        return run.fail(Status.PATH_INVALID, f"the raw {planner} path failed the exact edge re-check"
                        + ("; " + "; ".join(notes) if notes else ""),
                        n_validity_checks=checker.n_checks, n_motion_checks=mv.n_checks)
    reason = f"{planner} found a path ({post}, {best.shape[0]} states)" + ("; " + "; ".join(notes) if notes else "")
    for n in notes:
        log.warning("plan_tcp_path: %s", n)
    return run.finish(best, reason, post, n_valid=checker.n_checks, n_motion=mv.n_checks)


def _checked_arguments(ws, start, goal, planner, seed, time_limit_s, max_iterations, with_q1):
    """(start, goal, seed, time_limit_s) of ``plan_tcp_path`` validated (InvalidInputError, UnknownNameError)."""
    check_planner_name(planner)
    dim = state_dim(with_q1)
    start_a = _as_state(start, "start", dim)
    goal_a = _as_state(goal, "goal", dim)
    seed = checked_seed(seed)
    time_limit_s = finite_scalar(time_limit_s, "time_limit_s", positive=True)
    check_max_iterations(max_iterations)
    if not isinstance(ws, Workspace):
        raise InvalidInputError("ws", f"expected a Workspace, got {type(ws).__name__}")
    return start_a, goal_a, seed, time_limit_s


class _TcpRun:
    """One ``plan_tcp_path`` call: its workspace and ends, timings, exact re-checks and the result it returns."""

    def __init__(self, ws: Workspace, start: np.ndarray, goal: np.ndarray, with_q1: bool, t0: float, common: dict,
                 measure_clearance: bool):
        self.ws, self.start, self.goal, self.with_q1 = ws, start, goal, with_q1
        self.t0, self.common, self.measure_clearance = t0, common, measure_clearance
        self.dim = state_dim(with_q1)
        self.sc: SegmentChecker | None = None
        self.timings: dict[str, float] = {}

    def fail(self, status: Status, reason: str, **kw) -> TcpPlanResult:
        return _result(status, reason, timings=self.timings, t0=self.t0, **kw, **self.common)

    def finish(self, pts, reason, post, n_valid=0, n_motion=0, direct=False) -> TcpPlanResult:
        """The ``Status.OK`` result with the path's length and clearance."""
        tm = time.perf_counter()
        length, clr = _metrics(self.ws, pts, self.measure_clearance)
        self.timings["metrics_s"] = time.perf_counter() - tm
        return _result(Status.OK, reason, path=pts, timings=self.timings, t0=self.t0, n_validity_checks=n_valid,
                       n_motion_checks=n_motion, length_m=length, min_clearance_m=clr, direct=direct,
                       post=post, **self.common)

    def path_ok(self, pts: np.ndarray) -> bool:
        """``_path_ok``, its time added to ``recheck_s``."""
        tr = time.perf_counter()
        ok = _path_ok(self.sc, self.ws, pts, self.with_q1)
        self.timings["recheck_s"] += time.perf_counter() - tr
        return ok

    def recheck(self, path_obj):
        """The post-processed path as (K, dim) with exact endpoints, and whether every edge is valid."""
        cand = _to_numpy(path_obj, self.dim)
        cand[0], cand[-1] = self.start, self.goal
        return cand, self.path_ok(cand)


def _ompl_problem(ws: Workspace, with_q1: bool, sc: SegmentChecker, start, goal, planner: str, range_m):
    """(si, validity checker, motion validator, problem definition, planner set up) of start -> goal."""
    si, checker, mv = space_information(ws, with_q1, sc)
    s_state, g_state = si.allocState(), si.allocState()
    set_state(s_state, start)
    set_state(g_state, goal)
    pdef = ob.ProblemDefinition(si)
    pdef.setStartAndGoalStates(s_state, g_state, GOAL_THRESHOLD)
    pl = make_planner(planner, si, range_m)
    pl.setProblemDefinition(pdef)
    pl.setup()
    return si, checker, mv, pdef, pl


def _timeout_reason(planner: str, status, pdef, time_limit_s: float) -> str:
    diff = pdef.getSolutionDifference() if pdef.hasApproximateSolution() else math.nan
    return (f"no exact solution within {time_limit_s:g} s with {planner} (status {status}"
            + (f", best approximate path ends {diff:.3g} from the goal" if math.isfinite(diff) and diff >= 0 else "")
            + ")")


def _post_process(run: _TcpRun, si, pdef, path, raw: np.ndarray, simplify: bool, smooth: bool):
    """(best path, "raw" / "simplified" / "smoothed", notes): simplification and smoothing of OMPL's
    ``path``, each re-checked exactly (a step whose path fails falls back to the previous one)."""
    best, post, notes = raw, "raw", []
    ps = og.PathSimplifier(si) if (simplify or smooth) else None
    if simplify:
        tm = time.perf_counter()
        ps.reduceVertices(path)
        ps.collapseCloseVertices(path)
        for _ in range(5):
            if not ps.partialShortcutPath(path):
                break
        run.timings["simplify_s"] = time.perf_counter() - tm
        cand, good = run.recheck(path)
        if good:
            best, post = cand, "simplified"
        else:
            notes.append("the simplified path failed its re-check; kept the raw path")
            path = og.PathGeometric(pdef.getSolutionPath())
    if smooth:
        tm = time.perf_counter()
        ps.smoothBSpline(path, 3)
        run.timings["smooth_s"] = time.perf_counter() - tm
        cand, good = run.recheck(path)
        if good:
            best, post = cand, "smoothed"
        else:
            notes.append(f"the smoothed path failed its re-check; kept the {post} path")
    return best, post, notes
