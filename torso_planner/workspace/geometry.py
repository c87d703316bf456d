"""Geometric primitives of the workspace boundaries: circular arcs and straight lines.

Angles on a circle use the paper's compass convention: the point at angle ``t`` on a circle of
centre c and radius R is ``c + R (sin t, cos t)`` (t = 0 straight up, growing toward +x).

Each primitive knows which side is the valid one *locally* (near the curve) and offers, for
(N, 2) arrays of points (or a single (2,) point):
  * ``distance``: exact Euclidean distance to the curve (the arc's span is respected);
  * ``signed_distance``: the same, positive on the valid side;
  * ``outward_normal``: unit vector pointing from the valid to the invalid side at the nearest
    point of the curve (radial for arcs; at an arc end, the radial direction of that end).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from torso_planner.validate import as_points
from torso_planner.errors import InvalidInputError


def compass(theta) -> np.ndarray:
    """Unit vector(s) u(t) = (sin t, cos t); t () -> (2,), t (N,) -> (N, 2)."""
    t = np.asarray(theta, dtype=float)
    return np.stack([np.sin(t), np.cos(t)], axis=-1)


def in_sector(vx, vz, start_rad: float, end_rad: float) -> np.ndarray:
    """True where the compass angle of the vector (vx, vz) lies in [start, end] (mod 2 pi).

    Trig-free at run time: two half-plane tests (span <= pi, intersection) or their union
    (span > pi). ``vx``, ``vz``: arrays of equal shape. The zero vector counts as inside.
    """
    span = end_rad - start_rad
    if span >= 2.0 * math.pi:
        return np.ones(np.shape(vx), dtype=bool)
    s0, c0, s1, c1 = math.sin(start_rad), math.cos(start_rad), math.sin(end_rad), math.cos(end_rad)
    after_start = c0 * vx - s0 * vz >= 0.0      # sin(angle - start) >= 0
    before_end = s1 * vz - c1 * vx >= 0.0       # sin(end - angle) >= 0
    if span <= math.pi:
        return after_start & before_end
    return after_start | before_end


@dataclass(frozen=True)
class Arc:
    """Circular arc ``center + radius * u(t)`` for t in [theta_start_rad, theta_end_rad].

    Attributes:
        name: constraint name (e.g. ``"arc3 q2+q3=135deg"``).
        center: (x, z) [m].
        radius_m: radius [m], > 0.
        theta_start_rad, theta_end_rad: angular span, end >= start, span <= 2 pi.
        valid_inside: True if the valid side (locally) is toward the centre.
    """

    name: str
    center: tuple[float, float]
    radius_m: float
    theta_start_rad: float
    theta_end_rad: float
    valid_inside: bool

    def __post_init__(self):
        object.__setattr__(self, "center", (float(self.center[0]), float(self.center[1])))
        if not self.radius_m > 0.0:
            raise InvalidInputError("radius_m", f"must be > 0, got {self.radius_m}")
        span = self.theta_end_rad - self.theta_start_rad
        if span < 0.0 or span > 2.0 * math.pi + 1e-12:
            raise InvalidInputError("theta_end_rad", f"span must be in [0, 2 pi], got {span}")

    @property
    def span_rad(self) -> float:
        return self.theta_end_rad - self.theta_start_rad

    def point_at(self, theta_rad) -> np.ndarray:
        """Points at angle(s) theta: () -> (2,), (N,) -> (N, 2)."""
        return np.asarray(self.center) + self.radius_m * compass(theta_rad)

    def endpoints(self) -> np.ndarray:
        """(2, 2): the start and end point."""
        return self.point_at(np.array([self.theta_start_rad, self.theta_end_rad]))

    def sample(self, n: int = 100) -> np.ndarray:
        """(n, 2) points along the arc, for plotting."""
        return self.point_at(np.linspace(self.theta_start_rad, self.theta_end_rad, n))

    def _parts(self, arr):
        vx = arr[:, 0] - self.center[0]
        vz = arr[:, 1] - self.center[1]
        rho = np.hypot(vx, vz)
        inside_span = in_sector(vx, vz, self.theta_start_rad, self.theta_end_rad)
        ends = self.endpoints()
        d0 = np.hypot(arr[:, 0] - ends[0, 0], arr[:, 1] - ends[0, 1])
        d1 = np.hypot(arr[:, 0] - ends[1, 0], arr[:, 1] - ends[1, 1])
        dist = np.where(inside_span, np.abs(rho - self.radius_m), np.minimum(d0, d1))
        return vx, vz, rho, inside_span, d0, d1, dist

    def distance(self, points) -> np.ndarray:
        """Exact distance to the arc [m]: (2,) -> (), (N, 2) -> (N,)."""
        arr, single = as_points(points)
        dist = self._parts(arr)[-1]
        return dist[0] if single else dist

    def signed_distance(self, points) -> np.ndarray:
        """Distance to the arc, positive on the arc's valid side of its circle [m]."""
        arr, single = as_points(points)
        _, _, rho, _, _, _, dist = self._parts(arr)
        valid = (rho <= self.radius_m) == self.valid_inside
        sd = np.where(valid, dist, -dist)
        return sd[0] if single else sd

    def outward_normal(self, points) -> np.ndarray:
        """(N, 2) unit normals toward the invalid side, radial at the nearest point of the arc."""
        arr, single = as_points(points)
        vx, vz, rho, inside_span, d0, d1, _ = self._parts(arr)
        t_end = np.where(d0 <= d1, self.theta_start_rad, self.theta_end_rad)
        radial = np.where(inside_span[:, None] & (rho[:, None] > 0.0),
                          np.stack([vx, vz], axis=1) / np.maximum(rho, 1e-300)[:, None],
                          compass(t_end))
        n = radial if self.valid_inside else -radial   # valid inside -> the invalid side is away from the centre
        return n[0] if single else n


