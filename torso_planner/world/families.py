"""Scene families: seeded generators with parameters (docs/scenes.md §3), and the shipped scenes.

A family is a function ``(seed, **params) -> Scene`` (in the spirit of MotionBenchMaker's problem
families): the parameters are the scene's shape (table height, shelf height, bin size) and the
object position noise; the seed draws the noise. Every generated scene records its family, seed
and parameters in its ``[family]`` table, and ``write_family`` writes the scenes out as files, so
a run can be replayed from the files alone.

The shipped scenes (``scene/scenes/*.toml``) are the families at their default parameters with no
noise; ``tests/test_scene_files.py`` checks that the shipped files are exactly that.

Geometry assumptions (base frame, metres; docs/scenes.md §3): the object is the default
0.30 x 0.20 x 0.40 m box, its 0.30 m depth along the direction from the robot (so an object at the
robot's side is 0.20 x 0.30 m in x, y, like the payload box the torso holds there); the robot's
mobile base is the box ``BASE`` (present in every family but ``open-floor``).

Every family but ``open-floor`` is built so that the straight TCP segment is blocked in at least
half of the planned motion phases (docs/scenes.md §3 says which phase and by what).
"""
from __future__ import annotations

import inspect

import numpy as np

from torso_planner.errors import InvalidInputError, UnknownNameError
from torso_planner.validate import integer, number

from torso_planner.world.scene import DEFAULT_OBJECT_SIZE_M, PickObject, PlaceTarget, Scene
from torso_planner.world.solids import Box

BASE = Box("mobile-base", (-0.125, 0.0, 0.325), (0.65, 0.70, 0.55))
"""The robot's mobile base as one box: x in [-0.45, 0.20], y in [-0.35, 0.35], z in [0.05, 0.60] m.
An assumption sized from the reach model (docs/model.md §3: torso base about 0.69 m above the floor;
the q1 drive housing between 0.60 m and the hip axis turns with the torso and is not an obstacle)."""

BASE_HALF_WIDTH_M = 0.35
"""Half the width of ``BASE`` along y [m]: its sides are at y = +-0.35 m."""

SIDE_GAP_MIN_M = 0.03
"""Smallest gap between an object beside the base and the base's side [m] (> the 20 mm clearance
with which the payload lifts off, docs/scenes.md §6)."""

SIDE_OBJECT_DISTANCE_M = 0.55
"""Default distance of an object beside the base from the q1 axis [m]: its near face 0.05 m from the
base's side (0.03 m with +-0.02 m noise). Reach bounds it: a 12.5 kg lift (``torso lift``) succeeds
at 0.57 m and fails at 0.58 m (the lift-off leaves the load case's workspace), measured."""

UNDER_TABLE_MIN_GAP_M = 0.08
"""Smallest gap between the object's top and the underside of the table top [m]: the certified
lift-off rises 35 mm and the lifted pose needs the 25 mm state clearance (20 mm + 5 mm,
docs/scenes.md §6), so at 60 mm (table_height_m 0.50) the lift starts in collision; 20 mm more
leave room to draw the box out (measured: at 65-80 mm every lift planned, 0.05-0.36 s each against
0.01-0.08 s at the default 0.55 m, on a shared machine)."""

OBJECT_DISTANCE_M = 0.55
"""Default object distance from the q1 axis [m] (inside the 10 kg reach band 0.25-0.75 m of docs/model.md §3)."""

_HALF_OBJ = tuple(0.5 * s for s in DEFAULT_OBJECT_SIZE_M)


def _noise(seed: int, noise_m: float) -> np.ndarray:
    """(dx, dy) uniform in [-noise, noise]^2 [m], drawn from ``seed``."""
    return np.random.default_rng(seed).uniform(-noise_m, noise_m, size=2) if noise_m > 0.0 else np.zeros(2)


def _object(seed: int, noise_m: float, x: float = OBJECT_DISTANCE_M, y: float = 0.0) -> PickObject:
    dx, dy = _noise(seed, noise_m)
    return PickObject((round(x + dx, 6), round(y + dy, 6), _HALF_OBJ[2]))


