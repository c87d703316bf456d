"""Robot description files (TOML): the schema, and reading a file's table into a ``Torso``'s fields (docs/robot-file.md).

A robot file is the one source of the numbers of a robot: geometry, joint ranges (with the coupled
bounds of q2 + q3), the coupling, motor torque and joint speed limits, the lumped upper body's mass
and inertia, the arms' reach model, the standing pose and optionally the collision geometry. The
shipped presets are such files (``feasibility/robots/*.toml``, package data); a file may
``extends`` another (a shipped name or a path relative to it) and override some of its keys.

Reading is strict: every table and key is known (an unknown one is refused by name, with the known
ones listed), every required key is present, every value is typed and finite. Angles are degrees
in the file and radians in the ``Torso``; writing picks the shortest decimal that reads back to the
same radian value, so file -> Torso -> file -> Torso is exact (``robot_file``).

This module knows no ``Torso``: it turns a table into the keyword arguments of one
(``torso_fields``); ``Torso.from_dict`` builds it, ``robot_file`` loads and writes files.
"""
from __future__ import annotations

import math
import tomllib
from pathlib import Path

from torso_planner.errors import InvalidInputError, TorsoError
from torso_planner.model.reach import ReachModel
from torso_planner.model.shipped import shipped_names, shipped_path
from torso_planner.model.collision_geometry import CollisionGeometry
from torso_planner.model.constants import GRAVITY_M_S2

SCHEMA_VERSION = 1
"""The ``schema`` number this reader understands."""
MAX_EXTENDS_DEPTH = 8
"""Longest chain of ``extends`` followed."""

SCHEMA = {
    "": {"schema": "required", "name": "required", "description": "optional", "extends": "optional"},
    "geometry": {"l2_m": "required", "l3_m": "required"},
    "joints": {"q1_range_deg": "required", "q2_range_deg": "required", "q3_range_deg": "required",
               "q23_range_deg": "required", "speed_limits_deg_s": "required"},
    "coupling": {"passive_joint": "required", "q4_coefficients": "required"},
    "actuators": {"tau2_limits_nm": "required", "tau3_limits_nm": "required"},
    "mass": {"upper_body_weight_n": "one of", "upper_body_mass_kg": "one of", "upper_body_izz_kgm2": "required"},
    "reach": {k: "required" for k in ReachModel.__dataclass_fields__},
    "stand": {"q_deg": "required"},
    "collision": None,      # its keys are CollisionGeometry's (torso_planner.model.collision_geometry)
}
"""Tables and keys of a robot file; the tables geometry, joints, coupling, actuators, mass are required."""
REQUIRED_TABLES = ("geometry", "joints", "coupling", "actuators", "mass")
OPTIONAL_TABLES = ("reach", "stand", "collision")
COUPLING = ("q4", (-1.0, -1.0))
"""The one coupling of this model: q4 = -(q2 + q3) (eq. 1, the chest stays upright)."""
MAX_LENGTH_M = 10.0
MIN_LENGTH_M = 1e-3
"""Shortest link length l2, l3 a robot file may give [m] (1 mm: below it the kinematics degenerate)."""
MIN_UPPER_BODY_MASS_KG = 1.0
"""Lightest lumped upper body [kg]: a massless chest has no dynamics (and MuJoCo refuses it)."""
MAX_NAME_CHARS = 200
"""Longest robot name [characters]."""
MAX_TORQUE_NM = 1e6
MAX_SPEED_DEG_S = 1e5
MAX_MASS_KG = 1e5


class RobotFileError(InvalidInputError):
    """A robot description that cannot be used; ``argument`` is ``"<file>: <table>.<key>"``."""

    def __init__(self, where: str, key: str, detail: str):
        self.where = where
        self.key = key
        super().__init__(f"{where}: {key}" if key else where, detail)


