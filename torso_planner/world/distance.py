"""Exact analytic distances between the robot's solids and the obstacles, batch numpy (docs/scenes.md §2).

This is the reference implementation (``torso_planner.world.kernel`` compiles the same formulas per state, coal
is the independent check). Every function takes N robot solids and one obstacle and returns (N,)
distances [m]; a distance of 0 means touching or interpenetrating (no penetration depth is
computed). Capsule clearances are the axis distance minus the radius, so they go negative when a
capsule's axis comes closer than its radius.

- segment to a box turned about z (exact): in the box frame, the squared distance of the point
  u(t) = a + t d to the box is sum_i (u_i - clip(u_i, -h_i, h_i))^2, a convex piecewise quadratic in
  t; its derivative is piecewise linear with kinks where some u_i = +-h_i. Its zero is found
  exactly: evaluate the derivative at the (at most 8) kinks and ends, and interpolate linearly in
  the bracket where it changes sign.
- box to box, box to cylinder (exact): both are vertical prisms, dist^2 = dist_xy^2 + dist_z^2
  with dist_xy between two rectangles (0 if a separating-axis test finds no separating axis, else
  the smallest corner-to-rectangle distance, which is exact for disjoint convex polygons) or
  rectangle and disc.
- segment to a vertical cylinder (certified lower bound): the distance is convex along the
  segment; a golden-section search brackets the minimiser and the bound
  (f(a) + f(b) - L (b - a)) / 2 with L = |d| (the Lipschitz constant) is returned; after
  ``GOLDEN_ITERATIONS`` the bracket is below 1e-12 of the segment, so the bound is within
  about 1e-12 m of the distance.
"""
from __future__ import annotations

import numpy as np

from torso_planner.world.obstacles import Obstacles
from torso_planner.world.robot_model import RobotParts

GOLDEN_ITERATIONS = 60
_INVPHI = (np.sqrt(5.0) - 1.0) / 2.0


def _to_box_frame(p: np.ndarray, box: np.ndarray) -> np.ndarray:
    """(N, 3) base-frame points into the frame of a packed box row (8,)."""
    d = p - box[:3]
    c, s = box[6], box[7]
    return np.stack([c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1], d[:, 2]], axis=1)


def segment_aabb_distance(a: np.ndarray, b: np.ndarray, half: np.ndarray) -> np.ndarray:
    """Exact distance of segments a-b (N, 3) to the box [-half, half] (3,) [m] -> (N,)."""
    d = b - a
    with np.errstate(divide="ignore", invalid="ignore"):
        t_lo = np.where(d != 0.0, (-half - a) / d, 0.0)
        t_hi = np.where(d != 0.0, (half - a) / d, 0.0)
    n = a.shape[0]
    t = np.sort(np.clip(np.concatenate([np.zeros((n, 1)), np.ones((n, 1)), t_lo, t_hi], axis=1), 0.0, 1.0), axis=1)
    u = a[:, None, :] + t[:, :, None] * d[:, None, :]
    g = ((u - np.clip(u, -half, half)) * d[:, None, :]).sum(axis=2)      # half the derivative of dist^2
    nonneg = g >= 0.0
    k = np.argmax(nonneg, axis=1)
    rows = np.arange(n)
    km = np.maximum(k - 1, 0)
    t0, t1, g0, g1 = t[rows, km], t[rows, k], g[rows, km], g[rows, k]
    with np.errstate(divide="ignore", invalid="ignore"):
        t_star = np.where(g1 > g0, t0 - g0 * (t1 - t0) / (g1 - g0), t1)
    t_star = np.where(k == 0, t[:, 0], t_star)
    t_star = np.where(nonneg.any(axis=1), t_star, 1.0)
    p = a + np.clip(t_star, 0.0, 1.0)[:, None] * d
    return np.linalg.norm(p - np.clip(p, -half, half), axis=1)


def segment_box_distance(a: np.ndarray, b: np.ndarray, box: np.ndarray) -> np.ndarray:
    """Exact distance of segments (N, 3) to a packed box (8,) [m] -> (N,)."""
    return segment_aabb_distance(_to_box_frame(a, box), _to_box_frame(b, box), box[3:6])


def _point_cylinder(p: np.ndarray, cyl: np.ndarray) -> np.ndarray:
    rho = np.hypot(p[..., 0] - cyl[0], p[..., 1] - cyl[1])
    return np.hypot(np.maximum(rho - cyl[3], 0.0), np.maximum(np.abs(p[..., 2] - cyl[2]) - cyl[4], 0.0))


