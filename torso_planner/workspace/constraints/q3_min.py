"""The singularity margin q3 >= q3_min (``Margins.q3_min_deg``): |p| <= R(q3_min), a disc about the hip.

Present only when the margin raises q3's lower bound above the torso's own (else the kinematic
region's arc 5 is that bound). Its ``constraint_table`` column is R(q3_min) - |p|, exact.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from torso_planner.workspace.constraints.base import r2_of


@dataclass(frozen=True)
class Q3Min:
    """q3 >= q3_min_rad.

    Attributes:
        q3_min_rad: the raised bound [rad].
        radius_m: R(q3_min) [m] (the column's boundary).
        r_hi_m: the test's radius R(min(q3_min, q3_max)) [m]: |p| <= r_hi_m.
    """

    q3_min_rad: float
    radius_m: float
    r_hi_m: float

    @classmethod
    def of(cls, torso, q3_min_rad: float) -> "Q3Min":
        b1 = torso.q3_range_rad[1]
        return cls(q3_min_rad, float(torso.radius_at_q3(q3_min_rad)), float(torso.radius_at_q3(min(q3_min_rad, b1))))

    @property
    def hi2(self) -> float:
        """r_hi_m^2 [m^2]."""
        return self.r_hi_m ** 2

    @property
    def names(self) -> tuple[str, ...]:
        return (f"q3_min={math.degrees(self.q3_min_rad):.4g}deg",)

    def holds(self, p) -> np.ndarray:
        """(N,) bool: |p|^2 <= hi2."""
        return r2_of(p) <= self.hi2

    def columns(self, p) -> np.ndarray:
        """(1, N): R(q3_min) - |p| [m]."""
        r = p.r if hasattr(p, "r2") else np.sqrt(r2_of(p))
        return (self.radius_m - r)[None, :]

    def zero_circles(self) -> tuple[tuple[float, float, float], ...]:
        return ((0.0, 0.0, self.r_hi_m),)

    def message(self, q_rad) -> str:
        return (f"q3 = {math.degrees(q_rad[1]):.2f} deg, singularity margin needs >= "
                f"{math.degrees(self.q3_min_rad):.4g} deg")
