"""The elbow of a TCP point: the one circle-circle intersection every joint-space test is read from.

For a TCP point p = (x, z) [m] with r^2 = |p|^2, the elbow of the unique q3 >= 0 solution is
e / r^2 with

    e = (A x - H z, A z + H x),  A = (r^2 + l2^2 - l3^2) / 2,  H = sqrt(max(l2^2 r^2 - A^2, 0)),

and d = r^2 p - e is r^2 times the second link l3 u(q2 + q3). Both are kept r^2-scaled, so every
joint-space bound becomes a sign test without a division or a trigonometric function. They are
continuous on the reach annulus |l2 - l3| <= |p| <= l2 + l3 (H = 0 on its two circles, which is
why the segment checker counts those circles among the curves where a test may change sign).

``elbow_arrays`` (numpy arrays) and ``elbow_xz`` (plain floats; also compiled by ``torso_planner.workspace.compiled``)
perform the same operations in the same order, so they round identically (tested).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np


def elbow_arrays(x: np.ndarray, z: np.ndarray, a0: float, l2sq: float):
    """(r2, ex, ez, dx, dz), each like ``x``: |p|^2 [m^2], r^2 e and d = r^2 p - e [m^3].

    ``x``, ``z``: (n,) TCP coordinates [m]; ``a0`` = (l2^2 - l3^2) / 2 [m^2]; ``l2sq`` = l2^2 [m^2].
    """
    r2 = x * x
    r2 += z * z
    a = 0.5 * r2
    a += a0
    h = l2sq * r2
    h -= a * a
    np.maximum(h, 0.0, out=h)
    np.sqrt(h, out=h)
    ex = a * x
    ex -= h * z
    ez = a * z
    ez += h * x
    dx = r2 * x
    dx -= ex
    dz = r2 * z
    dz -= ez
    return r2, ex, ez, dx, dz


def elbow_xz(x: float, z: float, a0: float, l2sq: float):
    """``elbow_arrays`` of one point on plain floats: (r2, ex, ez, dx, dz)."""
    r2 = x * x + z * z
    a = 0.5 * r2 + a0
    h = l2sq * r2 - a * a
    h = math.sqrt(h) if h > 0.0 else 0.0
    ex = a * x - h * z
    ez = a * z + h * x
    dx = r2 * x - ex
    dz = r2 * z - ez
    return r2, ex, ez, dx, dz


@dataclass(frozen=True)
class Elbow:
    """The elbow construction of a torso with links ``l2_m``, ``l3_m`` [m]."""

    l2_m: float
    l3_m: float

    @property
    def a0(self) -> float:
        """(l2^2 - l3^2) / 2 [m^2]."""
        return 0.5 * (self.l2_m * self.l2_m - self.l3_m * self.l3_m)

    @property
    def l2sq(self) -> float:
        return self.l2_m * self.l2_m

    def reach_circles(self) -> tuple[tuple[float, float, float], ...]:
        """(cx, cz, R) of the reach annulus' circles (R = l2 + l3, |l2 - l3|; H = 0 there) [m]."""
        return tuple((0.0, 0.0, rad) for rad in (self.l2_m + self.l3_m, abs(self.l2_m - self.l3_m)) if rad > 0.0)

    def at(self, x: np.ndarray, z: np.ndarray) -> "TcpPoints":
        """The points (x, z), each (n,) [m], with their elbow quantities (computed once, shared by every test)."""
        return TcpPoints(x, z, *elbow_arrays(x, z, self.a0, self.l2sq))


@dataclass(frozen=True)
class TcpPoints:
    """n TCP points with the quantities every constraint test reads (each an (n,) array).

    Attributes:
        x, z: TCP coordinates [m]. r2: |p|^2 [m^2]. ex, ez: r^2 e (elbow) [m^3]. dx, dz: r^2 d
        (second link) [m^3]. ``r`` = |p| [m] is computed on first use.
    """

    x: np.ndarray
    z: np.ndarray
    r2: np.ndarray
    ex: np.ndarray
    ez: np.ndarray
    dx: np.ndarray
    dz: np.ndarray

    @cached_property
    def r(self) -> np.ndarray:
        return np.sqrt(self.r2)