def _side_object(seed: int, noise_m: float, side: float, distance_m: float) -> PickObject:
    """The object on the floor beside the base (``side`` +1: left, azimuth +90 deg; -1: right), its
    0.30 m depth along y (towards the robot), its centre ``distance_m`` from the q1 axis."""
    dx, dy = _noise(seed, noise_m)
    size = (DEFAULT_OBJECT_SIZE_M[1], DEFAULT_OBJECT_SIZE_M[0], DEFAULT_OBJECT_SIZE_M[2])
    return PickObject((round(dx, 6), round(side * distance_m + dy, 6), _HALF_OBJ[2]), size)


def _check_beside_base(distance_m: float, noise_m: float) -> None:
    """Refuse an object (0.30 m deep, with noise) that would touch the base's side or leave reach."""
    gap = distance_m - 0.5 * DEFAULT_OBJECT_SIZE_M[0] - noise_m - BASE_HALF_WIDTH_M
    if gap < SIDE_GAP_MIN_M - 1e-9:
        raise InvalidInputError("object_distance_m", f"{distance_m:g} m with object_noise_m {noise_m:g} m leaves "
                                f"{gap * 1e3:.0f} mm between the object and the base's side (y = "
                                f"{BASE_HALF_WIDTH_M:g} m); at least {SIDE_GAP_MIN_M * 1e3:.0f} mm are needed "
                                "(the payload lifts off with a 20 mm clearance)")
    if distance_m + noise_m > 0.75:
        raise InvalidInputError("object_distance_m", f"{distance_m:g} m (+ {noise_m:g} m noise) is beyond the "
                                "0.75 m reach band of docs/model.md §3")


def _table(prefix: str, x0: float, x1: float, y0: float, y1: float, top_m: float, *, thick: float = 0.04,
           leg: float = 0.05) -> list[Box]:
    """A table: a top whose upper surface is at ``top_m`` and four legs under its corners."""
    z_top = top_m - 0.5 * thick
    legs_h = top_m - thick
    out = [_b(f"{prefix}-top", (0.5 * (x0 + x1), 0.5 * (y0 + y1), z_top), (x1 - x0, y1 - y0, thick))]
    for i, (lx, ly) in enumerate([(x0 + leg / 2, y0 + leg / 2), (x1 - leg / 2, y0 + leg / 2),
                                  (x0 + leg / 2, y1 - leg / 2), (x1 - leg / 2, y1 - leg / 2)]):
        out.append(_b(f"{prefix}-leg{i + 1}", (lx, ly, 0.5 * legs_h), (leg, leg, legs_h)))
    return out


def _b(name: str, centre, size) -> Box:
    """A box with its numbers rounded to 1 nm (so the written files read like the code)."""
    return Box(name, tuple(round(float(v), 9) for v in centre), tuple(round(float(v), 9) for v in size))


def _family(name, seed, params) -> dict:
    return {"name": name, "seed": seed, "params": dict(params)}


# --------------------------------------------------------------------------- families
def open_floor(seed: int = 0, *, object_noise_m: float = 0.0) -> Scene:
    """Only the floor; the object on it in front of the robot."""
    p = {"object_noise_m": object_noise_m}
    return Scene("open-floor", (), _object(seed, object_noise_m), description="the floor only; the object on it",
                 family=_family("open-floor", seed, p))


def mobile_base(seed: int = 0, *, object_distance_m: float = SIDE_OBJECT_DISTANCE_M,
                object_noise_m: float = 0.0) -> Scene:
    """The object on the floor beside the robot's mobile base, at its left (azimuth 90 deg): the robot
    drove up alongside it (past a wall, a row of boxes) and cannot get closer than its own base. The
    box is taller (0.40 m) than the gap to the base's top is wide, and the arms bring it in over the
    base as the torso rises, so the straight lift would sweep it through the base's top edge: it
    must rise first, then come in (the lift's straight segment is blocked; the approach is not)."""
    p = {"object_distance_m": object_distance_m, "object_noise_m": object_noise_m}
    _check_beside_base(object_distance_m, object_noise_m)
    return Scene("mobile-base", (BASE,), _side_object(seed, object_noise_m, +1.0, object_distance_m),
                 description="the object on the floor beside the mobile base (left): lift it in over the base",
                 family=_family("mobile-base", seed, p))


