"""Where the TCP can be to grasp an object on the floor (docs/model.md §3).

The reach model is part of the robot description (``torso_planner.model.reach.ReachModel``, re-exported
here); this module searches the grasp pose.

The hands reach the object when the shoulder midpoint (a fixed offset from the TCP in the
upright chest frame) is within the usable arm reach of the grasp point, with the hands +-lateral
from the object centre. In TCP space that is a disc:

    |(x, z) - (d - shoulder_forward, grasp_height - hip_height - shoulder_up)| <= sqrt(reach^2 - lateral^2)

The grasp pose must be valid for the approach load case (upper body only) *and* for the lift
load case (upper body + payload), since the robot holds the pose after grasping. Among those
poses, the one with the largest worst-case clearance (to both workspaces and the reach disc) is
chosen; if there is none, the report names the binding constraint at the pose that comes closest.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from torso_planner.workspace.workspace import Workspace
from torso_planner.model.reach import ReachModel

__all__ = ["ReachModel", "GraspChoice", "choose_grasp", "grasp_exists", "grasp_search"]


@dataclass(frozen=True)
class GraspChoice:
    """Outcome of the grasp-pose search.

    Attributes:
        feasible: a pose valid for both load cases exists.
        tcp: chosen grasp pose (x, z) [m] (or the closest-to-feasible pose when not feasible).
        clearance_m: worst-case clearance at the pose over both workspaces and the reach disc [m].
        reason: empty when feasible; otherwise which constraint fails at the closest pose and by how much.
        n_candidates: number of feasible cell centres the certified search evaluated (0 when infeasible).
    """

    feasible: bool
    tcp: np.ndarray
    clearance_m: float
    reason: str
    n_candidates: int


CERTIFY_TOL_M = 1e-6
"""Cells of the certified search are refined down to this half-size [m]: a feasible region thinner
than about this is not found (and is not a pose a robot can hold)."""
OPTIMALITY_GAP_M = 1e-4
"""The chosen pose's score is within this of the best possible score [m]."""


def _score(approach: Workspace, lift: Workspace, centre: np.ndarray, radius: float, pts: np.ndarray) -> np.ndarray:
    """min(clearance_approach, clearance_lift, reach-disc slack) at (N, 2) points [m].

    Each term is 1-Lipschitz in the TCP position (signed distances), so is the minimum: a cell of
    circumradius r around p holds no point scoring above score(p) + r.
    """
    slack = radius - np.hypot(pts[:, 0] - centre[0], pts[:, 1] - centre[1])
    return np.minimum(np.minimum(approach.clearance(pts), lift.clearance(pts)), slack)


REPORT_GRID_M = 0.005
"""Grid spacing of the failure report's search for the pose closest to valid [m]."""