# ---------------------------------------------------------------- typed values
def _num(v, where, key, *, lo=None, hi=None, positive=False, unit=""):
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise RobotFileError(where, key, f"expected a number [{unit}], got {show(v)}")
    x = float(v)
    if not math.isfinite(x):
        raise RobotFileError(where, key, f"must be finite, got {x!r}")
    if positive and x <= 0.0:
        raise RobotFileError(where, key, f"must be > 0 {unit}, got {x:g}")
    if lo is not None and x < lo or hi is not None and x > hi:
        raise RobotFileError(where, key, f"must be in [{lo:g}, {hi:g}] {unit}, got {x:g}")
    return x


def _pair(v, where, key, *, unit, lo=None, hi=None, lo_below_hi=True):
    if not isinstance(v, list) or len(v) != 2:
        raise RobotFileError(where, key, f"expected [lo, hi] [{unit}], got {show(v)}")
    a, b = (_num(x, where, key, lo=lo, hi=hi, unit=unit) for x in v)
    if lo_below_hi and not a < b:
        raise RobotFileError(where, key, f"lower bound {a:g} must be below the upper bound {b:g} {unit}")
    return a, b


def check_name(name, where: str, key: str = "name") -> str:
    """``name`` when it is a usable robot name, else a RobotFileError naming ``key``: one line of printable
    text (no control, format or separator characters but the space; no newline), no space at either
    end, at most MAX_NAME_CHARS characters. Every such name reads back exactly from the TOML, URDF
    and coupling files this package writes."""
    if not isinstance(name, str) or not name.strip():
        raise RobotFileError(where, key, f"expected a non-empty string, got {show(name)}")
    if len(name) > MAX_NAME_CHARS:
        raise RobotFileError(where, key, f"is {len(name)} characters long, at most {MAX_NAME_CHARS} are allowed: "
                             f"{show(name)}")
    bad = next((i for i, ch in enumerate(name) if not ch.isprintable()), None)
    if bad is not None:
        raise RobotFileError(where, key, f"has the non-printable character U+{ord(name[bad]):04X} at position {bad}: "
                             f"a robot name is one line of printable text, got {show(name)}")
    if name != name.strip():
        raise RobotFileError(where, key, f"must not begin or end with a space, got {show(name)}")
    return name


def show(v) -> str:
    t = repr(v)
    return t if len(t) <= 60 else t[:57] + "..."


def check_keys(table: dict, name: str, where: str) -> None:
    known = SCHEMA[name]
    if known is None:
        return
    label = "top level" if name == "" else f"[{name}]"
    prefix = "" if name == "" else f"{name}."
    extra = sorted(k for k in table if k not in known and not (name == "" and k in SCHEMA))
    if extra:
        raise RobotFileError(where, prefix + extra[0], f"unknown key in {label}; known: {', '.join(known)}")
    for k, how in known.items():
        if how == "required" and k not in table:
            raise RobotFileError(where, prefix + k, f"missing key in {label}")
    ones = [k for k, how in known.items() if how == "one of"]
    given = [k for k in ones if k in table]
    if ones and len(given) != 1:
        what = "missing" if not given else "give only one of them"
        raise RobotFileError(where, prefix + (given[-1] if given else ones[0]),
                             f"{what}: [{name}] needs exactly one of {', '.join(ones)}")


# ---------------------------------------------------------------- reading
def _merge(base: dict, over: dict) -> dict:
    """``over`` on top of ``base``: tables merge key by key, anything else is replaced."""
    out = dict(base)
    for k, v in over.items():
        out[k] = _merge(out[k], v) if isinstance(v, dict) and isinstance(out.get(k), dict) else v
    return out


def read_toml(path: Path) -> dict:
    try:
        text = path.read_text(encoding="utf-8-sig")
    except UnicodeDecodeError:
        raise RobotFileError(str(path), "", "is not a text file (not UTF-8): expected a TOML robot file") from None
    except OSError as exc:
        raise RobotFileError(str(path), "", f"cannot read the robot file: {exc.strerror or exc}") from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise RobotFileError(str(path), "", f"not valid TOML: {exc}") from None
    except RecursionError:
        raise RobotFileError(str(path), "", "not valid TOML: arrays or inline tables nested too deeply for "
                             "the TOML reader (a robot file nests at most one level)") from None


