"""A scene: obstacles, the object to pick and where it can be placed (docs/scenes.md §1).

A ``Scene`` is validated when it is built: no degenerate solid, no two solids interpenetrating
(touching is allowed), nothing below the floor, the object (and every place target) neither below
the floor nor inside an obstacle, names unique. Errors are ``InvalidInputError`` naming the solid
and the amount.
"""
from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass, field, replace

from torso_planner.errors import InvalidInputError, UnknownNameError
from torso_planner.validate import integer, number, text

from torso_planner.world.solids import OVERLAP_TOL_M, Box, Cylinder, Solid, SolidIndex, overlap_depth

DEFAULT_OBJECT_SIZE_M = (0.30, 0.20, 0.40)
"""The object's default size [m]: the payload box of ``torso_planner.model.collision_geometry`` (a 0.40 m tall
box grasped at its sides 0.20 m above the floor, the reach model's grasp height)."""

MAX_SOLIDS = 500
"""Most solids (boxes and cylinders) a scene may have: far above a real scene (the shipped ones have
at most 7, a cluttered room a few tens), low enough that validating it (well under a second at the
limit, measured) and the distance computations of planning stay bounded. More are refused before
they are built."""

MAX_PLACES = 100
"""Most place targets a scene may have (the shipped scenes have at most one); each is checked
against every solid."""


def _refuse_unknown(d: dict, known, where: str) -> None:
    if not isinstance(d, dict):
        raise InvalidInputError(where, f"expected a table, got {d!r}")
    extra = sorted(set(d) - set(known), key=str)
    if extra:
        raise InvalidInputError(where, f"unknown key(s) {', '.join(map(str, extra))}; known: {', '.join(known)}")


def _required(d: dict, key: str, where: str):
    if key not in d:
        raise InvalidInputError(f"{where}.{key}", "missing")
    return d[key]


class NoChoicesError(UnknownNameError):
    """An ``UnknownNameError`` when there is nothing to choose from: the message says why, instead of
    an empty list of choices."""

    def __init__(self, kind: str, name: str, why: str):
        InvalidInputError.__init__(self, kind, f"unknown {kind} {name!r}: {why}")
        self.kind, self.name, self.choices = kind, name, ()


@dataclass(frozen=True)
class PickObject:
    """The box the robot picks (its size is the payload box once it is held).

    Attributes:
        centre_m: (x, y, z) [m] in the base frame; size_m: full sizes [m] along its own axes;
        yaw_deg: the box turned about the vertical [deg] (0: along the base frame's axes).
    """

    centre_m: tuple[float, float, float]
    size_m: tuple[float, float, float] = DEFAULT_OBJECT_SIZE_M
    yaw_deg: float = 0.0

    def __post_init__(self):
        box = self.as_box()   # validates
        object.__setattr__(self, "centre_m", box.centre_m)
        object.__setattr__(self, "size_m", box.size_m)
        object.__setattr__(self, "yaw_deg", box.yaw_deg)

    def as_box(self, centre_m=None, name: str = "object") -> Box:
        return Box(name, self.centre_m if centre_m is None else centre_m, self.size_m, self.yaw_deg)

    def as_dict(self) -> dict:
        """The scene file's ``[object]`` table."""
        d = {"centre_m": list(self.centre_m), "size_m": list(self.size_m)}
        if self.yaw_deg:
            d["yaw_deg"] = self.yaw_deg
        return d

    @property
    def azimuth_rad(self) -> float:
        """Direction of the object from the q1 axis: the q1 that faces it [rad]."""
        return math.atan2(self.centre_m[1], self.centre_m[0])

    @property
    def distance_m(self) -> float:
        """Horizontal distance of the object's centre from the q1 (and hip) axis [m]."""
        return math.hypot(self.centre_m[0], self.centre_m[1])


@dataclass(frozen=True)
class PlaceTarget:
    """Where the object's centre goes when it is placed (name, centre (x, y, z) [m])."""

    name: str
    centre_m: tuple[float, float, float]

    def __post_init__(self):
        text(self.name, "place.name")
        object.__setattr__(self, "centre_m", Box(self.name, self.centre_m, (1.0, 1.0, 1.0)).centre_m)