def under_table(seed: int = 0, *, table_height_m: float = 0.55, object_noise_m: float = 0.0) -> Scene:
    """The object on the floor partly under a table whose front edge is at x = 0.60 m (its front 0.11 m
    under the top): draw it out from under the top, then lift it."""
    p = {"table_height_m": table_height_m, "object_noise_m": object_noise_m}
    gap = table_height_m - 0.04 - DEFAULT_OBJECT_SIZE_M[2]
    if gap < UNDER_TABLE_MIN_GAP_M - 1e-9:
        raise InvalidInputError("table_height_m", f"{table_height_m:g} m leaves no room: {gap * 1e3:.0f} mm between "
                                f"the {DEFAULT_OBJECT_SIZE_M[2]:g} m tall object and the underside of the 0.04 m "
                                f"top, at least {UNDER_TABLE_MIN_GAP_M * 1e3:.0f} mm are needed (table_height_m >= "
                                f"{DEFAULT_OBJECT_SIZE_M[2] + 0.04 + UNDER_TABLE_MIN_GAP_M:g} m)")
    solids = [BASE] + _table("table", 0.60, 1.30, -0.50, 0.50, table_height_m)
    return Scene("under-table", tuple(solids), _object(seed, object_noise_m, x=0.56),
                 description="the object on the floor under a table: reach under the top, lift it out",
                 family=_family("under-table", seed, p))


def in_bin(seed: int = 0, *, bin_size_m: float = 0.45, bin_wall_height_m: float = 0.45,
           object_noise_m: float = 0.0) -> Scene:
    """The object in an open bin on the floor (inner length ``bin_size_m`` along x, 0.10 m narrower
    along y; 0.02 m walls of height ``bin_wall_height_m``)."""
    p = {"bin_size_m": bin_size_m, "bin_wall_height_m": bin_wall_height_m, "object_noise_m": object_noise_m}
    lx, ly, t, h = bin_size_m, bin_size_m - 0.10, 0.02, bin_wall_height_m
    if ly <= DEFAULT_OBJECT_SIZE_M[1] or lx <= DEFAULT_OBJECT_SIZE_M[0]:
        raise InvalidInputError("bin_size_m", f"{bin_size_m:g} m: the {DEFAULT_OBJECT_SIZE_M[0]:g} x "
                                f"{DEFAULT_OBJECT_SIZE_M[1]:g} m object does not fit (inner {lx:g} x {ly:g} m)")
    if h <= 0.0:
        raise InvalidInputError("bin_wall_height_m", f"must be > 0 m, got {h:g}")
    cx = OBJECT_DISTANCE_M
    walls = [_b("bin-front", (cx + lx / 2 + t / 2, 0.0, h / 2), (t, ly + 2 * t, h)),
             _b("bin-back", (cx - lx / 2 - t / 2, 0.0, h / 2), (t, ly + 2 * t, h)),
             _b("bin-left", (cx, ly / 2 + t / 2, h / 2), (lx, t, h)),
             _b("bin-right", (cx, -ly / 2 - t / 2, h / 2), (lx, t, h))]
    slack = min(lx - DEFAULT_OBJECT_SIZE_M[0], ly - DEFAULT_OBJECT_SIZE_M[1]) / 2 - 0.005
    noise = min(object_noise_m, max(slack, 0.0))        # the object stays inside the bin
    return Scene("in-bin", (BASE, *walls), _object(seed, noise, x=cx),
                 description="the object in an open bin on the floor: lift it out over the walls",
                 family=_family("in-bin", seed, p))


