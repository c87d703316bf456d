"""Robot description files (TOML): read them into a ``Torso``, write a ``Torso`` back (docs/robot-file.md).

A robot file is the one source of the numbers of a robot: geometry, joint ranges (with the coupled
bounds of q2 + q3), the coupling, motor torque and joint speed limits, the lumped upper body's mass
and inertia, the arms' reach model, the standing pose and optionally the collision geometry. The
shipped presets are such files (``feasibility/robots/*.toml``, package data); a file may
``extends`` another (a shipped name or a path relative to it) and override some of its keys.

Reading is strict: every table and key is known (an unknown one is refused by name, with the known
ones listed), every required key is present, every value is typed and finite. Angles are degrees
in the file and radians in the ``Torso``; writing picks the shortest decimal that reads back to the
same radian value, so file -> Torso -> file -> Torso is exact.
"""
from __future__ import annotations

import functools
import math
import tomllib
from pathlib import Path

from torso_planner.errors import InvalidInputError, TorsoError, UnknownNameError
from torso_planner.model.reach import ReachModel
from torso_planner.model.shipped import shipped_names, shipped_path
from torso_planner.toml_text import toml_table
from torso_planner.model.torso import GRAVITY_M_S2, Torso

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
        raise RobotFileError(where, key, f"expected a number [{unit}], got {_show(v)}")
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
        raise RobotFileError(where, key, f"expected [lo, hi] [{unit}], got {_show(v)}")
    a, b = (_num(x, where, key, lo=lo, hi=hi, unit=unit) for x in v)
    if lo_below_hi and not a < b:
        raise RobotFileError(where, key, f"lower bound {a:g} must be below the upper bound {b:g} {unit}")
    return a, b


def _show(v) -> str:
    t = repr(v)
    return t if len(t) <= 60 else t[:57] + "..."


def _check_keys(table: dict, name: str, where: str) -> None:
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


def _read_toml(path: Path) -> dict:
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


def _resolved_table(path: Path, depth: int = 0, seen=()) -> dict:
    """The file's table with its ``extends`` chain merged in (the file's own keys win)."""
    d = _read_toml(path)
    ext = d.get("extends")
    if ext is None:
        return d
    where = str(path)
    if not isinstance(ext, str) or not ext:
        raise RobotFileError(where, "extends", f"expected a robot name or a file path, got {_show(ext)}")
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