@dataclass(frozen=True)
class Scene:
    """Obstacles in the base frame (the floor z = 0 always present), an optional object to pick and
    place targets, and the generator that produced it (``family``: name, seed, parameters; empty for
    a hand-written scene).
    """

    name: str
    solids: tuple[Solid, ...] = ()
    object: PickObject | None = None
    places: tuple[PlaceTarget, ...] = ()
    description: str = ""
    family: dict = field(default_factory=dict)

    def __post_init__(self):
        text(self.name, "scene.name")
        text(self.description, "scene.description")
        object.__setattr__(self, "solids", tuple(self.solids))
        object.__setattr__(self, "places", tuple(self.places))
        self._validate()

    # ---------------------------------------------------------------- validation
    def _validate(self) -> None:
        _check_counts(len(self.solids), len(self.places))
        names = [s.name for s in self.solids] + [p.name for p in self.places]
        uses = Counter(names)
        for n in names:
            if uses[n] > 1:
                raise InvalidInputError("scene", f"name {n!r} is used twice (solid and place names must be unique)")
        if "object" in names:
            raise InvalidInputError("scene", "the name 'object' is reserved for the object to pick")
        for s in self.solids:
            _above_floor(s, f"solid {s.name!r}")
        index = SolidIndex(self.solids)
        for i, j, d in index.pairs():         # the first pair of the loop over all pairs (i < j)
            raise InvalidInputError("scene", f"solids {self.solids[i].name!r} and {self.solids[j].name!r} overlap by "
                                             f"{d * 1e3:.1f} mm (solids may touch, not interpenetrate)")
        if self.object is not None:
            self._free(index, self.object.as_box(), "the object")
            for p in self.places:
                self._free(index, self.object.as_box(p.centre_m, p.name), f"the object at place target {p.name!r}")
        elif self.places:
            raise InvalidInputError("scene", "place targets need an [object] (its size decides what fits)")

    def _free(self, index: SolidIndex, box: Box, what: str) -> None:
        _above_floor(box, what)
        for k, d in index.hits(box):          # the first solid in the scene's order
            raise InvalidInputError("scene", f"{what} is inside obstacle {self.solids[k].name!r} (by {d * 1e3:.1f} mm)")

    # ----------------------------------------------------------------- access
    def solid(self, name: str) -> Solid:
        return _named(self.solids, name, "solid", f"scene {self.name!r} has no solids (only the floor)")

    def place(self, name: str) -> PlaceTarget:
        return _named(self.places, name, "place target", f"scene {self.name!r} has no place targets ([[place]] tables)")

    @property
    def boxes(self) -> tuple[Box, ...]:
        return tuple(s for s in self.solids if isinstance(s, Box))

    @property
    def cylinders(self) -> tuple[Cylinder, ...]:
        return tuple(s for s in self.solids if isinstance(s, Cylinder))

    # ------------------------------------------------------------ serialization
    def as_dict(self) -> dict:
        """The scene file's table (docs/scenes.md §1); ``from_dict(as_dict())`` gives the same scene."""
        d: dict = {"name": self.name}
        if self.description:
            d["description"] = self.description
        if self.boxes:
            d["box"] = [b.as_dict() for b in self.boxes]
        if self.cylinders:
            d["cylinder"] = [c.as_dict() for c in self.cylinders]
        if self.object is not None:
            d["object"] = self.object.as_dict()
        if self.places:
            d["place"] = [{"name": p.name, "centre_m": list(p.centre_m)} for p in self.places]
        if self.family:
            d["family"] = {"name": self.family["name"], "seed": self.family["seed"],
                           "params": dict(self.family.get("params", {}))}
        return d

    @classmethod
    def from_dict(cls, d) -> "Scene":
        """A scene from a scene file's table; unknown keys are refused by name at every level."""
        _refuse_unknown(d, ("name", "description", "box", "cylinder", "object", "place", "family"), "scene")
        tables = {kind: _array(d, kind) for kind in ("box", "cylinder", "place")}
        _check_counts(len(tables["box"]) + len(tables["cylinder"]), len(tables["place"]))   # before building them
        solids: list = []
        for kind, make, keys in (("box", _box, ("name", "centre_m", "size_m", "yaw_deg")),
                                 ("cylinder", _cylinder, ("name", "centre_m", "radius_m", "height_m"))):
            for i, item in enumerate(tables[kind]):
                where = f"{kind}[{i}]"
                _refuse_unknown(item, keys, where)
                solids.append(make(item, where))
        obj = None
        if "object" in d:
            o = d["object"]
            _refuse_unknown(o, ("centre_m", "size_m", "yaw_deg"), "object")
            obj = PickObject(_required(o, "centre_m", "object"), o.get("size_m", DEFAULT_OBJECT_SIZE_M),
                             o.get("yaw_deg", 0.0))
        places = []
        for i, p in enumerate(tables["place"]):
            _refuse_unknown(p, ("name", "centre_m"), f"place[{i}]")
            places.append(PlaceTarget(_required(p, "name", f"place[{i}]"), _required(p, "centre_m", f"place[{i}]")))
        family = _family_record(d["family"]) if "family" in d else {}
        return cls(name=_required(d, "name", "scene"), solids=tuple(solids), object=obj, places=tuple(places),
                   description=d.get("description", ""), family=family)