def _resolved_table(path: Path, depth: int = 0, seen=()) -> dict:
    """The file's table with its ``extends`` chain merged in (the file's own keys win)."""
    d = read_toml(path)
    ext = d.get("extends")
    if ext is None:
        return d
    where = str(path)
    if not isinstance(ext, str) or not ext:
        raise RobotFileError(where, "extends", f"expected a robot name or a file path, got {show(ext)}")
    if depth >= MAX_EXTENDS_DEPTH:
        raise RobotFileError(where, "extends", f"more than {MAX_EXTENDS_DEPTH} levels of 'extends'")
    base_path = shipped_path(ext)
    if base_path is None or (base_path.resolve() == path.resolve()):
        base_path = (path.parent / ext)
        if not base_path.is_file():
            raise RobotFileError(where, "extends", f"{ext!r} is neither a shipped robot "
                                 f"({', '.join(shipped_names())}) nor a file next to this one")
    if base_path.resolve() in seen:
        raise RobotFileError(where, "extends", f"{ext!r} extends itself (a cycle)")
    base = _resolved_table(base_path, depth + 1, seen + (path.resolve(),))
    base.pop("description", None)
    merged = _merge(base, d)
    merged.pop("extends")
    return merged


def torso_fields(d: dict, where: str = "robot") -> dict:
    """The keyword arguments of a ``Torso`` from the table of a robot file (no ``extends``). ``where``
    names the source in errors; ``Torso(**fields)`` may still refuse them (``field_error``)."""
    if not isinstance(d, dict):
        raise RobotFileError(where, "", f"expected a table of robot description keys, got {show(d)}")
    if "extends" in d:
        raise RobotFileError(where, "extends", "is only allowed in a file (resolve it with load_robot)")
    check_keys(d, "", where)
    schema = d["schema"]
    if isinstance(schema, bool) or schema != SCHEMA_VERSION:
        raise RobotFileError(where, "schema", f"this reader understands schema {SCHEMA_VERSION}, got {show(schema)}")
    for t in REQUIRED_TABLES:
        if t not in d:
            raise RobotFileError(where, f"[{t}]", "missing table")
    for t in REQUIRED_TABLES + OPTIONAL_TABLES:
        if t in d and not isinstance(d[t], dict):
            raise RobotFileError(where, t, f"expected a table, got {show(d[t])}")
        if t in d:
            check_keys(d[t], t, where)
    name, desc = check_name(d["name"], where), d.get("description", "")
    if not isinstance(desc, str):
        raise RobotFileError(where, "description", f"expected a string, got {show(desc)}")

    g, j, c, a, m = (d[t] for t in REQUIRED_TABLES)
    l2, l3 = (_length(g[k], where, f"geometry.{k}") for k in ("l2_m", "l3_m"))
    rng = {k: _pair(j[k], where, f"joints.{k}", unit="deg", lo=-720.0, hi=720.0)
           for k in ("q1_range_deg", "q2_range_deg", "q3_range_deg", "q23_range_deg")}
    sp = j["speed_limits_deg_s"]
    if not isinstance(sp, list) or len(sp) != 3:
        raise RobotFileError(where, "joints.speed_limits_deg_s", f"expected [q1, q2, q3] [deg/s], got {show(sp)}")
    speeds = tuple(_num(v, where, "joints.speed_limits_deg_s", positive=True, lo=0.0, hi=MAX_SPEED_DEG_S,
                        unit="deg/s") for v in sp)
    if c["passive_joint"] != COUPLING[0]:
        raise RobotFileError(where, "coupling.passive_joint", f"only the passive joint 'q4' is supported, "
                             f"got {show(c['passive_joint'])}")
    coeff = c["q4_coefficients"]
    if not isinstance(coeff, list) or len(coeff) != 2 or any(isinstance(v, bool) or v != -1 for v in coeff):
        raise RobotFileError(where, "coupling.q4_coefficients", "only the coupling q4 = -(q2 + q3) (the chest "
                             f"stays upright, coefficients [-1.0, -1.0]) is supported, got {show(coeff)}")
    taus = []
    for k in ("tau2_limits_nm", "tau3_limits_nm"):
        lo, hi = _pair(a[k], where, f"actuators.{k}", unit="N m", lo=-MAX_TORQUE_NM, hi=MAX_TORQUE_NM)
        if not lo < 0.0 < hi:
            raise RobotFileError(where, f"actuators.{k}", f"must hold lo < 0 < hi (a motor that can hold "
                                 f"the torso both ways), got [{lo:g}, {hi:g}] N m")
        taus.append((lo, hi))
    mass = _upper_body_mass(m, where)
    izz = _num(m["upper_body_izz_kgm2"], where, "mass.upper_body_izz_kgm2", lo=0.0, hi=1e5, unit="kg m^2")
    reach = None
    if "reach" in d:
        reach = ReachModel.from_dict(d["reach"], f"{where}: reach")
    stand = None
    if "stand" in d:
        q = d["stand"]["q_deg"]
        if not isinstance(q, list) or len(q) != 2:
            raise RobotFileError(where, "stand.q_deg", f"expected [q2, q3] [deg], got {show(q)}")
        stand = tuple(_num(v, where, "stand.q_deg", lo=-360.0, hi=360.0, unit="deg") for v in q)
    collision = _collision_from(d["collision"], where) if "collision" in d else None
    if collision is not None:
        _check_payload(collision, l2, l3, stand, where)
    r = math.radians
    return dict(name=name, l2_m=l2, l3_m=l3,
                q1_range_rad=tuple(map(r, rng["q1_range_deg"])), q2_range_rad=tuple(map(r, rng["q2_range_deg"])),
                q3_range_rad=tuple(map(r, rng["q3_range_deg"])),
                q23_range_rad=tuple(map(r, rng["q23_range_deg"])), tau_limits_nm=tuple(taus),
                speed_limits_rad_s=tuple(map(r, speeds)), upper_body_mass_kg=mass, upper_body_izz_kgm2=izz,
                reach=reach, stand_q_deg=stand, collision=collision, description=desc)