def segment_cylinder_distance(a: np.ndarray, b: np.ndarray, cyl: np.ndarray) -> np.ndarray:
    """Certified lower bound (within ~1e-12 m) of the distance of segments (N, 3) to a packed cylinder (5,)."""
    d = b - a
    f = lambda t: _point_cylinder(a + t[:, None] * d, cyl)       # noqa: E731
    n = a.shape[0]
    lo, hi = np.zeros(n), np.ones(n)
    x1, x2 = hi - _INVPHI * (hi - lo), lo + _INVPHI * (hi - lo)
    f1, f2 = f(x1), f(x2)
    for _ in range(GOLDEN_ITERATIONS):
        left = f1 < f2                          # a minimiser lies in [lo, x2]; else in [x1, hi]
        hi = np.where(left, x2, hi)
        lo = np.where(left, lo, x1)
        nx1 = np.where(left, hi - _INVPHI * (hi - lo), x2)
        nx2 = np.where(left, x1, lo + _INVPHI * (hi - lo))
        nf = f(np.where(left, nx1, nx2))
        f1, f2 = np.where(left, nf, f2), np.where(left, f1, nf)
        x1, x2 = nx1, nx2
    fa, fb = f(lo), f(hi)
    bound = 0.5 * (fa + fb - np.linalg.norm(d, axis=1) * (hi - lo))
    return np.maximum(np.minimum(bound, np.minimum(fa, fb)), 0.0)


def _rect_corners(centre: np.ndarray, half: np.ndarray, c: np.ndarray, s: np.ndarray) -> np.ndarray:
    """(N, 4, 2) corners of rectangles with centres (N, 2), half sizes (2,), yaw cos/sin (N,)."""
    local = np.array([[1.0, 1.0], [-1.0, 1.0], [-1.0, -1.0], [1.0, -1.0]]) * half
    x = c[:, None] * local[None, :, 0] - s[:, None] * local[None, :, 1]
    y = s[:, None] * local[None, :, 0] + c[:, None] * local[None, :, 1]
    return np.stack([x, y], axis=2) + centre[:, None, :]


def _point_rect(p: np.ndarray, centre: np.ndarray, half: np.ndarray, c: np.ndarray, s: np.ndarray) -> np.ndarray:
    """Distance of points (N, K, 2) to rectangles (N) [m] -> (N, K)."""
    d = p - centre[:, None, :]
    lx = c[:, None] * d[..., 0] + s[:, None] * d[..., 1]
    ly = -s[:, None] * d[..., 0] + c[:, None] * d[..., 1]
    return np.hypot(np.maximum(np.abs(lx) - half[0], 0.0), np.maximum(np.abs(ly) - half[1], 0.0))


def rect_rect_distance(ca, ha, cos_a, sin_a, cb, hb, cos_b, sin_b) -> np.ndarray:
    """Exact distance between rectangles A (N) and B (N) in the plane [m] -> (N,).

    ``ca``, ``cb``: (N, 2) centres; ``ha``, ``hb``: (2,) half sizes; cos/sin of the yaws: (N,).
    """
    pa, pb = _rect_corners(ca, ha, cos_a, sin_a), _rect_corners(cb, hb, cos_b, sin_b)
    axes = np.stack([np.stack([cos_a, sin_a], 1), np.stack([-sin_a, cos_a], 1),
                     np.stack([cos_b, sin_b], 1), np.stack([-sin_b, cos_b], 1)], axis=1)     # (N, 4, 2)
    proj_a = np.einsum("nkd,nad->nak", pa, axes)         # (N, 4 axes, 4 corners)
    proj_b = np.einsum("nkd,nad->nak", pb, axes)
    gap = np.maximum(proj_b.min(2) - proj_a.max(2), proj_a.min(2) - proj_b.max(2)).max(axis=1)
    dist = np.minimum(_point_rect(pa, cb, hb, cos_b, sin_b).min(1), _point_rect(pb, ca, ha, cos_a, sin_a).min(1))
    return np.where(gap > 0.0, dist, 0.0)


def prism_box_distance(centre, half, yaw, box) -> np.ndarray:
    """Exact distance of yawed boxes (robot: centres (N, 3), half (3,), yaw (N,)) to a packed box (8,)."""
    n = centre.shape[0]
    dxy = rect_rect_distance(centre[:, :2], half[:2], np.cos(yaw), np.sin(yaw), np.tile(box[:2], (n, 1)),
                             box[3:5], np.full(n, box[6]), np.full(n, box[7]))
    dz = np.maximum(np.abs(centre[:, 2] - box[2]) - (half[2] + box[5]), 0.0)
    return np.hypot(dxy, dz)


