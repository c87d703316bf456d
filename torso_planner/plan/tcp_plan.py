"""Plan a TCP path (x, z) or (q1, x, z) inside a ``Workspace`` with OMPL, exactly edge-checked.

``plan_tcp_path`` runs the one planning pipeline (``torso_planner.plan.pipeline.run_pipeline``: start and
goal tested with ``Workspace.explain``'s constraint and amount, the straight segment returned without
OMPL when valid, OMPL seeded and solved, simplification and smoothing each re-checked) with
``WorkspaceValidity``: a state is valid when its (x, z) is valid in the workspace (and q1 within its
range), an edge when the exact ``SegmentChecker`` accepts its TCP segment. The result carries the path
as a numpy array and its length and clearance.
"""
from __future__ import annotations

import logging
import math
import time
import weakref
from dataclasses import dataclass, field

import numpy as np

from torso_planner.workspace.workspace import Workspace
from torso_planner.workspace.paths import min_clearance_along
from torso_planner.validate import finite_scalar
from torso_planner.errors import InvalidInputError

from torso_planner.workspace.segments import SegmentChecker
from torso_planner.plan.ompl_adapter import space_information, state_dim
from torso_planner.plan.ompl_run import check_max_iterations, checked_seed
from torso_planner.plan.pipeline import GOAL_THRESHOLD, OmplProblem, PlanOptions, run_pipeline
from torso_planner.plan.registry import DEFAULT_PLANNER, check_planner_name, make_planner
from torso_planner.status import Status

__all__ = ["GOAL_THRESHOLD", "CLEARANCE_SPACING_M", "TIMING_KEYS", "TcpPlanResult", "WorkspaceValidity",
           "plan_tcp_path", "segment_checker"]

log = logging.getLogger(__name__)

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


class WorkspaceValidity:
    """The pipeline's validity (``torso_planner.plan.pipeline``) of ``plan_tcp_path``: states (x, z) [m] or
    (q1 [rad], x, z [m]) valid in ``ws`` (q1 within its range), edges decided exactly by its ``SegmentChecker``.

    Args:
        ws: the workspace of the load case (torque limits, margins).
        with_q1: states are (q1, x, z); q1 interpolates linearly along an edge.
    """

    objective = None
    smooth_steps = (3,)
    direct_reason = "direct: the straight segment start -> goal is valid (planner not called)"
    zero_length_reason = "direct: AORRTC reported a zero-length path; the straight segment start -> goal is valid"
    raw_invalid_reason = "the raw {planner} path failed the exact edge re-check{notes}"
    timeout_approximation = True

    def __init__(self, ws: Workspace, with_q1: bool = False):
        self.ws, self.with_q1 = ws, bool(with_q1)
        self.dim = state_dim(self.with_q1)
        self.segments = segment_checker(ws)

    def state_problem(self, state: np.ndarray) -> str | None:
        """None when the (dim,) state is valid, else '<constraint>: <message>'."""
        if self.with_q1 and not self.ws.torso.q1_within(float(state[0])):
            lo, hi = self.ws.torso.q1_range_rad
            return (f"q1_range: q1 = {math.degrees(float(state[0])):.2f} deg outside "
                    f"[{math.degrees(lo):g}, {math.degrees(hi):g}] deg")
        xz = state[-2:]
        if self.ws.valid_xz(float(xz[0]), float(xz[1])):           # == ws.valid (tested), no numpy overhead
            return None
        v = self.ws.explain(xz)
        return f"{v.constraint}: {v.message}"

    def valid_edge(self, a: np.ndarray, b: np.ndarray) -> bool:
        """The straight edge between two (dim,) states (``valid_path`` of the two)."""
        return self.valid_path(np.stack([a, b]))

    def valid_path(self, pts: np.ndarray) -> bool:
        """Exact re-check of a (K, dim) path: every vertex and every edge (q1 range at every vertex)."""
        if pts.shape[0] < 2:
            return False
        if self.with_q1 and not np.all(self.ws.torso.q1_within(pts[:, 0])):
            return False
        return bool(self.segments.valid_path(pts[:, -2:]).all())

    def ompl_problem(self, start: np.ndarray, goal: np.ndarray, planner: str, range_m: float | None) -> OmplProblem:
        """Space (reach box), validity checker, exact motion validator and the planner, set up."""
        space = space_information(self.ws, self.with_q1, self.segments)
        return OmplProblem.set_up(space, start, goal, lambda si: make_planner(planner, si, range_m))


def _metrics(ws: Workspace, pts: np.ndarray, clearance: bool = True) -> tuple[float, float]:
    xz = pts[:, -2:]
    seg = np.diff(xz, axis=0)
    lens = np.hypot(seg[:, 0], seg[:, 1])
    if not clearance:
        return float(lens.sum()), math.nan
    return float(lens.sum()), min_clearance_along(ws, xz, CLEARANCE_SPACING_M)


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
    options = PlanOptions(planner, seed, time_limit_s, simplify, smooth, allow_direct, range_m, max_iterations)
    out = run_pipeline(WorkspaceValidity(ws, with_q1), start_a, goal_a, options)
    timings = dict(out.timings, metrics_s=0.0)
    length, clr = math.nan, math.nan
    if out.ok:
        for n in out.notes:
            log.warning("plan_tcp_path: %s", n)
        tm = time.perf_counter()
        length, clr = _metrics(ws, out.path, measure_clearance)
        timings["metrics_s"] = time.perf_counter() - tm
    timings["total_s"] = time.perf_counter() - t0
    return TcpPlanResult(status=out.status, reason=out.reason, path=out.path, planner=planner, seed=seed,
                         timings=timings, n_validity_checks=out.n_validity_checks, n_motion_checks=out.n_motion_checks,
                         length_m=length, min_clearance_m=clr, direct=out.direct, with_q1=with_q1, post=out.post)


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