def _named(items, name: str, kind: str, why_none: str):
    """The item of ``items`` called ``name``, else UnknownNameError (NoChoicesError saying ``why_none``)."""
    for item in items:
        if item.name == name:
            return item
    if not items:
        raise NoChoicesError(kind, name, why_none)
    raise UnknownNameError(kind, name, [item.name for item in items])


def _array(d: dict, kind: str) -> list:
    items = d.get(kind, [])
    if not isinstance(items, list):
        raise InvalidInputError(kind, f"expected an array of tables ([[{kind}]]), got {items!r}")
    return items


def _check_counts(n_solids: int, n_places: int) -> None:
    if n_solids > MAX_SOLIDS:
        raise InvalidInputError("scene", f"{n_solids} solids (boxes and cylinders); at most {MAX_SOLIDS} are allowed "
                                "(MAX_SOLIDS in torso_planner.world.scene: a real scene has a few tens)")
    if n_places > MAX_PLACES:
        raise InvalidInputError("scene", f"{n_places} place targets; at most {MAX_PLACES} are allowed "
                                "(MAX_PLACES in torso_planner.world.scene)")


def _family_record(f) -> dict:
    """The ``[family]`` table's keys and types (a scene file's loader also runs the family's own
    parameter checks: ``world.families.check_record``)."""
    _refuse_unknown(f, ("name", "seed", "params"), "family")
    params = f.get("params", {})
    _refuse_unknown(params, params.keys() if isinstance(params, dict) else (), "family.params")
    family = {"name": text(_required(f, "name", "family"), "family.name"),
              "seed": integer(_required(f, "seed", "family"), "family.seed", lo=0),
              "params": {k: number(v, f"family.params.{k}") for k, v in params.items()}}
    return family


def _above_floor(s: Solid, what: str) -> None:
    z0 = s.z_range_m[0]
    if z0 < -OVERLAP_TOL_M:
        raise InvalidInputError("scene", f"{what} reaches {-z0 * 1e3:.1f} mm below the floor (z = 0)")


def _box(item: dict, where: str) -> Box:
    return Box(text(_required(item, "name", where), f"{where}.name"), _required(item, "centre_m", where),
               _required(item, "size_m", where), item.get("yaw_deg", 0.0))


def _cylinder(item: dict, where: str) -> Cylinder:
    return Cylinder(text(_required(item, "name", where), f"{where}.name"), _required(item, "centre_m", where),
                    _required(item, "radius_m", where), _required(item, "height_m", where))


def support_of(scene: Scene, box: Box) -> str:
    """The name of what ``box`` stands on: ``"floor"`` or a solid whose top is at its bottom and whose
    footprint overlaps its own; ``""`` when it stands on nothing."""
    z0 = box.z_range_m[0]
    if abs(z0) <= OVERLAP_TOL_M:
        return "floor"
    for s in scene.solids:
        if abs(s.z_range_m[1] - z0) <= OVERLAP_TOL_M:
            lifted = replace(box, centre_m=(box.centre_m[0], box.centre_m[1], box.centre_m[2] - 0.01))
            if overlap_depth(lifted, s) > OVERLAP_TOL_M:
                return s.name
    return ""
