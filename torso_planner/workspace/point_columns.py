"""The constraint table of one point at a time: ``Workspace.constraint_table``'s row, in scalar arithmetic.

``point_columns(x, z, arcs, tp, col)`` writes the signed distances of TCP (x, z) [m] to every
constraint's boundary into ``col`` (one entry per ``Workspace.names``), performing the operations
of the numpy reference (``constraints/*.columns``) in the same order: the clipped-arc distances of
``arc_distance.clipped_arc_distance``, the kinematic region's sign flip of the nearest arc and its
margin, R(q3_min) - |p|, the tau2 slacks over |F| + rho and the tau3 columns with the reach
annulus. ``torso_planner.workspace.compiled`` compiles it (the clearance = the row minimum, the
binding constraint = its first argmin, and the table itself); the numpy path never calls it, and
called on plain floats it is a (slow) scalar reference for tests. Same values as the numpy
reference, bit for bit (IEEE arithmetic, no fused multiply-add: tested on random and boundary points).

Layout of the packed parameters (``PointColumns.of``):

* ``arcs``: (K + M, 13) rows ``cx, cz, R, e0x, e0z, e1x, e1z, n0x, n0z, n1x, n1z, union, label``:
  the K Table II arcs first (their ``ArcSet`` rows), then the M tau3 semicircles, ``label`` 0 for a
  ``tau3_min`` arc, 1 for a ``tau3_max`` arc (-1: neither);
* ``tp``: ``TP`` below.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from torso_planner.workspace.constraints.arc_distance import ArcSet
from torso_planner.workspace.constraints.elbow import elbow_xz
from torso_planner.workspace.constraints.joint_sector import sector_holds
from torso_planner.workspace.constraints.q3_range import r2_within

TP = ("a0", "l2sq", "n_kin", "q3_lo2", "q3_hi2", "e0x", "e0z", "e1x", "e1z", "d0x", "d0z", "d1x", "d1z", "margin",
      "has_q3min", "q3min_r", "fx", "fz", "rho", "t2_lo", "t2_hi", "lipschitz", "t3_lo", "t3_hi", "reach_lo",
      "reach_hi")
"""Layout of ``tp``: elbow constants, the number K of kinematic arcs, the kinematic region's own q3
band [m^2] and sectors (q2: e, q2 + q3: d), the clearance margin [m], the singularity margin (1/0
and R(q3_min) [m]), the tau2 load [N], disc radius [N], bounds [N m] and |F| + rho [N], the tau3
bounds [N m] and the reach annulus |l2 - l3|, l2 + l3 [m]."""


def np_minimum(a, b):
    """``np.minimum`` of two floats: NaN if either is, else ``b`` unless a < b (compiled as well)."""
    return a if (a < b or a != a) else b


def np_maximum(a, b):
    """``np.maximum`` of two floats: NaN if either is, else ``b`` unless a > b (compiled as well)."""
    return a if (a > b or a != a) else b


def arc_distance_xz(x, z, arcs, k):
    """``arc_distance.clipped_arc_distance`` of one point to the arc of packed row ``arcs[k]`` [m]."""
    vx = x - arcs[k, 0]
    vz = z - arcs[k, 1]
    a = (arcs[k, 7] * vx + arcs[k, 8] * vz) >= 0.0
    b = (arcs[k, 9] * vx + arcs[k, 10] * vz) >= 0.0
    span = (a | b) if arcs[k, 11] > 0.0 else (a & b)
    if span:
        return abs(math.sqrt(vx * vx + vz * vz) - arcs[k, 2])
    w0x = x - arcs[k, 3]
    w0z = z - arcs[k, 4]
    w0 = w0x * w0x + w0z * w0z
    w1x = x - arcs[k, 5]
    w1z = z - arcs[k, 6]
    w1 = w1x * w1x + w1z * w1z
    return math.sqrt(np_minimum(w0, w1))


def point_columns(x, z, arcs, tp, col):
    """Write the constraint-table row of TCP (x, z) [m] into ``col`` (module docstring); returns ``col``."""
    r2, ex, ez, dx, dz = elbow_xz(x, z, tp[0], tp[1])
    r = math.sqrt(r2)
    nk = int(tp[2])
    inside = (r2_within(r2, tp[3], tp[4]) & sector_holds(ex, ez, tp[5], tp[6], tp[7], tp[8])
              & sector_holds(dx, dz, tp[9], tp[10], tp[11], tp[12]))
    near, best = 0, math.inf
    for k in range(nk):                        # the first argmin as ``base.argmin_rows`` takes it
        col[k] = arc_distance_xz(x, z, arcs, k)
        if k == 0 or col[k] < best:
            near = k
        best = col[k] if k == 0 else np_minimum(best, col[k])
    if nk > 0 and not inside:
        col[near] = col[near] * -1.0           # outside: the nearest arc's entry is minus the distance
    for k in range(nk):
        col[k] = col[k] - tp[13]
    c = nk
    if tp[14] > 0.0:
        col[c] = tp[15] - r
        c += 1
    t2 = tp[17] * x - tp[16] * z
    sh = tp[18] * r
    for k in range(2):
        slack = (t2 - sh) - tp[19] if k == 0 else (tp[20] - t2) - sh
        if tp[21] > 0.0:
            col[c + k] = slack / tp[21]
        else:
            col[c + k] = math.inf if slack >= 0.0 else -math.inf
    c += 2
    reach = (r >= tp[24]) & (r <= tp[25])
    lo_gap = r - tp[24]
    hi_gap = tp[25] - r
    edge = np_maximum(np_minimum(lo_gap, hi_gap), 0.0)
    t3 = tp[17] * dx - tp[16] * dz
    for k in range(2):
        holds = (t3 >= tp[22] * r2) if k == 0 else (t3 <= tp[23] * r2)
        dist = math.inf
        for i in range(nk, len(arcs)):
            if arcs[i, 12] == k:
                dist = np_minimum(dist, arc_distance_xz(x, z, arcs, i))
        if holds or not reach:
            col[c + k] = dist
        else:
            col[c + k] = -np_minimum(dist, edge)
    return col


@dataclass(frozen=True)
class PointColumns:
    """The packed parameters of one workspace's table: ``arcs`` (K + M, 13), ``tp`` (``TP``) float64 arrays."""

    arcs: np.ndarray
    tp: np.ndarray

    @classmethod
    def of(cls, ws) -> "PointColumns":
        kin, tau2, tau3 = ws.kinematic, ws.tau2, ws.tau3
        rows = [list(row[:12]) + [-1.0] for row in kin.distances.consts.tolist()]
        for arc, row in zip(tau3.arcs, ArcSet(tau3.arcs).consts.tolist()):
            label = next((float(k) for k, name in enumerate(tau3.names) if arc.name.startswith(name)), -1.0)
            rows.append(list(row[:12]) + [label])
        (e0, e1), (d0, d1) = kin.q2.planes, kin.q23.planes
        q3min = ws.q3_min
        tp = (kin.elbow.a0, kin.elbow.l2sq, float(len(kin.arcs)), kin.q3.lo2, kin.q3.hi2, *e0, *e1, *d0, *d1,
              kin.margin_m, 1.0 if q3min is not None else 0.0, q3min.radius_m if q3min is not None else 0.0,
              tau2.fx, tau2.fz, tau2.rho_n, tau2.lo_nm, tau2.hi_nm, tau2.lipschitz_n, tau3.lo_nm, tau3.hi_nm,
              abs(tau3.l2_m - tau3.l3_m), tau3.l2_m + tau3.l3_m)
        return cls(np.array(rows, dtype=float).reshape(-1, 13), np.array(tp, dtype=float))

    @property
    def width(self) -> int:
        """Columns of a row: K arcs, the singularity margin if any, tau2 (2) and tau3 (2)."""
        return int(self.tp[2]) + int(self.tp[14] > 0.0) + 4
