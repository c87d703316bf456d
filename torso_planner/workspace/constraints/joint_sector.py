"""A joint-angle bound as a sector test on an r^2-scaled link vector (Table I through Table II arcs 1, 3, 4, 6).

q2 is the compass angle of the elbow e and q2 + q3 that of the second link d (``elbow.py``), so
``lo <= angle <= hi`` (span <= pi) is the intersection of two half-planes through the origin:

    n0 . v >= 0 with n0 = (cos lo, -sin lo)      (sin(angle - lo) >= 0)
    n1 . v >= 0 with n1 = (-cos hi, sin hi)      (sin(hi - angle) >= 0)

Where the test changes sign along the TCP plane: n . e = 0 when e = +-l2 w (w normal to n), so the
TCP is on a circle of radius l3 about +-l2 u(bound); n . d = 0 on circles of radius l2 about
+-l3 u(bound). For q2 that gives Table II's arcs 1 and 4 (and their mirror circles, where the
test flips through angle = bound + pi); for q2 + q3 arcs 3 and 6.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from torso_planner.workspace.constraints.arc_distance import half_planes
from torso_planner.workspace.constraints.base import points_of
from torso_planner.workspace.constraints.elbow import Elbow


def sector_holds(vx, vz, n0x: float, n0z: float, n1x: float, n1z: float):
    """n0 . v >= 0 and n1 . v >= 0, on plain floats, numpy arrays or in compiled code (same operations)."""
    return ((n0x * vx + n0z * vz) >= 0.0) & ((n1x * vx + n1z * vz) >= 0.0)


@dataclass(frozen=True)
class JointSector:
    """``lo_rad <= angle(v) <= hi_rad`` for v = e (``link="elbow"``: q2) or v = d (``link="second"``: q2 + q3).

    Attributes:
        lo_rad, hi_rad: the joint bound [rad], hi - lo <= pi (``Torso`` validates it).
        arm_m: length of the link whose direction is tested (l2 for q2, l3 for q2 + q3) [m].
        radius_m: length of the other link (the radius of the zero circles) [m].
        link: "elbow" or "second".
    """

    lo_rad: float
    hi_rad: float
    arm_m: float
    radius_m: float
    link: str

    @classmethod
    def q2(cls, torso) -> "JointSector":
        lo, hi = torso.q2_range_rad
        return cls(lo, hi, torso.l2_m, torso.l3_m, "elbow")

    @classmethod
    def q23(cls, torso) -> "JointSector":
        lo, hi = torso.q23_range_rad
        return cls(lo, hi, torso.l3_m, torso.l2_m, "second")

    @property
    def planes(self) -> tuple[tuple[float, float], tuple[float, float]]:
        """(n0, n1), each (nx, nz) (``arc_distance.half_planes``)."""
        return half_planes(self.lo_rad, self.hi_rad)

    @property
    def elbow(self) -> Elbow:
        """The elbow construction of the torso (l2, l3) this bound belongs to."""
        return Elbow(self.arm_m, self.radius_m) if self.link == "elbow" else Elbow(self.radius_m, self.arm_m)

    def vector(self, p) -> tuple[np.ndarray, np.ndarray]:
        """The tested r^2-scaled vector of TcpPoints (or (N, 2) points [m]) p: (ex, ez) or (dx, dz)."""
        p = points_of(self.elbow, p)
        return (p.ex, p.ez) if self.link == "elbow" else (p.dx, p.dz)

    def holds(self, p) -> np.ndarray:
        """(N,) bool for TcpPoints or (N, 2) points [m]."""
        (n0x, n0z), (n1x, n1z) = self.planes
        return sector_holds(*self.vector(p), n0x, n0z, n1x, n1z)

    def plane_tests(self, p) -> list[np.ndarray]:
        """Each half-plane test alone, [(N,) bool, (N,) bool] (the cell table bounds them separately)."""
        vx, vz = self.vector(p)
        return [(nx * vx + nz * vz) >= 0.0 for nx, nz in self.planes]

    def zero_circles(self) -> tuple[tuple[float, float, float], ...]:
        """Circles (cx, cz, R) [m] of radius ``radius_m`` about +-arm u(bound), for both bounds."""
        out = []
        for b in (self.lo_rad, self.hi_rad):
            ux, uz = math.sin(b), math.cos(b)
            out += [(self.arm_m * ux, self.arm_m * uz, self.radius_m), (-self.arm_m * ux, -self.arm_m * uz, self.radius_m)]
        return tuple(out)

    def plane_circles(self, k: int) -> tuple[tuple[float, float, float], ...]:
        """The two zero circles of half-plane k (0: the lower bound, 1: the upper bound)."""
        return self.zero_circles()[2 * k:2 * k + 2]
