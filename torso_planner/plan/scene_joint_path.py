"""A (q1, x, z) TCP path to the joint path the retimer follows, with its collision clearance certified.

``scene_joint_path`` resamples every edge of a (K, 3) path (q1 [rad], x, z [m]) so that neighbours
are at most ``spacing_m`` apart in the metric max(|dp|, R |dq1|) (R = l2 + l3: a rotation moves the
TCP by at most R |dq1|), with q1 linear along each edge (as the planner's edges are), maps the
points through the unique IK (q3 >= 0) and returns a ``torso_planner.plan.joint_path.JointPath`` (s = the
normalised cumulative metric). Unlike ``tcp_to_joint_path`` (q1 interpolated from start to end over
the whole path), q1 follows the path vertex by vertex.

``certify_phase_spline`` proves that the cubic spline the retimer builds through those waypoints
(not-a-knot, ``toppra.SplineInterpolator``) keeps a clearance (``torso_planner.world.spline_check``): between its
knots the spline leaves the certified straight edges, by little but not by nothing.
"""
from __future__ import annotations

import math

import numpy as np

from torso_planner.model.torso import Torso
from torso_planner.errors import InvalidInputError
from torso_planner.validate import as_points, finite_scalar
from torso_planner.world.clearance import SceneClearance
from torso_planner.world.edge_check import EdgeVerdict
from torso_planner.world.spline_check import certify_joint_spline

from torso_planner.plan.joint_path import JointPath

SPACING_M = 0.01
"""Waypoint spacing of the joint path [m] (the lift task's)."""


def scene_joint_path(torso: Torso, path, *, spacing_m: float = SPACING_M) -> JointPath:
    """(K >= 2, 3) (q1, x, z) path -> JointPath; InvalidInputError if a point is out of reach or the path
    does not move."""
    pts, _ = as_points(path, "path", width=3)
    spacing_m = finite_scalar(spacing_m, "spacing_m", positive=True)
    if pts.shape[0] < 2:
        raise InvalidInputError("path", f"needs at least 2 states, got {pts.shape[0]}")
    reach = torso.l2_m + torso.l3_m
    d = np.diff(pts, axis=0)
    metric = np.maximum(np.hypot(d[:, 1], d[:, 2]), reach * np.abs(d[:, 0]))
    keep = metric > 1e-12
    if not keep.any():
        raise InvalidInputError("path", "does not move (all states equal)")
    out, cum = [pts[:1]], [np.zeros(1)]
    total = 0.0
    for a, dd, m in zip(pts[:-1][keep], d[keep], metric[keep]):
        k = max(1, int(math.ceil(m / spacing_m)))
        f = np.arange(1, k + 1) / k
        out.append(a + f[:, None] * dd)
        cum.append(total + f * m)
        total += m
    samples = np.vstack(out)
    s = np.concatenate(cum) / total
    return JointPath.through(torso, s, samples[:, 0], samples[:, 1:], total, "path")


def corner_turns_rad(torso: Torso, path) -> np.ndarray:
    """(K - 2,) turning angle [rad] at each interior vertex of a (K, 3) (q1, x, z) path, in the metric
    (R q1, x, z), R = l2 + l3 (0: straight on, pi: back along the edge; 0 where an edge has no length)."""
    pts, _ = as_points(path, "path", width=3)
    if pts.shape[0] < 3:
        return np.zeros(0)
    d = np.diff(pts * np.array([torso.l2_m + torso.l3_m, 1.0, 1.0]), axis=0)
    n = np.linalg.norm(d, axis=1)
    a, b, na, nb = d[:-1], d[1:], n[:-1], n[1:]
    ok = (na > 1e-12) & (nb > 1e-12)
    cos = np.einsum("ij,ij->i", a, b) / np.where(ok, na * nb, 1.0)
    return np.where(ok, np.arccos(np.clip(cos, -1.0, 1.0)), 0.0)


BLEND_RADIUS_M = 0.05
"""Largest corner blend of ``blend_corners`` [m] (in the metric (R q1, x, z))."""
BLEND_FRACTION = 0.4
"""A blend uses at most this fraction of each edge next to its corner (neighbouring blends never meet)."""


def blend_corners(torso: Torso, path, *, radius_m: float = BLEND_RADIUS_M, spacing_m: float = SPACING_M) -> np.ndarray:
    """A (K, 3) (q1, x, z) path with each interior vertex replaced by a quadratic Bezier arc.

    The arc runs from r before the vertex to r after it along the two edges (r = min(``radius_m``,
    ``BLEND_FRACTION`` x each edge's length), lengths in the metric (R q1, x, z), R = l2 + l3) with the
    vertex as its control point, sampled every ``spacing_m``. A path through a sharp corner makes
    the time-optimal law stop there, and its torque-rate limited average slow (a window of seconds);
    the arc is tangent to both edges. It lies in the triangle (arc ends, vertex), not on the
    certified edges: whoever uses it certifies it again (``plan_scene_task`` does, at the full
    margin, and keeps the sharp path otherwise)."""
    pts, _ = as_points(path, "path", width=3)
    if pts.shape[0] < 3:
        return pts.copy()
    radius_m = finite_scalar(radius_m, "radius_m", positive=True)
    scale = np.array([torso.l2_m + torso.l3_m, 1.0, 1.0])
    y = pts * scale
    seg = np.linalg.norm(np.diff(y, axis=0), axis=1)
    out = [pts[:1]]
    for k in range(1, pts.shape[0] - 1):
        r = min(radius_m, BLEND_FRACTION * seg[k - 1], BLEND_FRACTION * seg[k])
        if r <= 1e-9:
            out.append(pts[k:k + 1])
            continue
        a = y[k] + (y[k - 1] - y[k]) * (r / seg[k - 1])
        b = y[k] + (y[k + 1] - y[k]) * (r / seg[k])
        n = max(2, int(math.ceil(2.0 * r / spacing_m)))
        t = np.linspace(0.0, 1.0, n + 1)[:, None]
        arc = (1 - t) ** 2 * a + 2 * t * (1 - t) * y[k] + t ** 2 * b
        out.append(arc / scale)
    out.append(pts[-1:])
    return np.vstack(out)


def certify_phase_spline(clearance: SceneClearance, jp: JointPath, required_m: float) -> EdgeVerdict:
    """``torso_planner.world.spline_check.certify_joint_spline`` on a JointPath's waypoints."""
    if not isinstance(jp, JointPath):
        raise InvalidInputError("jp", f"expected a JointPath, got {type(jp).__name__}")
    return certify_joint_spline(clearance, jp.s, jp.q, required_m)
