"""Exact distance from points to one clipped circular arc, without trigonometry at run time.

The nearest point of an arc ``c + R u(t)``, t in [start, end], is on the circle when the point's
direction from c is inside the span (then the distance is | |p - c| - R |), else the nearer end
point. The span test is two half-planes (span <= pi) or ``geometry.in_sector`` (span > pi).
Same value as ``geometry.Arc.distance`` up to rounding; used for the constraint table, the
clearance margin's cell-table bound and the tau3 columns.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..geometry import Arc, in_sector


def half_planes(start: float, end: float) -> tuple[tuple[float, float], tuple[float, float]]:
    """Sector [start, end] (span <= pi) as two half-planes (cx, cz): cx*vx + cz*vz >= 0 for both.

    Its two planes coincide at span pi (within 1e-15): then the first is given twice.
    """
    a = (math.cos(start), -math.sin(start))
    b = (-math.cos(end), math.sin(end))
    if abs(a[0] - b[0]) < 1e-15 and abs(a[1] - b[1]) < 1e-15:
        b = a
    return a, b


@dataclass(frozen=True)
class ArcDistance:
    """Distance to ``arc`` [m]: call with x, z, each (n,) -> (n,)."""

    arc: Arc
    ends: np.ndarray = field(init=False, repr=False, compare=False)
    """(2, 2) start and end point [m]."""
    planes: tuple | None = field(init=False, repr=False, compare=False)
    """The span as two half-planes about the centre (``half_planes``), or None when the span exceeds pi."""

    def __post_init__(self):
        a = self.arc
        object.__setattr__(self, "ends", a.endpoints())
        object.__setattr__(self, "planes", half_planes(a.theta_start_rad, a.theta_end_rad)
                           if a.span_rad <= math.pi else None)

    def in_span(self, vx: np.ndarray, vz: np.ndarray) -> np.ndarray:
        """(n,) bool: the vector (vx, vz) from the centre points into the arc's span."""
        planes = self.planes
        if planes is None:
            return in_sector(vx, vz, self.arc.theta_start_rad, self.arc.theta_end_rad)
        (ax, az), (bx, bz) = planes
        return ((ax * vx + az * vz) >= 0.0) & ((bx * vx + bz * vz) >= 0.0)

    def __call__(self, x: np.ndarray, z: np.ndarray) -> np.ndarray:
        cx, cz = self.arc.center
        ends = self.ends
        vx = x - cx
        vz = z - cz
        span = self.in_span(vx, vz)
        w0x, w0z, w1x, w1z = x - ends[0, 0], z - ends[0, 1], x - ends[1, 0], z - ends[1, 1]
        w0x *= w0x
        w0z *= w0z
        w0x += w0z
        w1x *= w1x
        w1z *= w1z
        w1x += w1z
        np.minimum(w0x, w1x, out=w0x)
        np.sqrt(w0x, out=w0x)                       # distance to the nearer end point
        vx *= vx
        vz *= vz
        vx += vz
        np.sqrt(vx, out=vx)
        vx -= self.arc.radius_m
        np.abs(vx, out=vx)                          # distance to the circle
        np.copyto(w0x, vx, where=span)
        return w0x
