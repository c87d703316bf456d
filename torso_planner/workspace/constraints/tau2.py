"""The tau2 limits (eq. 8): a belt of two lines, or with a load disc two second-order cones.

tau2 = -J_1^T F = F_z x - F_x z is linear in the TCP point p (column 1 of J is (z, -x)). For
every load F' in the disc |F' - F| <= rho the worst case shifts tau2 by |J_1| rho = |p| rho, so the
test with its margins is

    tau2(p) - rho |p| >= lo   and   tau2(p) + rho |p| <= hi,

lo, hi the motor limits shrunk by the torque headroom. Both sets are convex (a slab for rho = 0),
so a segment whose ends pass passes everywhere (the segment checker's pruning). The slack of each
side is (|F| + rho)-Lipschitz: slack / (|F| + rho) is the exact distance to the line without a
load disc and a lower bound of the distance otherwise (its ``constraint_table`` column).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from torso_planner.workspace.boundaries import tau2_lines
from torso_planner.workspace.geometry import Line
from torso_planner.model.load import Load
from torso_planner.validate import as_points


def tau2_holds(x, z, r, fx: float, fz: float, rho: float, lo: float, hi: float):
    """Both tau2 tests at TCP (x, z), |p| = r; plain floats, numpy arrays or compiled (same operations)."""
    t2 = fz * x - fx * z
    sh = r * rho
    return ((t2 - sh) >= lo) & ((t2 + sh) <= hi)


@dataclass(frozen=True)
class Tau2Limit:
    """tau2 in [lo_nm + rho |p|, hi_nm - rho |p|].

    Attributes:
        load: the load case. rho_n: load-disc radius [N].
        lo_nm, hi_nm: the limits after the torque headroom [N m].
        limits_nm: the motor's own (lo, hi) [N m]. headroom_nm: the torque headroom [N m].
        fx, fz: the load vector F [N]. lipschitz_n: |F| + rho [N].
    """

    load: Load
    rho_n: float
    lo_nm: float
    hi_nm: float
    limits_nm: tuple[float, float]
    headroom_nm: float
    fx: float = field(init=False)
    fz: float = field(init=False)
    lipschitz_n: float = field(init=False)

    names = ("tau2_min", "tau2_max")

    def __post_init__(self):
        f = self.load.force_vector
        object.__setattr__(self, "fx", float(f[0]))
        object.__setattr__(self, "fz", float(f[1]))
        object.__setattr__(self, "lipschitz_n", math.hypot(self.fx, self.fz) + self.rho_n)

    @property
    def lines(self) -> tuple[Line, ...]:
        """The belt's lines (without the load-disc shift), ``boundaries.tau2_lines``."""
        return tau2_lines(self.load, (self.lo_nm, self.hi_nm))

    @staticmethod
    def _xzr(p):
        """(x, z, |p|) of TcpPoints or of (N, 2) points [m]."""
        if hasattr(p, "r2"):
            return p.x, p.z, p.r
        arr, _ = as_points(p)
        x, z = arr[:, 0], arr[:, 1]
        return x, z, np.sqrt(x * x + z * z)

    def holds(self, p) -> np.ndarray:
        """(N,) bool for TcpPoints or (N, 2) points [m]."""
        x, z, r = self._xzr(p)
        return tau2_holds(x, z, r, self.fx, self.fz, self.rho_n, self.lo_nm, self.hi_nm)

    def slacks(self, p) -> tuple[np.ndarray, np.ndarray]:
        """(tau2 - rho |p| - lo, hi - tau2 - rho |p|) [N m], each (N,)."""
        x, z, r = self._xzr(p)
        t2 = self.fz * x - self.fx * z
        sh = self.rho_n * r
        return t2 - sh - self.lo_nm, self.hi_nm - t2 - sh

    def columns(self, p) -> np.ndarray:
        """(2, N): each slack / (|F| + rho) [m]; +-inf when |F| + rho = 0 (tau2 = 0 holds everywhere or nowhere)."""
        lo, hi = self.slacks(p)
        out = np.empty((2, lo.shape[0]))
        for k, slack in enumerate((lo, hi)):
            if self.lipschitz_n > 0.0:
                np.divide(slack, self.lipschitz_n, out=out[k])
            else:
                out[k] = np.where(slack >= 0.0, np.inf, -np.inf)
        return out

    def cell_tests(self, p) -> list[tuple[np.ndarray, np.ndarray]]:
        """Each side's test with |slack| / (|F| + rho), a lower bound of the distance to its zero set."""
        out = []
        for val in self.slacks(p):
            gap = np.abs(val) / self.lipschitz_n if self.lipschitz_n > 0.0 else np.full(val.shape, np.inf)
            out.append((val >= 0.0, gap))
        return out

    def message(self, name: str, tau2_nm: float, r_m: float, load_txt: str) -> str:
        shift = self.rho_n * r_m
        if self.lo_nm + shift > self.hi_nm - shift:
            return (f"the margins leave no tau2 band here: limits {self.limits_nm} N m minus "
                    f"{self.headroom_nm:g} N m headroom and |p| rho = {shift:.1f} N m (load disc "
                    f"rho = {self.rho_n:.1f} N) on each side, at {load_txt}")
        if name == "tau2_min":
            lim = self.lo_nm + shift
            msg = f"tau2 = {tau2_nm:.1f} N m {'below' if tau2_nm < lim else 'above'} {lim:.1f} N m"
        else:
            lim = self.hi_nm - shift
            msg = f"tau2 = {tau2_nm:.1f} N m {'above' if tau2_nm > lim else 'below'} {lim:.1f} N m"
        return msg + f" (limit {self.limits_nm[name == 'tau2_max']:g} N m) at {load_txt}"