def place_table(seed: int = 0, *, table_height_m: float = 0.70, neighbour_height_m: float = 0.30,
                object_distance_m: float = SIDE_OBJECT_DISTANCE_M, object_noise_m: float = 0.0) -> Scene:
    """Tidy a box from the floor onto a table: the object on the floor beside the base at the right
    (azimuth -90 deg, as in ``mobile_base``), the table at the left (azimuth 90 deg, 0.70 x 0.60 m top
    from y = 0.45 m) with another box already standing on it, 0.06 m in front of the place target
    (``neighbour_height_m`` tall, 0.18 x 0.25 m). The lift must rise before it comes in over the
    base; the carry turns the torso by 180 deg through the front, so its straight segment sweeps
    the payload through the neighbour box: it must come in over it or from behind it."""
    p = {"table_height_m": table_height_m, "neighbour_height_m": neighbour_height_m,
         "object_distance_m": object_distance_m, "object_noise_m": object_noise_m}
    _check_beside_base(object_distance_m, object_noise_m)
    if table_height_m < 0.45:
        raise InvalidInputError("table_height_m", f"must be >= 0.45 m (the target's reach and the legs), "
                                f"got {table_height_m:g}")
    if neighbour_height_m <= 0.0:
        raise InvalidInputError("neighbour_height_m", f"must be > 0 m, got {neighbour_height_m:g}")
    h = neighbour_height_m
    solids = [BASE] + _table("table", -0.35, 0.35, 0.45, 1.05, table_height_m)
    solids.append(_b("box-on-table", (0.25, 0.625, table_height_m + h / 2), (0.18, 0.25, h)))
    place = PlaceTarget("on-table", (0.0, 0.60, round(table_height_m + _HALF_OBJ[2], 6)))
    return Scene("place-table", tuple(solids), _side_object(seed, object_noise_m, -1.0, object_distance_m), (place,),
                 description="pick from the floor beside the base (right), place on a table at the left next to "
                             "a box standing on it",
                 family=_family("place-table", seed, p))


def place_shelf(seed: int = 0, *, shelf_height_m: float = 1.00, compartment_width_m: float = 0.60,
                compartment_height_m: float = 0.50, object_distance_m: float = SIDE_OBJECT_DISTANCE_M,
                object_noise_m: float = 0.0) -> Scene:
    """Put a box from the floor into a shelf compartment: the object on the floor beside the base at
    the right (as in ``place_table``), the shelf at the left (azimuth 90 deg, 0.40 m deep from
    y = 0.45 m): a board at ``shelf_height_m`` (upper surface), the next board
    ``compartment_height_m`` above it, side panels ``compartment_width_m`` apart (inner sizes; boards
    and panels 0.03 m). The box (0.20 m wide, 0.40 m tall there) must enter the compartment level and
    straight from the front; the carry's straight segment (a 180 deg turn through the front) sweeps it
    into the side panel, and the lift's into the base's top edge."""
    p = {"shelf_height_m": shelf_height_m, "compartment_width_m": compartment_width_m,
         "compartment_height_m": compartment_height_m, "object_distance_m": object_distance_m,
         "object_noise_m": object_noise_m}
    _check_beside_base(object_distance_m, object_noise_m)
    y0, y1, t = 0.45, 0.85, 0.03
    if shelf_height_m < 0.2:
        raise InvalidInputError("shelf_height_m", f"must be >= 0.2 m, got {shelf_height_m:g}")
    w_obj, h_obj = DEFAULT_OBJECT_SIZE_M[1], DEFAULT_OBJECT_SIZE_M[2]
    if compartment_width_m < w_obj + 0.10:
        raise InvalidInputError("compartment_width_m", f"{compartment_width_m:g} m: the {w_obj:g} m wide object "
                                f"needs at least {w_obj + 0.10:g} m (0.05 m each side for the 20 mm clearance)")
    if compartment_height_m < h_obj + 0.09:
        raise InvalidInputError("compartment_height_m", f"{compartment_height_m:g} m: the {h_obj:g} m tall object "
                                f"needs at least {h_obj + 0.09:g} m (35 mm set-down, 25 mm clearance and 30 mm)")
    top = shelf_height_m + compartment_height_m
    x1 = 0.5 * compartment_width_m
    cy, dy = 0.5 * (y0 + y1), y1 - y0
    solids = [BASE,
              _b("shelf-board", (0.0, cy, shelf_height_m - t / 2), (2 * x1, dy, t)),
              _b("shelf-top-board", (0.0, cy, top + t / 2), (2 * x1, dy, t)),
              _b("shelf-left", (-x1 - t / 2, cy, (top + t) / 2), (t, dy, top + t)),
              _b("shelf-right", (x1 + t / 2, cy, (top + t) / 2), (t, dy, top + t))]
    place = PlaceTarget("on-shelf", (0.0, 0.60, round(shelf_height_m + _HALF_OBJ[2], 6)))
    return Scene("place-shelf", tuple(solids), _side_object(seed, object_noise_m, -1.0, object_distance_m), (place,),
                 description="pick from the floor beside the base (right), place in a shelf compartment at the left",
                 family=_family("place-shelf", seed, p))