def choose_grasp(reach: ReachModel, object_distance_m: float, approach: Workspace, lift: Workspace,
                 *, grid_m: float = 0.05, keep_clear=None) -> GraspChoice:
    """The grasp pose that maximises min(clearance_approach, clearance_lift, reach-disc slack),
    found by a certified branch and bound; "no grasp pose" is then a proof, not a sampling miss.

    ``keep_clear``: optional (slack, describe): ``slack`` maps (N, 2) TCP poses to a 1-Lipschitz
    slack [m] (>= 0 where the pose is acceptable, e.g. the held payload far enough from the robot's
    own chest) that joins the minimum; ``describe(None)`` names the requirement, ``describe(slack)``
    the amount at a pose. When only that term rules out every pose, the reason says so, with its
    amount at the pose the load cases alone would choose.

    The score is 1-Lipschitz (``_score``), so a square cell of half-size h with centre score v holds
    no better point than v + sqrt(2) h. Cells over the reach disc are split into four until every
    cell is either pruned (it cannot beat the best pose found, or cannot reach score 0 while no
    feasible pose is known) or smaller than ``CERTIFY_TOL_M``. The chosen pose is within
    ``OPTIMALITY_GAP_M`` of the best score. Deterministic. ``grid_m`` is the initial cell size [m].
    """
    centre, radius = reach.disc(object_distance_m)
    torso = approach.torso
    rmax = torso.l2_m + torso.l3_m
    x0, x1 = max(centre[0] - radius, -rmax), min(centre[0] + radius, rmax)
    z0, z1 = max(centre[1] - radius, -rmax), min(centre[1] + radius, rmax)
    if x0 > x1 or z0 > z1 or np.hypot(*centre) > radius + rmax:
        return GraspChoice(False, centre, -float("inf"),
                           f"the object at {object_distance_m:g} m is out of the arm reach for any TCP pose", 0)
    def score(p):
        v = _score(approach, lift, centre, radius, p)
        return v if keep_clear is None else np.minimum(v, keep_clear[0](p))

    best_v, best_p, n_feasible = _branch_and_bound(score, (x0, x1, z0, z1), grid_m, stop_at_feasible=False)
    if best_v >= 0.0:
        return GraspChoice(True, best_p, best_v, "", n_feasible)
    if keep_clear is not None:
        alone = choose_grasp(reach, object_distance_m, approach, lift, grid_m=grid_m)
        if alone.feasible:                   # the poses exist, the extra term rules them out
            v = float(keep_clear[0](alone.tcp[None, :])[0])
            return GraspChoice(False, alone.tcp, v, f"no grasp pose for an object at {object_distance_m:g} m is "
                               f"valid for both load cases and {keep_clear[1](None)}; at the best pose for the "
                               f"load cases, TCP = ({alone.tcp[0]:.3f}, {alone.tcp[1]:.3f}) m, {keep_clear[1](v)}", 0)
    pts = _grid_in_disc(centre, radius, rmax, x0, x1, z0, z1, REPORT_GRID_M)
    if pts.shape[0] == 0:
        return GraspChoice(False, centre, -float("inf"),
                           f"the object at {object_distance_m:g} m is out of the arm reach for any TCP pose", 0)
    return _closest_infeasible(pts, approach, lift, object_distance_m, REPORT_GRID_M)


def grasp_exists(reach: ReachModel, object_distance_m: float, approach: Workspace, lift: Workspace,
                 *, grid_m: float = 0.05) -> bool:
    """Whether some grasp pose is valid for both load cases (the certified search of ``choose_grasp``,
    stopped at the first valid pose): False is a proof up to ``CERTIFY_TOL_M``."""
    return grasp_search(reach, object_distance_m, approach, lift, grid_m=grid_m)[0] >= 0.0


def grasp_search(reach: ReachModel, object_distance_m: float, approach: Workspace, lift: Workspace,
                 *, grid_m: float = 0.05, stop_at_feasible: bool = True) -> tuple[float, np.ndarray | None]:
    """(best score [m], its pose (2,)) of the certified search; score < 0: no valid pose; -inf and
    None: the reach disc misses the TCP's reachable disc altogether."""
    centre, radius = reach.disc(object_distance_m)
    rmax = approach.torso.l2_m + approach.torso.l3_m
    x0, x1 = max(centre[0] - radius, -rmax), min(centre[0] + radius, rmax)
    z0, z1 = max(centre[1] - radius, -rmax), min(centre[1] + radius, rmax)
    if x0 > x1 or z0 > z1 or np.hypot(*centre) > radius + rmax:
        return -np.inf, None
    best_v, best_p, _ = _branch_and_bound(lambda p: _score(approach, lift, centre, radius, p), (x0, x1, z0, z1),
                                          grid_m, stop_at_feasible=stop_at_feasible)
    return best_v, best_p