def torso_from_dict(d: dict, where: str = "robot") -> Torso:
    """A ``Torso`` from the table of a robot file (no ``extends``). ``where`` names the source in errors."""
    if not isinstance(d, dict):
        raise RobotFileError(where, "", f"expected a table of robot description keys, got {_show(d)}")
    if "extends" in d:
        raise RobotFileError(where, "extends", "is only allowed in a file (resolve it with load_robot)")
    _check_keys(d, "", where)
    schema = d["schema"]
    if isinstance(schema, bool) or schema != SCHEMA_VERSION:
        raise RobotFileError(where, "schema", f"this reader understands schema {SCHEMA_VERSION}, got {_show(schema)}")
    for t in REQUIRED_TABLES:
        if t not in d:
            raise RobotFileError(where, f"[{t}]", "missing table")
    for t in REQUIRED_TABLES + OPTIONAL_TABLES:
        if t in d and not isinstance(d[t], dict):
            raise RobotFileError(where, t, f"expected a table, got {_show(d[t])}")
        if t in d:
            _check_keys(d[t], t, where)
    name, desc = d["name"], d.get("description", "")
    if not isinstance(name, str) or not name.strip():
        raise RobotFileError(where, "name", f"expected a non-empty string, got {_show(name)}")
    if not isinstance(desc, str):
        raise RobotFileError(where, "description", f"expected a string, got {_show(desc)}")

    g, j, c, a, m = (d[t] for t in REQUIRED_TABLES)
    l2 = _num(g["l2_m"], where, "geometry.l2_m", positive=True, lo=0.0, hi=MAX_LENGTH_M, unit="m")
    l3 = _num(g["l3_m"], where, "geometry.l3_m", positive=True, lo=0.0, hi=MAX_LENGTH_M, unit="m")
    rng = {k: _pair(j[k], where, f"joints.{k}", unit="deg", lo=-720.0, hi=720.0)
           for k in ("q1_range_deg", "q2_range_deg", "q3_range_deg", "q23_range_deg")}
    sp = j["speed_limits_deg_s"]
    if not isinstance(sp, list) or len(sp) != 3:
        raise RobotFileError(where, "joints.speed_limits_deg_s", f"expected [q1, q2, q3] [deg/s], got {_show(sp)}")
    speeds = tuple(_num(v, where, "joints.speed_limits_deg_s", positive=True, lo=0.0, hi=MAX_SPEED_DEG_S,
                        unit="deg/s") for v in sp)
    if c["passive_joint"] != COUPLING[0]:
        raise RobotFileError(where, "coupling.passive_joint", f"only the passive joint 'q4' is supported, "
                             f"got {_show(c['passive_joint'])}")
    coeff = c["q4_coefficients"]
    if not isinstance(coeff, list) or len(coeff) != 2 or any(isinstance(v, bool) or v != -1 for v in coeff):
        raise RobotFileError(where, "coupling.q4_coefficients", "only the coupling q4 = -(q2 + q3) (the chest "
                             f"stays upright, coefficients [-1.0, -1.0]) is supported, got {_show(coeff)}")
    taus = []
    for k in ("tau2_limits_nm", "tau3_limits_nm"):
        lo, hi = _pair(a[k], where, f"actuators.{k}", unit="N m", lo=-MAX_TORQUE_NM, hi=MAX_TORQUE_NM)
        if not lo < 0.0 < hi:
            raise RobotFileError(where, f"actuators.{k}", f"must hold lo < 0 < hi (a motor that can hold "
                                 f"the torso both ways), got [{lo:g}, {hi:g}] N m")
        taus.append((lo, hi))
    if "upper_body_weight_n" in m:
        mass = _num(m["upper_body_weight_n"], where, "mass.upper_body_weight_n", lo=0.0,
                    hi=MAX_MASS_KG * GRAVITY_M_S2, unit="N") / GRAVITY_M_S2
    else:
        mass = _num(m["upper_body_mass_kg"], where, "mass.upper_body_mass_kg", lo=0.0, hi=MAX_MASS_KG, unit="kg")
    izz = _num(m["upper_body_izz_kgm2"], where, "mass.upper_body_izz_kgm2", lo=0.0, hi=1e5, unit="kg m^2")
    reach = None
    if "reach" in d:
        reach = ReachModel.from_dict(d["reach"], f"{where}: reach")
    stand = None
    if "stand" in d:
        q = d["stand"]["q_deg"]
        if not isinstance(q, list) or len(q) != 2:
            raise RobotFileError(where, "stand.q_deg", f"expected [q2, q3] [deg], got {_show(q)}")
        stand = tuple(_num(v, where, "stand.q_deg", lo=-360.0, hi=360.0, unit="deg") for v in q)
    collision = _collision_from(d["collision"], where) if "collision" in d else None
    r = math.radians
    try:
        return Torso(name=name.strip(), l2_m=l2, l3_m=l3,
                     q1_range_rad=tuple(map(r, rng["q1_range_deg"])), q2_range_rad=tuple(map(r, rng["q2_range_deg"])),
                     q3_range_rad=tuple(map(r, rng["q3_range_deg"])),
                     q23_range_rad=tuple(map(r, rng["q23_range_deg"])), tau_limits_nm=tuple(taus),
                     speed_limits_rad_s=tuple(map(r, speeds)), upper_body_mass_kg=mass, upper_body_izz_kgm2=izz,
                     reach=reach, stand_q_deg=stand, collision=collision, description=desc)
    except RobotFileError:
        raise
    except InvalidInputError as exc:
        key = {"q3_range_rad": "joints.q3_range_deg", "q2_range_rad": "joints.q2_range_deg",
               "q23_range_rad": "joints.q23_range_deg", "stand_q_deg": "stand.q_deg"}.get(exc.argument, exc.argument)
        raise RobotFileError(where, key, exc.detail.replace("_rad", "_deg")) from None


def _collision_from(table, where):
    try:
        from torso_planner.model.collision_geometry import CollisionGeometry
    except ImportError:
        raise RobotFileError(where, "collision", "collision geometry is not supported by this version") from None
    if not isinstance(table, dict):
        raise RobotFileError(where, "collision", f"expected a table, got {_show(table)}")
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


@functools.lru_cache(maxsize=32)
def _load_file_cached(path: str, mtime_ns: int, size: int) -> Torso:
    p = Path(path)
    return torso_from_dict(_resolved_table(p), str(p))


def load_robot_file(path) -> Torso:
    """A ``Torso`` from a robot file (its ``extends`` chain resolved). Cached per file version."""
    p = Path(path)
    if not p.is_file():
        raise RobotFileError(str(p), "", "no such robot file")
    st = p.stat()
    return _load_file_cached(str(p.resolve()), st.st_mtime_ns, st.st_size)


def load_shipped(name: str) -> Torso:
    """A shipped robot by name (``feasibility/robots/NAME.toml``; package data, read once per process)."""
    if not isinstance(name, str) or shipped_path(name) is None:
        raise UnknownNameError("preset", str(name), shipped_names())
    return _load_shipped_cached(name)


@functools.lru_cache(maxsize=16)
def _load_shipped_cached(name: str) -> Torso:
    return load_robot_file(shipped_path(name))