def _length(v, where, key) -> float:
    x = _num(v, where, key, positive=True, lo=0.0, hi=MAX_LENGTH_M, unit="m")
    if x < MIN_LENGTH_M:
        raise RobotFileError(where, key, f"must be at least {MIN_LENGTH_M:g} m (1 mm), got {x:g} m")
    return x


def _upper_body_mass(m: dict, where: str) -> float:
    """The upper body's mass [kg] from [mass] (weight in N or mass in kg), at least MIN_UPPER_BODY_MASS_KG."""
    if "upper_body_weight_n" in m:
        key, unit, scale = "mass.upper_body_weight_n", "N", GRAVITY_M_S2
    else:
        key, unit, scale = "mass.upper_body_mass_kg", "kg", 1.0
    value = _num(m[key.split(".")[1]], where, key, lo=0.0, hi=MAX_MASS_KG * scale, unit=unit)
    if value / scale < MIN_UPPER_BODY_MASS_KG:
        least = (f"{MIN_UPPER_BODY_MASS_KG:g} kg" if scale == 1.0 else
                 f"{MIN_UPPER_BODY_MASS_KG * scale:g} N ({MIN_UPPER_BODY_MASS_KG:g} kg)")
        raise RobotFileError(where, key, f"the lumped upper body (chest, arms, head) must weigh at least {least}, "
                             f"got {value:g} {unit}: a massless chest has no dynamics")
    return value / scale