@dataclass(frozen=True)
class Line:
    """Straight line ``normal . p = offset_m``; the valid side is ``normal . p <= offset_m``.

    Attributes:
        name: constraint name (``"tau2_min"`` ...).
        normal: unit outward normal (toward the invalid side), (nx, nz).
        offset_m: [m].
    """

    name: str
    normal: tuple[float, float]
    offset_m: float

    def __post_init__(self):
        n = np.asarray(self.normal, dtype=float)
        norm = float(np.hypot(*n))
        if not norm > 0.0:
            raise InvalidInputError("normal", f"must be non-zero, got {self.normal}")
        object.__setattr__(self, "normal", (float(n[0] / norm), float(n[1] / norm)))

    def signed_distance(self, points) -> np.ndarray:
        """offset - normal . p [m], positive on the valid side: (2,) -> (), (N, 2) -> (N,)."""
        arr, single = as_points(points)
        sd = self.offset_m - (self.normal[0] * arr[:, 0] + self.normal[1] * arr[:, 1])
        return sd[0] if single else sd

    def distance(self, points) -> np.ndarray:
        return np.abs(self.signed_distance(points))

    def outward_normal(self, points) -> np.ndarray:
        arr, single = as_points(points)
        n = np.broadcast_to(np.asarray(self.normal), arr.shape).copy()
        return n[0] if single else n

    def clip(self, box) -> np.ndarray | None:
        """The segment of the line inside an axis box (x0, x1, z0, z1), shape (2, 2), or None (plotting)."""
        x0, x1, z0, z1 = box
        nx, nz = self.normal
        foot = np.array([nx, nz]) * self.offset_m
        d = np.array([-nz, nx])
        ts = []
        for axis, lo, hi in ((0, x0, x1), (1, z0, z1)):
            if abs(d[axis]) > 1e-15:
                ts += [(lo - foot[axis]) / d[axis], (hi - foot[axis]) / d[axis]]
        pts = [foot + t * d for t in ts]
        pts = [p for p in pts if x0 - 1e-12 <= p[0] <= x1 + 1e-12 and z0 - 1e-12 <= p[1] <= z1 + 1e-12]
        if len(pts) < 2:
            return None
        pts.sort(key=lambda p: float(np.dot(p - foot, d)))
        return np.array([pts[0], pts[-1]])