def load_robot(source) -> Torso:
    """A ``Torso`` from a shipped name, a robot file path, or a ``Torso`` (returned as is).

    A string is a shipped name if there is one of that name, else a path. A ``.urdf`` path is
    refused with a pointer to ``torso robot import`` (a URDF needs its coupling sidecar).
    """
    if isinstance(source, Torso):
        return source
    if isinstance(source, Path):
        source = str(source)
    if not isinstance(source, str) or not source.strip():
        raise InvalidInputError("torso", f"expected a robot name ({', '.join(shipped_names())}) or a robot file, "
                                f"got {_show(source)}")
    if shipped_path(source) is not None:
        return load_shipped(source)
    p = Path(source)
    if p.suffix.lower() == ".urdf":
        raise InvalidInputError("torso", f"{source} is a URDF: convert it with its coupling sidecar first "
                                "(torso robot import URDF --coupling C.toml -o robot.toml)")
    if not p.is_file():
        raise InvalidInputError("torso", f"unknown robot {source!r}: neither a shipped robot (choose one of "
                                f"{', '.join(shipped_names())}) nor an existing robot file")
    return load_robot_file(p)


# ---------------------------------------------------------------- writing
def _short(x: float) -> float:
    """The shortest decimal rounding of ``x`` that is still exactly ``x`` (for tidy files)."""
    for nd in range(0, 18):
        if round(x, nd) == x:
            return round(x, nd)
    return x


def _deg(rad: float) -> float:
    """Degrees for the file: the shortest decimal y with math.radians(y) == rad exactly. Every angle
    that came from a file in degrees has one (file -> Torso -> file -> Torso is exact); an angle
    with none (e.g. radians from a URDF) is written as math.degrees(rad), within 1 ulp."""
    d = math.degrees(rad)
    cands = [round(d, nd) for nd in range(0, 18)] + [d]
    lo = hi = d
    for _ in range(8):
        lo, hi = math.nextafter(lo, -math.inf), math.nextafter(hi, math.inf)
        cands += [lo, hi]
    for y in cands:
        if math.radians(y) == rad:
            return y
    return d


def torso_to_dict(torso: Torso) -> dict:
    """The robot-file table of ``torso`` (reads back to an equal ``Torso``)."""
    if not isinstance(torso, Torso):
        raise InvalidInputError("torso", f"expected a torso_planner.Torso, got {type(torso).__name__}")
    t = torso
    w = t.upper_body_mass_kg * GRAVITY_M_S2
    mass = ({"upper_body_weight_n": _short(w)} if _short(w) / GRAVITY_M_S2 == t.upper_body_mass_kg
            else {"upper_body_mass_kg": t.upper_body_mass_kg})
    d = {"schema": SCHEMA_VERSION, "name": t.name}
    if t.description:
        d["description"] = t.description
    d["geometry"] = {"l2_m": t.l2_m, "l3_m": t.l3_m}
    d["joints"] = {k: [_deg(v) for v in getattr(t, k.replace("_deg", "_rad"))]
                   for k in ("q1_range_deg", "q2_range_deg", "q3_range_deg", "q23_range_deg")}
    d["joints"]["speed_limits_deg_s"] = [_deg(v) for v in t.speed_limits_rad_s]
    d["coupling"] = {"passive_joint": COUPLING[0], "q4_coefficients": list(COUPLING[1])}
    d["actuators"] = {"tau2_limits_nm": list(t.tau_limits_nm[0]), "tau3_limits_nm": list(t.tau_limits_nm[1])}
    d["mass"] = dict(mass, upper_body_izz_kgm2=t.upper_body_izz_kgm2)
    if t.reach is not None:
        d["reach"] = t.reach.as_dict()
    if t.stand_q_deg is not None:
        d["stand"] = {"q_deg": list(t.stand_q_deg)}
    if t.collision is not None:
        d["collision"] = t.collision.as_dict()
    return d


def dumps_robot(torso: Torso, header: str = "") -> str:
    """The robot file (TOML text) of ``torso``; ``header``: comment lines put on top."""
    lines = [f"# {h}" if h else "#" for h in header.splitlines()] if header else []
    lines.append("# Robot description (schema: docs/robot-file.md). Angles in deg, units in the key names.")
    toml_table(lines, "", torso_to_dict(torso), "robot")
    return "\n".join(lines) + "\n"


def write_robot(torso: Torso, path, header: str = "") -> Path:
    """Write the robot file of ``torso`` to ``path`` (atomically); returns the path."""
    from torso_planner.files import write_text_atomic
    p = Path(path)
    write_text_atomic(p, dumps_robot(torso, header))
    return p


__all__ = ["load_robot", "load_robot_file", "load_shipped", "torso_from_dict", "torso_to_dict", "dumps_robot",
           "write_robot", "RobotFileError", "SCHEMA", "SCHEMA_VERSION"]
