"""The clearance margin: the TCP keeps at least d from every Table II arc (``Margins.clearance_margin_m``).

A point is within d of a clipped arc (centre c, radius R, span S) iff it is in the band
(R - d)^2 < |p - c|^2 < (R + d)^2 of the circle and its direction from c is in S, or it is within
d of one of the two end points (which also puts it in the band). No square root or
trigonometric function is needed. The truth of this test changes only on the circles of radius
R +- d about c and of radius d about each end (the span rays inside the band are covered by the
end discs): the segment checker's curves.

``arc_too_close`` is the test of one arc: plain arithmetic, run as is on floats
(``too_close_xz``), on numpy arrays (``ArcClearance.too_close``, on the points in the arc's band)
and compiled (``torso_planner.workspace.compiled``).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from torso_planner.workspace.geometry import Arc
from torso_planner.workspace.constraints.arc_distance import ArcSet, half_planes

ROW_FIELDS = ("cx", "cz", "lo2", "hi2", "n0x", "n0z", "n1x", "n1z", "union", "e0x", "e0z", "e1x", "e1z")
"""One row per arc of ``ArcClearance.rows``: centre, band (lo2 = -1: none), span half-planes
(union = 1: the span exceeds pi, so either half-plane suffices), end points."""


def arc_too_close(x, z, cx, cz, lo2, hi2, n0x, n0z, n1x, n1z, union, e0x, e0z, e1x, e1z, d2):
    """Within d = sqrt(d2) of one arc (a ``ROW_FIELDS`` row): in the band and in the span or an end disc.

    Branch-free arithmetic and comparisons: plain floats, numpy arrays or compiled (same operations).
    """
    vx = x - cx
    vz = z - cz
    q = vx * vx + vz * vz
    a = (n0x * vx + n0z * vz) >= 0.0
    b = (n1x * vx + n1z * vz) >= 0.0
    span = (a | b) if union > 0.0 else (a & b)
    w0x = x - e0x
    w0z = z - e0z
    w1x = x - e1x
    w1z = z - e1z
    ends = ((w0x * w0x + w0z * w0z) < d2) | ((w1x * w1x + w1z * w1z) < d2)
    return (q < hi2) & (q > lo2) & (span | ends)


def too_close_xz(x: float, z: float, rows, d2: float) -> bool:
    """Within d = sqrt(d2) of some arc; ``rows``: a sequence of ``ROW_FIELDS`` rows (plain floats, or compiled)."""
    for r in rows:
        vx = x - r[0]
        vz = z - r[1]
        q = vx * vx + vz * vz                        # the band test of arc_too_close, first: most arcs stop here
        if (q < r[3] and q > r[2]
                and arc_too_close(x, z, r[0], r[1], r[2], r[3], r[4], r[5], r[6], r[7], r[8], r[9], r[10], r[11],
                                  r[12], d2)):
            return True
    return False


@dataclass(frozen=True)
class ArcClearance:
    """Distance >= ``margin_m`` from each of ``arcs`` (the Table II arcs).

    Attributes:
        arcs: the clipped arcs.
        margin_m: d > 0 [m].
        rows: (A, 13) float array, ``ROW_FIELDS`` per arc (also the compiled kernel's input).
    """

    arcs: tuple[Arc, ...]
    margin_m: float
    rows: np.ndarray = field(init=False, repr=False, compare=False)
    distances: ArcSet = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        d = self.margin_m
        rows = []
        for arc in self.arcs:
            cx, cz = arc.center
            R = arc.radius_m
            (e0x, e0z), (e1x, e1z) = arc.endpoints()
            if arc.span_rad <= math.pi:
                (n0x, n0z), (n1x, n1z) = half_planes(arc.theta_start_rad, arc.theta_end_rad)
                union = 0.0
            elif arc.span_rad < 2.0 * math.pi:       # geometry.in_sector's union of the same half-planes
                s, e = arc.theta_start_rad, arc.theta_end_rad
                (n0x, n0z), (n1x, n1z) = (math.cos(s), -math.sin(s)), (-math.cos(e), math.sin(e))
                union = 1.0
            else:                                     # a full circle: every direction is in the span
                n0x = n0z = n1x = n1z = 0.0
                union = 0.0
            rows.append((cx, cz, (R - d) ** 2 if R > d else -1.0, (R + d) ** 2, n0x, n0z, n1x, n1z, union,
                         float(e0x), float(e0z), float(e1x), float(e1z)))
        object.__setattr__(self, "rows", np.array(rows, dtype=float).reshape(-1, len(ROW_FIELDS)))
        object.__setattr__(self, "distances", ArcSet(self.arcs))

    @property
    def rows_py(self) -> tuple[tuple[float, ...], ...]:
        """``rows`` as tuples of plain floats (the pure-Python path)."""
        return tuple(tuple(r) for r in self.rows.tolist())

    def too_close(self, x: np.ndarray, z: np.ndarray) -> np.ndarray:
        """(n,) bool: within the margin of some arc (``arc_too_close`` on the points in each arc's band)."""
        close = np.zeros(x.shape, dtype=bool)
        d2 = self.margin_m * self.margin_m
        for row in self.rows.tolist():
            cx, cz, lo2, hi2 = row[:4]
            vx = x - cx
            vz = z - cz
            q = vx * vx
            q += vz * vz
            band = q < hi2
            band &= q > lo2
            b = np.flatnonzero(band)
            if b.size:
                close[b[arc_too_close(x[b], z[b], *row, d2)]] = True
        return close

    def distance(self, x: np.ndarray, z: np.ndarray) -> np.ndarray:
        """Exact distance to the nearest arc, (n,) [m] (+inf without arcs)."""
        return self.distances.nearest(x, z)

    def zero_circles(self) -> tuple[tuple[float, float, float], ...]:
        """Circles (cx, cz, R) [m]: R +- d about each centre (R - d only if positive), d about each end."""
        d = self.margin_m
        out = []
        for arc in self.arcs:
            cx, cz = arc.center
            out.append((cx, cz, arc.radius_m + d))
            if arc.radius_m - d > 0.0:
                out.append((cx, cz, arc.radius_m - d))
            for ex, ez in arc.endpoints():
                out.append((float(ex), float(ez), d))
        return tuple(out)

    def cell_tests(self, x: np.ndarray, z: np.ndarray) -> list[tuple[np.ndarray, np.ndarray]]:
        """[(distance >= d, |distance - d|)]: the distance to the arcs is 1-Lipschitz."""
        dk = self.distance(x, z)
        return [(dk >= self.margin_m, np.abs(dk - self.margin_m))]
