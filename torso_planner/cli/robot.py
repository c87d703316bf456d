"""``torso robot``: show, export and import robot descriptions (docs/robot-file.md).

Examples::

    torso robot show justin                      # the description, as a robot file
    torso robot show my_robot.toml --json
    torso robot export justin --urdf justin.urdf --mjcf justin.xml --toml justin-full.toml
    torso robot import torso.urdf --coupling torso.coupling.toml -o my_robot.toml

``export --urdf`` also writes the coupling file next to the URDF (``<stem>.coupling.toml``, or
``--coupling``): the URDF mimic tag cannot express q4 = -(q2 + q3). ``--toml -``, ``--mjcf -`` and
``import -o -`` write to stdout (the "wrote" lines then go to stderr). Every output is built before
the first one is written: a refused robot or path leaves no file behind.
"""
from __future__ import annotations

import argparse
import json
import math
import sys
import xml.etree.ElementTree as ET
from dataclasses import replace
from pathlib import Path
from xml.sax.saxutils import escape

from torso_planner.cli.robot_arg import resolve, torso_help
from torso_planner.model.torso import GRAVITY_M_S2
from torso_planner.model.robot_file import dumps_robot, torso_to_dict
from torso_planner.errors import InvalidInputError
from torso_planner.files import write_text_atomic
from torso_planner.model.urdf import dumps_coupling, load_urdf, to_urdf
from torso_planner.execute.mjcf import build_mjcf
from torso_planner.cli.commands import COMMANDS

STDOUT = "-"
"""The path that means stdout (``--toml``, ``--mjcf``, ``import -o``)."""


