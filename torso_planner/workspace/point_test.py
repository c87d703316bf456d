"""The exact per-point test composed from the constraints' own tests, on one point at a time.

``static_valid(x, z, p)`` runs every test but the clearance margin (elbow, q3 band, q2 and q2 + q3
sectors, tau2, tau3: ``torso_planner.workspace.constraints``) with the parameters packed in ``p`` (layout
``PARAMS``), branch-free; ``point_valid`` is the same conjunction stopping at the first failed
test, then the clearance margin (``too_close_xz``). Both are plain arithmetic on floats: called
with a tuple ``p``, ``point_valid`` is ``Workspace.valid_xz``'s pure-Python path, and
``torso_planner.workspace.compiled`` compiles these very functions (``p`` an array): ``static_valid`` into the
vectorized batch kernel, ``point_valid`` into the per-point one. They decide exactly like the
numpy reference (same operations; tested).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from torso_planner.workspace.constraints import elbow_xz, r2_within, sector_holds, tau2_holds, tau3_holds, too_close_xz

PARAMS = ("a0", "l2sq", "r2_lo", "r2_hi", "e0x", "e0z", "e1x", "e1z", "d0x", "d0z", "d1x", "d1z",
          "fx", "fz", "rho", "t2_lo", "t2_hi", "t3_lo", "t3_hi", "d2")
"""Layout of the parameter vector ``p``: elbow constants, the q3 band [m^2], the q2 (e) and q2 + q3
(d) half-planes, the load [N], load-disc radius [N], tau2 and tau3 bounds [N m], clearance d^2 [m^2]."""


def static_valid(x: float, z: float, p) -> bool:
    """Every test but the clearance margin at TCP (x, z) [m], branch-free (the compiled batch kernel vectorizes it)."""
    r2, ex, ez, dx, dz = elbow_xz(x, z, p[0], p[1])
    return (r2_within(r2, p[2], p[3])
            & sector_holds(ex, ez, p[4], p[5], p[6], p[7])
            & sector_holds(dx, dz, p[8], p[9], p[10], p[11])
            & tau2_holds(x, z, math.sqrt(r2), p[12], p[13], p[14], p[15], p[16])
            & tau3_holds(r2, dx, dz, p[12], p[13], p[17], p[18]))


def point_valid(x: float, z: float, p, rows) -> bool:
    """The whole test at TCP (x, z) [m], stopping at the first failed constraint (one point at a time);
    ``rows``: the clearance rows (``ArcClearance.rows``). The same conjunction as ``static_valid``
    followed by the clearance margin (tested equal)."""
    if not r2_within(x * x + z * z, p[2], p[3]):         # |p|^2 exactly as elbow_xz computes it
        return False
    r2, ex, ez, dx, dz = elbow_xz(x, z, p[0], p[1])
    if not (sector_holds(ex, ez, p[4], p[5], p[6], p[7]) and sector_holds(dx, dz, p[8], p[9], p[10], p[11])):
        return False
    if not (tau2_holds(x, z, math.sqrt(r2), p[12], p[13], p[14], p[15], p[16])
            and tau3_holds(r2, dx, dz, p[12], p[13], p[17], p[18])):
        return False
    return not (p[19] > 0.0 and too_close_xz(x, z, rows, p[19]))


@dataclass(frozen=True)
class PointTest:
    """The packed parameters of one workspace: ``params`` (``PARAMS``, plain floats), ``rows`` (clearance).

    ``params_array`` / ``rows_array`` are the same as float64 arrays (the compiled kernel's input).
    """

    params: tuple
    rows: tuple

    @classmethod
    def of(cls, ws) -> "PointTest":
        kin, tau2, tau3 = ws.kinematic, ws.tau2, ws.tau3
        (e0, e1), (d0, d1) = kin.q2.planes, kin.q23.planes
        r2_hi = ws.q3_min.hi2 if ws.q3_min is not None else kin.q3.hi2
        d = kin.margin_m
        p = (kin.elbow.a0, kin.elbow.l2sq, kin.q3.lo2, r2_hi, *e0, *e1, *d0, *d1, tau2.fx, tau2.fz, tau2.rho_n,
             tau2.lo_nm, tau2.hi_nm, tau3.lo_nm, tau3.hi_nm, d * d if kin.clearance is not None else 0.0)
        rows = kin.clearance.rows_py if kin.clearance is not None else ()
        return cls(tuple(float(v) for v in p), rows)

    @property
    def params_array(self) -> np.ndarray:
        return np.array(self.params, dtype=float)

    @property
    def rows_array(self) -> np.ndarray:
        return np.array(self.rows, dtype=float).reshape(-1, 13)

    def valid_xz(self, x: float, z: float) -> bool:
        """``point_valid`` in pure Python."""
        return point_valid(x, z, self.params, self.rows)
