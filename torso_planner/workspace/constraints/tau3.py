"""The tau3 limits (eq. 9-15, Table III): semicircles of radius l2 about l3 u(s).

tau3 = -J_2^T F = F_z d_x - F_x d_z with d = l3 u(q2 + q3) the second link, so in the r^2-scaled
second link of ``elbow.py`` the test is

    lo r^2 <= F_z d_x - F_x d_z <= hi r^2,

lo, hi the motor limits shrunk by the headroom and by |J_2| rho = l3 rho (the load disc). tau3 =
-F l3 cos(q2 + q3 - alpha) reaches a limit only where q2 + q3 = alpha +- arccos(-lim / (F l3))
(eq. 10; none when |lim| > F l3): the TCP is then on a circle of radius l2 about l3 u(q2 + q3), a
semicircle of Table III on the q3 >= 0 branch. The test is defined on the reach annulus
|l2 - l3| <= |p| <= l2 + l3 (where the elbow exists).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from torso_planner.workspace.boundaries import tau3_centres_angles, tau3_semicircles
from torso_planner.workspace.geometry import Arc
from torso_planner.model.load import Load
from torso_planner.model.torso import Torso
from torso_planner.workspace.constraints.arc_distance import ArcSet
from torso_planner.workspace.constraints.base import circle_gap, points_of
from torso_planner.workspace.constraints.elbow import Elbow


def tau3_holds(r2, dx, dz, fx: float, fz: float, lo: float, hi: float):
    """Both tau3 tests on r^2 and the r^2-scaled second link (dx, dz); plain floats, arrays or compiled."""
    t3 = fz * dx - fx * dz
    return (t3 >= lo * r2) & (t3 <= hi * r2)


@dataclass(frozen=True)
class Tau3Limit:
    """tau3 in [lo_nm, hi_nm] (shifted limits).

    Attributes:
        torso: the robot (its link lengths). load: the load case. rho_n: load-disc radius [N].
        lo_nm, hi_nm: the limits after the headroom and the l3 rho shift [N m].
        limits_nm: the motor's own (lo, hi) [N m]. headroom_nm: the torque headroom [N m].
        arcs: the semicircles (``boundaries.tau3_semicircles``) of the shifted limits.
    """

    torso: Torso
    load: Load
    rho_n: float
    lo_nm: float
    hi_nm: float
    limits_nm: tuple[float, float]
    headroom_nm: float
    arcs: tuple[Arc, ...] = field(init=False, repr=False)
    fx: float = field(init=False)
    fz: float = field(init=False)
    l2_m: float = field(init=False)
    l3_m: float = field(init=False)
    _distances: tuple = field(init=False, repr=False, compare=False)

    names = ("tau3_min", "tau3_max")

    def __post_init__(self):
        f = self.load.force_vector
        object.__setattr__(self, "fx", float(f[0]))
        object.__setattr__(self, "fz", float(f[1]))
        object.__setattr__(self, "arcs", tau3_semicircles(self.torso, self.load, (self.lo_nm, self.hi_nm)))
        object.__setattr__(self, "l2_m", self.torso.l2_m)
        object.__setattr__(self, "l3_m", self.torso.l3_m)
        object.__setattr__(self, "_distances", ArcSet(self.arcs))

    @property
    def elbow(self) -> Elbow:
        return Elbow(self.l2_m, self.l3_m)

    def holds(self, p) -> np.ndarray:
        """(N,) bool for TcpPoints or (N, 2) points [m]."""
        p = points_of(self.elbow, p)
        return tau3_holds(p.r2, p.dx, p.dz, self.fx, self.fz, self.lo_nm, self.hi_nm)

    def columns(self, p) -> np.ndarray:
        """(2, N) [m]: where the limit holds, or outside the reach annulus, the exact distance to its
        semicircles (+inf if it can never bind, eq. 10); where it is violated, minus the distance to
        the nearer of its semicircles and the annulus' circles (the boundary of the violated set)."""
        p = points_of(self.elbow, p)
        n = p.x.shape[0]
        out = np.empty((2, n))
        r = p.r
        lo_r, hi_r = abs(self.l2_m - self.l3_m), self.l2_m + self.l3_m
        reach = (r >= lo_r) & (r <= hi_r)
        edge = np.maximum(np.minimum(r - lo_r, hi_r - r), 0.0)       # to the annulus' circles
        t3 = self.fz * p.dx - self.fx * p.dz
        arc_d = self._distances.distances(p.x, p.z)          # (arcs, n)
        for k, (label, holds) in enumerate(zip(self.names, (t3 >= self.lo_nm * p.r2, t3 <= self.hi_nm * p.r2))):
            dist = np.full(n, np.inf)
            for i, a in enumerate(self.arcs):
                if a.name.startswith(label):
                    np.minimum(dist, arc_d[i], out=dist)
            holds |= ~reach
            np.copyto(out[k], np.where(holds, dist, -np.minimum(dist, edge)))
        return out

    def zero_circles(self) -> tuple[tuple[float, float, float], ...]:
        """Circles (cx, cz, l2) about l3 u(s) at the (at most four) angles of Table III [m]."""
        out = []
        for tau in (self.lo_nm, self.hi_nm):
            angles = tau3_centres_angles(self.load, tau, self.l3_m)
            if angles is not None:
                for s in angles:
                    out.append((self.l3_m * math.sin(s), self.l3_m * math.cos(s), self.l2_m))
        return tuple(out)

    def cell_tests(self, p) -> list[tuple[np.ndarray, np.ndarray]]:
        """Each limit's test with the distance to its circles; a limit within 1e-9 of F l3 (a rounded
        near-tangency) keeps its clamped circles, so the bound never claims a purity rounding may break."""
        p = points_of(self.elbow, p)
        fx, fz, l3 = self.fx, self.fz, self.l3_m
        fnorm = math.hypot(fx, fz)
        t3 = fz * p.dx - fx * p.dz
        out = []
        for lim, holds in ((self.lo_nm, t3 >= self.lo_nm * p.r2), (self.hi_nm, t3 <= self.hi_nm * p.r2)):
            gap = np.full(p.x.shape, np.inf)
            if fnorm > 0.0 and abs(lim) / fnorm <= l3 * (1.0 + 1e-9):
                kx, kz = fz / fnorm, -fx / fnorm
                along = max(-l3, min(l3, lim / fnorm))
                across = math.sqrt(max(l3 * l3 - along * along, 0.0))
                for sgn in (1.0, -1.0):
                    gap = np.minimum(gap, circle_gap(p.x, p.z, along * kx - sgn * across * kz,
                                                     along * kz + sgn * across * kx, self.l2_m))
            out.append((holds, gap))
        return out

    def message(self, name: str, tau3_nm: float, load_txt: str) -> str:
        if self.lo_nm > self.hi_nm:
            return (f"the margins leave no tau3 band: limits {self.limits_nm} N m minus "
                    f"{self.headroom_nm:g} N m headroom and l3 rho = {self.l3_m * self.rho_n:.1f} N m "
                    f"(load disc rho = {self.rho_n:.1f} N) on each side, at {load_txt}")
        lim = self.lo_nm if name == "tau3_min" else self.hi_nm
        lim0 = self.limits_nm[name == "tau3_max"]
        rel = "below" if tau3_nm < lim else "above"
        return f"tau3 = {tau3_nm:.1f} N m {rel} {lim:.1f} N m (limit {lim0:g} N m) at {load_txt}"