FAMILIES = {"open-floor": open_floor, "mobile-base": mobile_base, "under-table": under_table,
            "in-bin": in_bin, "place-table": place_table, "place-shelf": place_shelf}
"""Generators by name; each takes ``(seed, **params)`` with the keyword parameters of its signature."""


def family_params(name: str) -> dict:
    """{parameter: default} of a family."""
    gen = _gen(name)
    return {k: v.default for k, v in inspect.signature(gen).parameters.items() if v.kind is v.KEYWORD_ONLY}


def _gen(name: str):
    if name not in FAMILIES:
        raise UnknownNameError("scene family", name, FAMILIES)
    return FAMILIES[name]


def generate(name: str, seed: int = 0, **params) -> Scene:
    """One scene of family ``name``; unknown parameters are refused by name, values must be numbers [m]."""
    known = family_params(name)
    extra = sorted(set(params) - set(known))
    if extra:
        raise InvalidInputError("params", f"unknown parameter(s) {', '.join(extra)} of family {name!r}; "
                                f"known: {', '.join(known)}")
    s = integer(seed, "seed", lo=0)
    vals = {k: number(v, k, lo=0.0, hi=5.0, unit="m") for k, v in params.items()}
    return _gen(name)(s, **vals)


def check_params(name: str, params: dict, *, seed: int = 0, where: str = "params") -> None:
    """Refuse what ``generate(name, seed, **params)`` refuses (unknown names, ranges, each family's
    own checks: the generator is run once), naming a parameter ``<where>.<key>`` (``--param <key>``
    when ``where`` is a flag); the scene file's ``[family]`` record and ``torso scene family`` use it."""
    try:
        generate(name, seed, **params)
    except UnknownNameError:
        raise
    except InvalidInputError as exc:
        sep = " " if where.startswith("--") else "."
        if exc.argument in family_params(name):
            raise InvalidInputError(f"{where}{sep}{exc.argument}", exc.detail) from None
        if exc.argument == "params":
            raise InvalidInputError(where, exc.detail) from None
        raise InvalidInputError(where, f"family {name!r} (seed {seed}) builds no valid scene with {params}: "
                                f"{exc}") from None


def check_record(family: dict) -> None:
    """A scene's ``[family]`` record (name, seed, params) through the family's own checks (those of
    ``torso scene family``: the generator runs once); errors name the record's keys."""
    try:
        check_params(family["name"], family["params"], seed=family["seed"], where="family.params")
    except UnknownNameError as exc:
        raise InvalidInputError("family.name", exc.detail) from None


def replay(scene: Scene) -> Scene:
    """Regenerate a scene from its ``[family]`` record (equal to ``scene`` if nothing was edited)."""
    if not scene.family:
        raise InvalidInputError("scene", f"scene {scene.name!r} has no [family] record to replay")
    return generate(scene.family["name"], scene.family["seed"], **scene.family["params"])


def shipped_scenes() -> dict[str, Scene]:
    """The shipped scenes: every family at its defaults, seed 0, no noise."""
    return {name: gen(0) for name, gen in FAMILIES.items()}
