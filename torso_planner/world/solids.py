"""Solids of a scene: boxes turned about the vertical axis and vertical cylinders (docs/scenes.md §1).

All coordinates are in the robot's *base frame*: origin on the floor, on the q1 (vertical) axis;
x forward (the direction the torso faces at q1 = 0), y to the left, z up [m]. The floor z = 0 is
always present and is not a solid of the list.

Both kinds are vertical prisms (a planar shape times a z interval), which makes exact distances
between them and to the robot's boxes cheap: for A = A_xy x A_z and B = B_xy x B_z,
dist(A, B)^2 = dist(A_xy, B_xy)^2 + dist(A_z, B_z)^2.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from torso_planner.errors import InvalidInputError
from torso_planner.validate import number, text

OVERLAP_TOL_M = 1e-6
"""Solids may touch (a table top resting on its legs); they overlap when they interpenetrate by
more than this [m]."""


def _vec3(value, argument: str, *, positive: bool = False) -> tuple[float, float, float]:
    if isinstance(value, (str, bytes, dict)) or not hasattr(value, "__len__") or len(value) != 3:
        raise InvalidInputError(argument, f"expected 3 numbers [m], got {value!r}")
    out = tuple(number(v, f"{argument}[{i}]", lo=-100.0, hi=100.0, unit="m") for i, v in enumerate(value))
    if positive and min(out) <= 0.0:
        raise InvalidInputError(argument, f"degenerate solid: every size must be > 0 m, got {list(out)}")
    return out


@dataclass(frozen=True)
class Box:
    """A box turned by ``yaw_deg`` about the vertical axis.

    Attributes:
        name: unique within a scene (error messages name it).
        centre_m: (x, y, z) of the centre in the base frame [m].
        size_m: full sizes (along its own x, y, z) [m], all > 0.
        yaw_deg: rotation about the vertical axis [deg].
    """

    name: str
    centre_m: tuple[float, float, float]
    size_m: tuple[float, float, float]
    yaw_deg: float = 0.0

    def __post_init__(self):
        text(self.name, "name")
        object.__setattr__(self, "centre_m", _vec3(self.centre_m, f"{self.name}.centre_m"))
        object.__setattr__(self, "size_m", _vec3(self.size_m, f"{self.name}.size_m", positive=True))
        object.__setattr__(self, "yaw_deg", number(self.yaw_deg, f"{self.name}.yaw_deg", lo=-360.0, hi=360.0,
                                                   unit="deg"))

    kind = "box"

    @property
    def z_range_m(self) -> tuple[float, float]:
        return (self.centre_m[2] - 0.5 * self.size_m[2], self.centre_m[2] + 0.5 * self.size_m[2])

    def corners_xy(self) -> np.ndarray:
        """(4, 2) corners of the footprint in the base frame [m], counter-clockwise."""
        c, s = math.cos(math.radians(self.yaw_deg)), math.sin(math.radians(self.yaw_deg))
        hx, hy = 0.5 * self.size_m[0], 0.5 * self.size_m[1]
        local = np.array([[hx, hy], [-hx, hy], [-hx, -hy], [hx, -hy]])
        rot = np.array([[c, -s], [s, c]])
        return local @ rot.T + np.asarray(self.centre_m[:2])

    def as_dict(self) -> dict:
        d = {"name": self.name, "centre_m": list(self.centre_m), "size_m": list(self.size_m)}
        if self.yaw_deg:
            d["yaw_deg"] = self.yaw_deg
        return d


@dataclass(frozen=True)
class Cylinder:
    """A cylinder with a vertical axis.

    Attributes:
        name: unique within a scene.
        centre_m: (x, y, z) of the centre in the base frame [m].
        radius_m, height_m: > 0 [m].
    """

    name: str
    centre_m: tuple[float, float, float]
    radius_m: float
    height_m: float

    def __post_init__(self):
        text(self.name, "name")
        object.__setattr__(self, "centre_m", _vec3(self.centre_m, f"{self.name}.centre_m"))
        for f in ("radius_m", "height_m"):
            v = number(getattr(self, f), f"{self.name}.{f}", lo=0.0, hi=100.0, unit="m")
            if v <= 0.0:
                raise InvalidInputError(f"{self.name}.{f}", f"degenerate solid: must be > 0 m, got {v:g}")
            object.__setattr__(self, f, v)

    kind = "cylinder"

    @property
    def z_range_m(self) -> tuple[float, float]:
        return (self.centre_m[2] - 0.5 * self.height_m, self.centre_m[2] + 0.5 * self.height_m)

    def as_dict(self) -> dict:
        return {"name": self.name, "centre_m": list(self.centre_m), "radius_m": self.radius_m,
                "height_m": self.height_m}


Solid = Box | Cylinder


# ----------------------------------------------------------------- exact overlap (interpenetration)
def _z_overlap(a: Solid, b: Solid) -> float:
    """Length of the common z interval [m] (negative: a gap)."""
    (a0, a1), (b0, b1) = a.z_range_m, b.z_range_m
    return min(a1, b1) - max(a0, b0)


def _rect_axes(box: Box) -> np.ndarray:
    t = math.radians(box.yaw_deg)
    return np.array([[math.cos(t), math.sin(t)], [-math.sin(t), math.cos(t)]])


def _rect_rect_overlap(a: Box, b: Box) -> float:
    """Smallest projection overlap over the 4 separating axes of two footprints [m] (> 0: they overlap)."""
    ca, cb = a.corners_xy(), b.corners_xy()
    depth = math.inf
    for axis in np.vstack([_rect_axes(a), _rect_axes(b)]):
        pa, pb = ca @ axis, cb @ axis
        depth = min(depth, min(pa.max(), pb.max()) - max(pa.min(), pb.min()))
    return depth


def _rect_disc_overlap(box: Box, cyl: Cylinder) -> float:
    rot = _rect_axes(box)
    local = rot @ (np.asarray(cyl.centre_m[:2]) - np.asarray(box.centre_m[:2]))
    half = 0.5 * np.asarray(box.size_m[:2])
    excess = np.abs(local) - half
    if (excess <= 0.0).all():                        # centre inside the footprint
        return cyl.radius_m - float(excess.max())    # >= radius: certainly overlapping
    return cyl.radius_m - float(np.hypot(*np.maximum(excess, 0.0)))


def overlap_depth(a: Solid, b: Solid) -> float:
    """How deep two solids interpenetrate [m]: > 0 overlap, <= 0 they touch or are apart.

    Exact for the sign: the minimum over the z overlap and the footprint overlap (SAT for two
    rectangles, rectangle-disc and disc-disc in closed form).
    """
    dz = _z_overlap(a, b)
    if isinstance(a, Cylinder) and isinstance(b, Box):
        a, b = b, a
    if isinstance(a, Box) and isinstance(b, Box):
        dxy = _rect_rect_overlap(a, b)
    elif isinstance(a, Box):
        dxy = _rect_disc_overlap(a, b)
    else:
        dxy = a.radius_m + b.radius_m - math.hypot(a.centre_m[0] - b.centre_m[0], a.centre_m[1] - b.centre_m[1])
    return min(dz, dxy)


# ------------------------------------------------------- overlap search without testing every pair
SWEEP_PAD_M = 1e-3
"""Padding of the bounding intervals in ``SolidIndex`` [m]: two solids whose footprints' bounding
intervals are farther apart than this cannot have ``overlap_depth > OVERLAP_TOL_M`` (their exact
depth is below -1 mm), so the search skips them; every other pair is decided by ``overlap_depth``."""

_ESTIMATE_SLACK_M = 1e-9
"""How far below ``OVERLAP_TOL_M`` a vectorized footprint depth may be and still go to the exact
test: rounding differs from ``overlap_depth`` by ~1e-12 m for coordinates within +-100 m."""


class SolidIndex:
    """The solids of a scene packed for the overlap search: sort and sweep on the footprints' x
    intervals, then y and z intervals and a vectorized footprint depth, and ``overlap_depth`` (the
    one exact test) on the few pairs that remain. The results are those of testing every pair."""

    def __init__(self, solids):
        self.solids = tuple(solids)
        n = len(self.solids)
        self.is_box = np.array([isinstance(s, Box) for s in self.solids], dtype=bool)
        self.z = np.array([s.z_range_m for s in self.solids], dtype=float).reshape(n, 2)
        self.centre = np.array([s.centre_m[:2] for s in self.solids], dtype=float).reshape(n, 2)
        self.radius = np.array([0.0 if b else s.radius_m for s, b in zip(self.solids, self.is_box)])
        self.corners = np.zeros((n, 4, 2))
        self.axes = np.tile(np.eye(2), (n, 1, 1))
        self.half = np.zeros((n, 2))
        square = np.array([[1.0, 1.0], [-1.0, 1.0], [-1.0, -1.0], [1.0, -1.0]])
        for k, s in enumerate(self.solids):
            if self.is_box[k]:
                self.corners[k], self.axes[k], self.half[k] = s.corners_xy(), _rect_axes(s), 0.5 * np.asarray(s.size_m[:2])
            else:
                self.corners[k] = self.centre[k] + s.radius_m * square
        self.lo, self.hi = self.corners.min(axis=1), self.corners.max(axis=1)

    def pairs(self):
        """(i, j, depth) of every two solids that interpenetrate (depth > OVERLAP_TOL_M), i < j, in
        the order of the loop over all pairs (i, then j)."""
        n = len(self.solids)
        order = np.argsort(self.lo[:, 0], kind="stable")
        ends = np.searchsorted(self.lo[order, 0], self.hi[order, 0] + SWEEP_PAD_M, side="right")
        counts = np.maximum(ends - np.arange(n) - 1, 0)
        first = np.repeat(np.arange(n), counts)
        second = first + 1 + np.arange(counts.sum()) - np.repeat(np.cumsum(counts) - counts, counts)
        a, b = order[first], order[second]
        i, j = np.minimum(a, b), np.maximum(a, b)
        keep = _candidates(self, i, self, j)
        i, j = i[keep], j[keep]
        for k in np.lexsort((j, i)):
            d = overlap_depth(self.solids[i[k]], self.solids[j[k]])
            if d > OVERLAP_TOL_M:
                yield int(i[k]), int(j[k]), d

    def hits(self, solid):
        """(k, depth) of every solid ``k`` that ``solid`` interpenetrates, in the solids' order
        (depth ``overlap_depth(solid, solids[k])``)."""
        n = len(self.solids)
        j = np.arange(n)
        keep = _candidates(SolidIndex((solid,)), np.zeros(n, dtype=int), self, j)
        for k in j[keep]:
            d = overlap_depth(solid, self.solids[k])
            if d > OVERLAP_TOL_M:
                yield int(k), d


def _candidates(p: SolidIndex, i, q: SolidIndex, j) -> np.ndarray:
    """Mask of the pairs (p[i], q[j]) that may overlap: y intervals within ``SWEEP_PAD_M`` (x: the
    sweep, or here too), the z overlap exactly as ``overlap_depth`` computes it, and a vectorized
    footprint depth above ``OVERLAP_TOL_M - _ESTIMATE_SLACK_M``."""
    near = ((p.lo[i] <= q.hi[j] + SWEEP_PAD_M) & (q.lo[j] <= p.hi[i] + SWEEP_PAD_M)).all(axis=1)
    dz = np.minimum(p.z[i, 1], q.z[j, 1]) - np.maximum(p.z[i, 0], q.z[j, 0])
    keep = near & (dz > OVERLAP_TOL_M)
    keep[keep] = _footprint_depths(p, i[keep], q, j[keep]) > OVERLAP_TOL_M - _ESTIMATE_SLACK_M
    return keep


def _footprint_depths(p: SolidIndex, i, q: SolidIndex, j) -> np.ndarray:
    """The footprint overlap of ``overlap_depth`` for many pairs at once (up to rounding) [m]."""
    out = np.empty(len(i))
    bi, bj = p.is_box[i], q.is_box[j]
    rr = bi & bj
    if rr.any():
        axes = np.concatenate([p.axes[i[rr]], q.axes[j[rr]]], axis=1)             # (m, 4 axes, 2)
        pa = np.einsum("mck,mak->mca", p.corners[i[rr]], axes)                    # (m, 4 corners, 4 axes)
        pb = np.einsum("mck,mak->mca", q.corners[j[rr]], axes)
        out[rr] = (np.minimum(pa.max(axis=1), pb.max(axis=1)) - np.maximum(pa.min(axis=1), pb.min(axis=1))).min(axis=1)
    for mask, (bp, bk), (cp, ck) in ((bi & ~bj, (p, i), (q, j)), (~bi & bj, (q, j), (p, i))):   # box, cylinder
        if mask.any():
            bk, ck = bk[mask], ck[mask]
            local = np.einsum("mak,mk->ma", bp.axes[bk], cp.centre[ck] - bp.centre[bk])
            excess = np.abs(local) - bp.half[bk]
            outside = np.hypot(*np.maximum(excess, 0.0).T)
            out[mask] = cp.radius[ck] - np.where((excess <= 0.0).all(axis=1), excess.max(axis=1), outside)
    cc = ~bi & ~bj
    if cc.any():
        d = p.centre[i[cc]] - q.centre[j[cc]]
        out[cc] = p.radius[i[cc]] + q.radius[j[cc]] - np.hypot(d[:, 0], d[:, 1])
    return out
