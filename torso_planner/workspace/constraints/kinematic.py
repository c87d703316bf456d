"""The kinematic region: Table I in joint space is the region bounded by the six arcs of Table II.

Composed of the q3 range (``Q3Range``, arcs 2 and 5), the q2 sector on the elbow (arcs 1 and 4)
and the q2 + q3 sector on the second link (arcs 3 and 6), with the torso's own ranges; and, with a
clearance margin d > 0, the points within d of an arc are removed (``ArcClearance``; the
Workspace applies it last, to the points that pass every other test).

Its ``constraint_table`` columns, one per arc: inside the region, the exact distance to the arc
minus d; outside it, the nearest arc's column is minus (its distance + d) -- minus (the exact
distance to the region + d) -- and the other arcs keep their distance minus d.
"""
from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field

import numpy as np

from torso_planner.workspace.boundaries import kinematic_arcs
from torso_planner.workspace.geometry import Arc
from torso_planner.workspace.constraints.arc_distance import ArcSet
from torso_planner.workspace.constraints.base import argmin_rows, circles_gap, points_of
from torso_planner.workspace.constraints.clearance import ArcClearance
from torso_planner.workspace.constraints.elbow import Elbow
from torso_planner.workspace.constraints.joint_sector import JointSector
from torso_planner.workspace.constraints.q3_range import Q3Range


@functools.lru_cache(maxsize=64)
def _region(torso, margin_m: float) -> "KinematicRegion":
    b0, b1 = torso.q3_range_rad
    return KinematicRegion(Elbow(torso.l2_m, torso.l3_m), Q3Range.of(torso, b0, b1), JointSector.q2(torso),
                           JointSector.q23(torso), kinematic_arcs(torso), margin_m)


@dataclass(frozen=True)
class KinematicRegion:
    """Table I / II with an optional clearance margin.

    Attributes:
        elbow: the torso's elbow construction.
        q3: the torso's q3 range as a radius band. q2, q23: the two sectors.
        arcs: the Table II arcs (``boundaries.kinematic_arcs``), in column order.
        margin_m: clearance margin d >= 0 [m]; ``clearance`` is its test (None for d = 0).
    """

    elbow: Elbow
    q3: Q3Range
    q2: JointSector
    q23: JointSector
    arcs: tuple[Arc, ...]
    margin_m: float = 0.0
    clearance: ArcClearance | None = field(init=False, repr=False, compare=False)
    distances: ArcSet = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        clearance = ArcClearance(self.arcs, self.margin_m) if self.margin_m > 0.0 else None
        object.__setattr__(self, "clearance", clearance)
        object.__setattr__(self, "distances", clearance.distances if clearance is not None else ArcSet(self.arcs))

    @classmethod
    def of(cls, torso, margin_m: float = 0.0) -> "KinematicRegion":
        """The region of ``torso`` with clearance margin ``margin_m`` [m] (cached: it is immutable)."""
        return _region(torso, float(margin_m))

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(a.name for a in self.arcs)

    def holds(self, p) -> np.ndarray:
        """(N,) bool: inside the Table II region (the clearance margin is ``too_close``, applied separately)."""
        p = points_of(self.elbow, p)
        return self.q3.holds(p) & self.q2.holds(p) & self.q23.holds(p)

    def too_close(self, p) -> np.ndarray:
        """(N,) bool: within the clearance margin of an arc (all False for d = 0)."""
        p = points_of(self.elbow, p)
        if self.clearance is None:
            return np.zeros(p.x.shape, dtype=bool)
        return self.clearance.too_close(p.x, p.z)

    def distance(self, p) -> np.ndarray:
        """Exact distance to the nearest arc, (N,) [m]."""
        p = points_of(self.elbow, p)
        return self.distances.nearest(p.x, p.z)

    def columns(self, p) -> np.ndarray:
        """(K, N) signed distances [m] (module docstring), rows as ``names``."""
        p = points_of(self.elbow, p)
        out = self.distances.distances(p.x, p.z)
        if not self.arcs:
            return out
        rows = np.flatnonzero(~self.holds(p))
        if rows.size:                     # outside: the nearest arc's entry is minus the distance
            near = argmin_rows(out[:, rows])
            out[near, rows] *= -1.0
        out -= self.margin_m
        return out

    def zero_circles(self) -> tuple[tuple[float, float, float], ...]:
        """The q3 band's circles, both sectors' circles and, with a margin, the clearance circles."""
        out = self.q3.zero_circles() + self.q2.zero_circles() + self.q23.zero_circles()
        return out + (self.clearance.zero_circles() if self.clearance is not None else ())

    def cell_tests(self, p) -> list[tuple[np.ndarray, np.ndarray]]:
        """The four half-plane tests with the distance to their zero circles, and the clearance test.

        The q3 band is not among them: the cell table decides the r^2 annulus of the whole test itself.
        """
        p = points_of(self.elbow, p)
        tests = []
        for sector in (self.q2, self.q23):
            for k, holds in enumerate(sector.plane_tests(p)):
                tests.append((holds, circles_gap(p.x, p.z, sector.plane_circles(k))))
        if self.clearance is not None:
            tests += self.clearance.cell_tests(p.x, p.z)
        return tests

    def message(self, name: str, value_m: float, q_rad) -> str:
        """e.g. "+0.0123 m from arc3 q2+q3=135deg (q2 = ..., q3 = ..., q2+q3 = ...), clearance margin 0.005 m"."""
        msg = (f"{value_m + self.margin_m:+.4f} m from {name} (q2 = {math.degrees(q_rad[0]):.2f} deg, "
               f"q3 = {math.degrees(q_rad[1]):.2f} deg, q2+q3 = {math.degrees(q_rad[0] + q_rad[1]):.2f} deg)")
        if self.margin_m:
            msg += f", clearance margin {self.margin_m:g} m"
        return msg