def register(sub) -> None:
    p = sub.add_parser("robot", help=COMMANDS["robot"][1],
                       description=__doc__.split("Examples::")[0].strip(),
                       epilog="examples:" + __doc__.split("Examples::")[1].rstrip(),
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    rs = p.add_subparsers(dest="robot_command", metavar="ACTION", required=True)
    s = rs.add_parser("show", help="print a robot description (a robot file) and what follows from it")
    s.add_argument("robot", metavar="NAME|FILE", help=torso_help(None))
    s.add_argument("--json", action="store_true", help="print the description as one JSON object")
    s.set_defaults(func=_show)
    e = rs.add_parser("export", help="write the model as URDF (+ coupling file), MJCF and/or a full robot file")
    e.add_argument("robot", metavar="NAME|FILE", help=torso_help(None))
    e.add_argument("--urdf", default=None, metavar="PATH", help="write the URDF of the chain (RViz, meshcat)")
    e.add_argument("--coupling", default=None, metavar="PATH",
                   help="where the URDF's coupling file goes (default: <urdf stem>.coupling.toml)")
    e.add_argument("--mjcf", default=None, metavar="PATH", help="write the MuJoCo model (MJCF, torso_planner.execute.mjcf)")
    e.add_argument("--toml", default=None, metavar="PATH", help="write the full robot file (extends resolved)")
    e.set_defaults(func=_export)
    i = rs.add_parser("import", help="build a robot file from a URDF of the torso chain and its coupling file")
    i.add_argument("urdf", metavar="URDF", help="URDF of the chain q1 (+z), q2, q3, q4 (+y), massless links, "
                                                "the upper body on q4's link")
    i.add_argument("--coupling", required=True, metavar="TOML",
                   help="the coupling file: coupling q4 = -(q2 + q3), optional asymmetric torque limits, reach, stand")
    i.add_argument("-o", "--out", required=True, metavar="PATH", help="the robot file to write (TOML)")
    i.set_defaults(func=_import)


def _facts(t) -> list[str]:
    d = math.degrees
    (a, b), (c, e) = t.tau_limits_nm
    lines = [f"robot {t.name}: l2 = {t.l2_m:g} m, l3 = {t.l3_m:g} m, reach |p| in [{abs(t.l2_m - t.l3_m):g}, "
             f"{t.l2_m + t.l3_m:g}] m",
             f"  ranges: q1 [{d(t.q1_range_rad[0]):g}, {d(t.q1_range_rad[1]):g}] deg, q2 [{d(t.q2_range_rad[0]):g}, "
             f"{d(t.q2_range_rad[1]):g}], q3 [{d(t.q3_range_rad[0]):g}, {d(t.q3_range_rad[1]):g}], q2 + q3 "
             f"[{d(t.q23_range_rad[0]):g}, {d(t.q23_range_rad[1]):g}] deg; q4 = -(q2 + q3)",
             f"  motors: tau2 [{a:g}, {b:g}] N m, tau3 [{c:g}, {e:g}] N m; speeds "
             + ", ".join(f"{d(v):g}" for v in t.speed_limits_rad_s) + " deg/s",
             f"  upper body: {t.upper_body_mass_kg:.4g} kg ({t.upper_body_mass_kg * GRAVITY_M_S2:.4g} N) at the TCP, "
             f"inertia {t.upper_body_izz_kgm2:g} kg m^2"]
    if t.reach is not None:
        r = t.reach
        lines.append(f"  reach: hip {r.hip_height_m:g} m above the floor, arm reach {r.arm_reach_m:g} m from the "
                     f"shoulder ({r.shoulder_forward_m:g} m forward, {r.shoulder_up_m:g} m up of the TCP), grasp "
                     f"{r.grasp_height_m:g} m above the floor")
    else:
        lines.append("  reach: none (a lift task must give its own)")
    lines.append("  standing pose: " + ("none" if t.stand_q_deg is None else
                                        f"q2 = {t.stand_q_deg[0]:g} deg, q3 = {t.stand_q_deg[1]:g} deg"))
    lines.append("  collision geometry: " + ("none" if t.collision is None else "yes"))
    return lines


def _show(args) -> int:
    t = resolve(args.robot)
    if args.json:
        print(json.dumps(torso_to_dict(t)))
        return 0
    for line in _facts(t):
        print(line)
    print()
    print(dumps_robot(t), end="")
    return 0


def _output(value, flag: str, *, stdout_ok: bool) -> str | Path:
    """The path of an output flag, checked before anything is written (STDOUT when allowed and given)."""
    text = str(value)
    if text == STDOUT:
        if stdout_ok:
            return STDOUT
        raise InvalidInputError(flag, "'-' (stdout) is not supported here: the URDF goes with its coupling file; "
                                "give a file path")
    if not text.strip():
        raise InvalidInputError(flag, "must name a file, got an empty string")
    p = Path(text)
    if p.is_dir():
        raise InvalidInputError(flag, f"{text!r} is a directory: give the path of the file to write")
    parent = p.parent
    if not parent.is_dir():
        what = "does not exist" if not parent.exists() else "is not a directory"
        raise InvalidInputError(flag, f"cannot write {text!r}: its directory {str(parent)!r} {what}")
    return p


def _distinct(outputs: dict) -> None:
    """Refuse two outputs on one path (or two on stdout): the second would overwrite the first."""
    seen = {}
    for flag, path in outputs.items():
        key = STDOUT if path == STDOUT else path.resolve()
        if key in seen:
            shown = "stdout ('-')" if path == STDOUT else f"the file {str(path)!r}"
            raise InvalidInputError(f"{seen[key]} and {flag}", f"both name {shown}: give each output its own path")
        seen[key] = flag


def _write(outputs: dict, texts: dict) -> None:
    """Write each flag's text to its path (stdout for STDOUT); an OSError names the flag and the path."""
    for flag, path in outputs.items():
        if path == STDOUT:
            sys.stdout.write(texts[flag])
            sys.stdout.flush()
            continue
        try:
            write_text_atomic(path, texts[flag])
        except OSError as exc:
            raise InvalidInputError(flag, f"cannot write {str(path)!r}: {exc.strerror or exc}") from None


def _shown(path) -> str:
    return "to stdout" if path == STDOUT else str(path)


def _well_formed(xml: str) -> bool:
    try:
        ET.fromstring(xml)
    except ET.ParseError:
        return False
    return True


def _mjcf_text(t) -> str:
    """The MJCF of ``t``, well-formed XML for every robot name (build_mjcf puts the name into an
    attribute and a comment as it is: a name with ``&``, ``<`` or ``--`` is handed over escaped)."""
    text = build_mjcf(t, upper_body_izz_kgm2=t.upper_body_izz_kgm2)
    if not _well_formed(text):
        text = build_mjcf(replace(t, name=escape(t.name, {"-": "&#45;"})), upper_body_izz_kgm2=t.upper_body_izz_kgm2)
    if not _well_formed(text):
        raise InvalidInputError("--mjcf", f"the MJCF of robot {t.name!r} is not well-formed XML")
    return text


def _export(args) -> int:
    if not (args.urdf or args.mjcf or args.toml):
        raise InvalidInputError("torso robot export", "give at least one of --urdf, --mjcf, --toml")
    if args.coupling and not args.urdf:
        raise InvalidInputError("--coupling", "only goes with --urdf")
    out = {}
    if args.urdf:
        out["--urdf"] = _output(args.urdf, "--urdf", stdout_ok=False)
        default = out["--urdf"].with_name(out["--urdf"].stem + ".coupling.toml")
        flag = "--coupling" if args.coupling else "--coupling (default: <urdf stem>.coupling.toml)"
        out[flag] = _output(args.coupling or default, flag, stdout_ok=False)
    for flag, value in (("--mjcf", args.mjcf), ("--toml", args.toml)):
        if value:
            out[flag] = _output(value, flag, stdout_ok=True)
    _distinct(out)
    src = Path(args.robot)
    for flag, path in out.items():
        if flag != "--toml" and path != STDOUT and src.is_file() and path.resolve() == src.resolve():
            raise InvalidInputError(f"{flag} and NAME|FILE", f"both name {args.robot!r}: the export would overwrite "
                                    "the robot file it is made from")
    t = resolve(args.robot)
    build = {"--urdf": lambda: to_urdf(t), "--mjcf": lambda: _mjcf_text(t),
             "--toml": lambda: dumps_robot(t, header=f"exported by `torso robot export {args.robot}`")}
    texts = {flag: build.get(flag, lambda: dumps_coupling(t))() for flag in out}
    _write(out, texts)
    say = _say(out)
    paths = list(out.values())
    if args.urdf:
        say(f"wrote {paths.pop(0)} (URDF of the chain q1..q4) and {paths.pop(0)} (its coupling file)")
    if args.mjcf:
        say(f"wrote {_shown(out['--mjcf'])} (MJCF: tendon coupling, motors with the torque limits)")
    if args.toml:
        say(f"wrote {_shown(out['--toml'])} (robot file)")
    return 0


def _say(outputs: dict):
    """print, or print to stderr when an output goes to stdout (which then holds only that output)."""
    if STDOUT in outputs.values():
        return lambda line: print(line, file=sys.stderr)
    return print


def _import(args) -> int:
    outputs = {"-o": _output(args.out, "-o", stdout_ok=True)}
    inputs = {"URDF": args.urdf, "--coupling": args.coupling}
    for flag, value in inputs.items():
        if outputs["-o"] != STDOUT and Path(value).exists() and Path(value).resolve() == outputs["-o"].resolve():
            raise InvalidInputError(f"-o and {flag}", f"both name {str(value)!r}: the robot file would overwrite "
                                    "the input it is built from; give another -o")
    t = load_urdf(args.urdf, args.coupling)
    text = dumps_robot(t, header=f"imported by `torso robot import {args.urdf} --coupling {args.coupling}`")
    say = _say(outputs)
    for line in _facts(t):
        say(line)
    _write(outputs, {"-o": text})
    say(f"wrote {_shown(outputs['-o'])}")
    return 0
