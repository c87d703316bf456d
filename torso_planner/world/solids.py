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
    def half_m(self) -> np.ndarray:
        """Half sizes (3,) [m]."""
        return 0.5 * np.asarray(self.size_m)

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


def point_rect_distance(point_xy, box: Box) -> float:
    """Distance of a point (2,) to the footprint of ``box`` (0 inside) [m]."""
    rot = _rect_axes(box)
    local = rot @ (np.asarray(point_xy, float) - np.asarray(box.centre_m[:2]))
    excess = np.maximum(np.abs(local) - 0.5 * np.asarray(box.size_m[:2]), 0.0)
    return float(np.hypot(*excess))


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