def _check_payload(col: CollisionGeometry, l2: float, l3: float, stand, where: str) -> None:
    """Refuse a [collision] payload box that touches the robot's own solids wherever the torso stands: the
    chest block (fixed in the chest frame), the TCP end of link l3's capsule (fixed too) and, at the
    standing pose (when the file has one), the capsules of links l2 and l3."""
    box = (f"the payload box (centre {col.payload_forward_m:g} m forward and {col.payload_up_m:g} m up of the "
           f"TCP, half depth {col.payload_half_depth_m:g} m, half height {col.payload_half_height_m:g} m)")
    fix = "move it (payload_forward_m, payload_up_m) or make it smaller"
    gap = col.payload_chest_gap_m()
    if gap <= 0.0:
        raise RobotFileError(where, "collision", f"{box} overlaps the chest block (centre {col.chest_forward_m:g} m "
                             f"forward and {col.chest_up_m:g} m up, half depth {col.chest_half_depth_m:g} m, half "
                             f"height {col.chest_half_height_m:g} m) by {-gap:g} m: a held box would always be in "
                             f"self-collision; {fix}")
    q2, q3 = (math.radians(v) for v in (stand or (0.0, 0.0)))
    tcp = (l2 * math.sin(q2) + l3 * math.sin(q2 + q3), l2 * math.cos(q2) + l3 * math.cos(q2 + q3))
    elbow = (l2 * math.sin(q2) - tcp[0], l2 * math.cos(q2) - tcp[1])
    links = [("link l3 (its end at the TCP)", (0.0, 0.0), (0.0, 0.0), col.link3_radius_m)]
    if stand is not None:
        links = [("link l2", (-tcp[0], -tcp[1]), elbow, col.link2_radius_m),
                 ("link l3", elbow, (0.0, 0.0), col.link3_radius_m)]
    for label, a, b, radius in links:
        dist = col.payload_segment_distance_m(a, b)
        if dist <= radius:
            pose = "" if stand is None else f" at the standing pose q = ({stand[0]:g}, {stand[1]:g}) deg"
            raise RobotFileError(where, "collision", f"{box} touches {label}{pose}: it is {dist:.3g} m from the "
                                 f"link's axis, within its capsule radius {radius:g} m; a held box would always "
                                 f"be in self-collision; {fix}")


def field_error(exc: InvalidInputError, where: str) -> RobotFileError:
    """The robot-file error for a ``Torso`` field refused by the ``Torso`` itself (named by its file key)."""
    if isinstance(exc, RobotFileError):
        return exc
    key = {"q3_range_rad": "joints.q3_range_deg", "q2_range_rad": "joints.q2_range_deg",
           "q23_range_rad": "joints.q23_range_deg", "stand_q_deg": "stand.q_deg"}.get(exc.argument, exc.argument)
    return RobotFileError(where, key, exc.detail.replace("_rad", "_deg"))


def resolved_table(path) -> dict:
    """The table of the robot file at ``path`` with its ``extends`` chain merged in."""
    return _resolved_table(Path(path))


def _collision_from(table, where):
    if not isinstance(table, dict):
        raise RobotFileError(where, "collision", f"expected a table, got {show(table)}")
    names = list(CollisionGeometry.__dataclass_fields__)
    missing = [k for k in names if k not in table]
    unknown = sorted(k for k in table if k not in names)
    if unknown:
        raise RobotFileError(where, f"collision.{unknown[0]}", f"unknown key in [collision]; known: {', '.join(names)}")
    if missing:
        raise RobotFileError(where, f"collision.{missing[0]}", "missing key in [collision] (a robot file gives "
                             "every size: no other robot's default is taken)")
    try:
        return CollisionGeometry.from_dict(table)
    except TorsoError as exc:
        raise RobotFileError(where, "collision", str(exc)) from None
    except (TypeError, ValueError, KeyError) as exc:
        raise RobotFileError(where, "collision", f"{type(exc).__name__}: {exc}") from None