def prism_cylinder_distance(centre, half, yaw, cyl) -> np.ndarray:
    """Exact distance of yawed boxes (N) to a packed vertical cylinder (5,) [m] -> (N,)."""
    c, s = np.cos(yaw), np.sin(yaw)
    dxy = np.maximum(_point_rect(np.broadcast_to(cyl[:2], (centre.shape[0], 1, 2)), centre[:, :2], half[:2], c, s)[:, 0]
                     - cyl[3], 0.0)
    dz = np.maximum(np.abs(centre[:, 2] - cyl[2]) - (half[2] + cyl[4]), 0.0)
    return np.hypot(dxy, dz)


def distance_table(parts: RobotParts, obstacles: Obstacles) -> np.ndarray:
    """Clearance of every robot part to every obstacle: (N, 4, M + K + 1) [m].

    Parts: l2 capsule, l3 capsule, chest box, payload box (+inf when nothing is held); obstacles in
    ``obstacles.names`` order (boxes, cylinders, floor). Capsule entries are axis distance minus the
    radius; box entries are distances (0 when touching or overlapping).
    """
    n = parts.n
    out = np.full((n, 4, obstacles.count), np.inf)
    segs = ((parts.hip, parts.elbow, parts.link_radii_m[0]), (parts.elbow, parts.tcp, parts.link_radii_m[1]))
    boxes = [(parts.chest_centre, parts.chest_half_m)]
    if parts.payload_centre is not None:
        boxes.append((parts.payload_centre, parts.payload_half_m))
    m = obstacles.boxes.shape[0]
    for j, box in enumerate(obstacles.boxes):
        for i, (a, b, r) in enumerate(segs):
            out[:, i, j] = segment_box_distance(a, b, box) - r
        for i, (c, h) in enumerate(boxes):
            out[:, 2 + i, j] = prism_box_distance(c, h, parts.yaw_rad, box)
    for k, cyl in enumerate(obstacles.cylinders):
        for i, (a, b, r) in enumerate(segs):
            out[:, i, m + k] = segment_cylinder_distance(a, b, cyl) - r
        for i, (c, h) in enumerate(boxes):
            out[:, 2 + i, m + k] = prism_cylinder_distance(c, h, parts.yaw_rad, cyl)
    for i, (a, b, r) in enumerate(segs):
        out[:, i, -1] = np.minimum(a[:, 2], b[:, 2]) - r
    for i, (c, h) in enumerate(boxes):
        out[:, 2 + i, -1] = np.maximum(c[:, 2] - h[2], 0.0)
    return out


def self_table(parts: RobotParts) -> np.ndarray:
    """Exact distances of the held payload box to the robot's own solids: (N, 3) [m], columns
    ``RobotParts.SELF_PAIRS`` (l2 capsule, l3 capsule, chest block); +inf when nothing is held.

    Payload and chest are boxes turned by the same q1 and the links lie in the sagittal plane, so in
    the chest frame (forward, lateral, up) everything is axis-aligned: the capsules are segments
    (lateral 0) to the payload box (``segment_aabb_distance``) less their radii, the chest is a box to
    a box, |max(|c_chest - c_payload| - (h_chest + h_payload), 0)|. The distances do not depend on q1.
    Capsule entries go negative when an axis comes closer to the box than the radius; the chest entry
    is 0 when touching or overlapping.
    """
    n = parts.n
    if parts.payload_centre is None:
        return np.full((n, 3), np.inf)
    c, s = np.cos(parts.yaw_rad), np.sin(parts.yaw_rad)

    def local(p):                 # base frame -> chest frame, relative to the payload centre
        d = p - parts.payload_centre
        return np.stack([c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1], d[:, 2]], axis=1)

    h = parts.payload_half_m
    hip, elbow, tcp = local(parts.hip), local(parts.elbow), local(parts.tcp)
    gap = np.abs(local(parts.chest_centre)) - (h + parts.chest_half_m)
    return np.column_stack([segment_aabb_distance(hip, elbow, h) - parts.link_radii_m[0],
                            segment_aabb_distance(elbow, tcp, h) - parts.link_radii_m[1],
                            np.linalg.norm(np.maximum(gap, 0.0), axis=1)])
