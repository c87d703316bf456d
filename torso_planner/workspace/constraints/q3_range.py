"""The q3 range as a radius band: q3 in [q3_lo, q3_hi]  <=>  R(q3_hi)^2 <= |p|^2 <= R(q3_lo)^2.

By the law of cosines |p|^2 = l2^2 + l3^2 + 2 l2 l3 cos q3 (``Torso.radius_at_q3``), decreasing in
q3 on [0, pi): the bounds are circles about the hip (Table II arcs 5 and 2 for Table I's range).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from torso_planner.workspace.constraints.base import r2_of


def r2_within(r2, lo2: float, hi2: float):
    """lo2 <= r2 <= hi2 on plain floats, numpy arrays or in compiled code (same operations)."""
    return (r2 >= lo2) & (r2 <= hi2)


@dataclass(frozen=True)
class Q3Range:
    """q3 in [q3_lo, q3_hi] as r_lo^2 <= |p|^2 <= r_hi^2.

    Attributes:
        r_lo_m: R(q3_hi) [m]. r_hi_m: R(q3_lo) [m].
    """

    r_lo_m: float
    r_hi_m: float

    @classmethod
    def of(cls, torso, q3_lo_rad: float, q3_hi_rad: float) -> "Q3Range":
        return cls(float(torso.radius_at_q3(q3_hi_rad)), float(torso.radius_at_q3(q3_lo_rad)))

    @property
    def lo2(self) -> float:
        return self.r_lo_m ** 2

    @property
    def hi2(self) -> float:
        return self.r_hi_m ** 2

    def holds(self, p) -> np.ndarray:
        """(N,) bool for TcpPoints or (N, 2) points [m]."""
        return r2_within(r2_of(p), self.lo2, self.hi2)

    def zero_circles(self) -> tuple[tuple[float, float, float], ...]:
        """The two circles about the hip (cx, cz, R) [m]."""
        return ((0.0, 0.0, self.r_lo_m), (0.0, 0.0, self.r_hi_m))
