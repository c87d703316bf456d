"""Robot description files (TOML): load them into a ``Torso``, write a ``Torso`` back (docs/robot-file.md).

The schema and the reading of a table into a ``Torso``'s fields are in ``robot_schema``; the
presets are the shipped ``torso_planner/model/robots/*.toml`` (package data). A file may ``extends``
another (a shipped name or a path relative to it) and override some of its keys. Writing picks the
shortest decimal that reads back to the same radian value, so file -> Torso -> file -> Torso is exact.
"""
from __future__ import annotations

import math
from pathlib import Path

from torso_planner.validate import expect_type
from torso_planner.files import write_text_atomic
from torso_planner.model.constants import GRAVITY_M_S2
from torso_planner.model.robot_schema import COUPLING, SCHEMA, SCHEMA_VERSION, RobotFileError, check_name
from torso_planner.model.torso import Torso, load_robot, load_robot_file, load_shipped, torso_from_dict
from torso_planner.toml_text import toml_table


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
    expect_type(torso, Torso, "torso", "a torso_planner.Torso")
    t = torso
    check_name(t.name, "torso", "name")     # a name the robot-file reader would refuse is not written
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
    p = Path(path)
    write_text_atomic(p, dumps_robot(torso, header))
    return p


__all__ = ["load_robot", "load_robot_file", "load_shipped", "torso_from_dict", "torso_to_dict", "dumps_robot",
           "write_robot", "RobotFileError", "SCHEMA", "SCHEMA_VERSION"]
