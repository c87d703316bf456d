"""Exact distance from points to clipped circular arcs, without trigonometry at run time.

The nearest point of an arc ``c + R u(t)``, t in [start, end], is on the circle when the point's
direction from c is inside the span (then the distance is | |p - c| - R |), else the nearer end
point. The span test is two half-planes (span <= pi) or ``geometry.in_sector`` (span > pi).
Same value as ``geometry.Arc.distance`` up to rounding; used for the constraint table, the
clearance margin's cell-table bound and the tau3 columns. ``ArcSet`` evaluates several arcs at
once (one broadcast pass for small batches, arc by arc for big ones: the same operations).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from torso_planner.workspace.geometry import Arc


def half_planes(start: float, end: float) -> tuple[tuple[float, float], tuple[float, float]]:
    """Sector [start, end] (span <= pi) as two half-planes (cx, cz): cx*vx + cz*vz >= 0 for both.

    Its two planes coincide at span pi (within 1e-15): then the first is given twice.
    """
    a = (math.cos(start), -math.sin(start))
    b = (-math.cos(end), math.sin(end))
    if abs(a[0] - b[0]) < 1e-15 and abs(a[1] - b[1]) < 1e-15:
        b = a
    return a, b


SMALL_N = 512
"""``ArcSet.distances`` broadcasts over all its arcs up to this many points (numpy's per-call cost
dominates there); beyond, it goes arc by arc (temporaries of one (n,) row)."""


def clipped_arc_distance(x, z, cx, cz, radius, e0x, e0z, e1x, e1z, n0x, n0z, n1x, n1z, union: bool):
    """Distance [m] of points (x, z) to clipped arcs: arrays broadcast, e.g. (1, n) points and (K, 1) arc constants.

    Span test: both half-planes n0 . v >= 0, n1 . v >= 0 (either, ``union``: span > pi) about the
    centre; else the nearer end point.
    """
    vx = x - cx
    vz = z - cz
    a = (n0x * vx + n0z * vz) >= 0.0
    b = (n1x * vx + n1z * vz) >= 0.0
    span = (a | b) if union else (a & b)
    w0x = x - e0x
    w0x *= w0x
    w0z = z - e0z
    w0z *= w0z
    w0x += w0z
    w1x = x - e1x
    w1x *= w1x
    w1z = z - e1z
    w1z *= w1z
    w1x += w1z
    np.minimum(w0x, w1x, out=w0x)
    np.sqrt(w0x, out=w0x)                           # distance to the nearer end point
    vx *= vx
    vz *= vz
    vx += vz
    np.sqrt(vx, out=vx)
    vx -= radius
    np.abs(vx, out=vx)                              # distance to the circle
    np.copyto(w0x, vx, where=span)
    return w0x


def _span_planes(arc: Arc):
    """(n0, n1, union) of an arc's span: ``half_planes`` up to pi, ``geometry.in_sector``'s two
    half-planes (either suffices) above, none (every direction) for a full circle."""
    s, e = arc.theta_start_rad, arc.theta_end_rad
    if arc.span_rad <= math.pi:
        n0, n1 = half_planes(s, e)
        return n0, n1, False
    if arc.span_rad < 2.0 * math.pi:
        return (math.cos(s), -math.sin(s)), (-math.cos(e), math.sin(e)), True
    return (0.0, 0.0), (0.0, 0.0), False


@dataclass(frozen=True)
class ArcSet:
    """Distances to each of ``arcs``: ``distances(x, z)`` -> (K, n) [m] for (n,) points."""

    arcs: tuple[Arc, ...]
    consts: np.ndarray = field(init=False, repr=False, compare=False)
    """(K, 13): cx, cz, R, end points (4), half-planes (4), union (0/1), full (unused)."""

    def __post_init__(self):
        rows = []
        for arc in self.arcs:
            (e0x, e0z), (e1x, e1z) = arc.endpoints()
            (n0x, n0z), (n1x, n1z), union = _span_planes(arc)
            rows.append((arc.center[0], arc.center[1], arc.radius_m, e0x, e0z, e1x, e1z, n0x, n0z, n1x, n1z,
                         float(union), 0.0))
        object.__setattr__(self, "consts", np.array(rows, dtype=float).reshape(-1, 13))

    def distances(self, x: np.ndarray, z: np.ndarray) -> np.ndarray:
        k, n = len(self.arcs), x.shape[0]
        out = np.empty((k, n))
        if not k:
            return out
        c = self.consts
        unions = c[:, 11] > 0.0
        if n <= SMALL_N:
            for flag in (False, True):               # one broadcast pass per kind of span
                rows = np.flatnonzero(unions == flag)
                if rows.size:
                    cc = c[rows][:, :, None]         # (k', 13, 1)
                    out[rows] = clipped_arc_distance(x[None, :], z[None, :], *(cc[:, i] for i in range(11)), flag)
            return out
        for i, row in enumerate(c.tolist()):
            out[i] = clipped_arc_distance(x, z, *row[:11], row[11] > 0.0)
        return out

    def nearest(self, x: np.ndarray, z: np.ndarray) -> np.ndarray:
        """Distance to the nearest arc, (n,) [m] (+inf without arcs)."""
        if not self.arcs:
            return np.full(x.shape, np.inf)
        d = self.distances(x, z)
        best = d[0].copy()
        for k in range(1, d.shape[0]):
            np.minimum(best, d[k], out=best)
        return best