def _branch_and_bound(score, box, cell_m: float, *, stop_at_feasible: bool):
    """Maximise a 1-Lipschitz ``score`` ((N, 2) -> (N,)) over ``box`` = (x0, x1, z0, z1) [m].

    Returns (best value, best point (2,), number of feasible cell centres seen). Cells whose bound
    v + sqrt(2) h cannot beat the best found (or 0 while nothing feasible is known) are pruned;
    the rest are split into four until h <= CERTIFY_TOL_M. With ``stop_at_feasible``, returns at
    the first point scoring >= 0.
    """
    x0, x1, z0, z1 = box
    h = cell_m / 2.0
    xs = np.arange(x0 + h, x1 + h, cell_m)
    zs = np.arange(z0 + h, z1 + h, cell_m)
    gx, gz = np.meshgrid(xs, zs)
    cells = np.column_stack([gx.ravel(), gz.ravel()])
    best_v, best_p, n_feasible = -np.inf, None, 0
    while cells.shape[0]:
        v = score(cells)
        k = int(np.argmax(v))
        if v[k] > best_v:
            best_v, best_p = float(v[k]), cells[k].copy()
        n_feasible += int((v >= 0.0).sum())
        if stop_at_feasible and best_v >= 0.0:
            break
        bar = best_v + OPTIMALITY_GAP_M if best_v >= 0.0 else 0.0
        alive = v + math.sqrt(2.0) * h > bar
        if h <= CERTIFY_TOL_M or not alive.any():
            break
        h /= 2.0
        c = cells[alive]
        cells = np.concatenate([c + (sx * h, sz * h) for sx in (-1, 1) for sz in (-1, 1)])
    return best_v, best_p, n_feasible


def _grid_in_disc(centre, radius, rmax, x0, x1, z0, z1, step) -> np.ndarray:
    """Grid points of spacing ``step`` inside the reach disc and the TCP's reach (for the failure report)."""
    xs = np.arange(x0, x1 + step / 2, step)
    zs = np.arange(z0, z1 + step / 2, step)
    gx, gz = np.meshgrid(xs, zs)
    pts = np.column_stack([gx.ravel(), gz.ravel()])
    keep = (np.hypot(pts[:, 0] - centre[0], pts[:, 1] - centre[1]) <= radius) & (np.hypot(*pts.T) <= rmax)
    return pts[keep]


def _torque_scores(ws: Workspace, pts: np.ndarray):
    """(kinematically valid (n,) bool, torque score (n,) [m]: the smallest tau-constraint column)."""
    table = ws.constraint_table(pts)
    kin = np.array([not n.startswith("tau") for n in ws.names])
    return (table[:, kin] >= 0.0).all(axis=1), table[:, ~kin].min(axis=1)


def _closest_infeasible(pts, approach: Workspace, lift: Workspace, d: float, grid_m: float) -> GraspChoice:
    """No pose is valid for both loads: report the binding constraint at the pose that comes closest.

    Among the reachable poses that are kinematically valid (Table I/II with the margins: the same
    for both load cases), the best is the one with the most torque slack in the worse of the two
    load cases, and the message says which torque it needs against which limit (e.g. "tau2 =
    -302.6 N m below -220.0 N m (limit -230 N m) at F = 862 N ..."). If no reachable pose is
    kinematically valid, the pose with the largest clearance is reported with its kinematic constraint.
    The search runs on a 4x coarser grid first, then on every pose within 3 coarse cells of its best.
    """
    def best_of(cand):
        kin_ok, ta = _torque_scores(approach, cand)
        _, tl = _torque_scores(lift, cand)
        score = np.where(kin_ok, np.minimum(ta, tl), -np.inf)
        k = int(np.argmax(score))
        return k, score[k], ta[k], tl[k]

    idx = np.rint((pts - pts.min(axis=0)) / grid_m).astype(int)
    sub = pts[(idx % 4 == 0).all(axis=1)]
    k, score, _, _ = best_of(sub)
    if np.isfinite(score):
        near = pts[np.hypot(pts[:, 0] - sub[k, 0], pts[:, 1] - sub[k, 1]) <= 12 * grid_m]
        k, score, ta, tl = best_of(near)
        p = near[k]
        ws, case = (approach, "approach (no payload)") if ta <= tl else (lift, "lift (with payload)")
        worst = float(score)
    else:
        ca = approach.clearance(pts)
        k = int(np.argmax(ca))
        p, ws, case, worst = pts[k], approach, "approach (no payload)", float(ca[k])
    verdict = ws.explain(p)
    reason = (f"no grasp pose for an object at {d:g} m is valid for both load cases; at the best pose "
              f"TCP = ({p[0]:.3f}, {p[1]:.3f}) m the {case} case fails: {verdict.message}")
    return GraspChoice(False, p, worst, reason, 0)
