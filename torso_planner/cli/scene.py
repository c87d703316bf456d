"""``torso scene``: show, list and generate scenes (docs/scenes.md).

Examples::

    torso scene show in-bin --out out/scenes
    torso scene show my-scene.toml --out out/scenes --held
    torso scene list
    torso scene plan place-shelf --place on-shelf --payload-kg 10 --out out/scene-plan
    torso scene family under-table --seeds 0-9 --param table_height_m=0.6 --param object_noise_m=0.03 --out out/fam
"""
from __future__ import annotations

import argparse
import json
import math
from collections import Counter

from torso_planner.cli.robot_arg import add_torso_argument, resolve
from torso_planner.errors import InvalidInputError
from torso_planner.files import output_directory, write_text_atomic
from torso_planner.world import load_scene, shipped_names
from torso_planner.world.figures import robot_state, side_view, top_view
from torso_planner.world.robot_model import RobotCollisionModel
from torso_planner.world.clearance import SceneClearance
from torso_planner.world.families import FAMILIES, check_params, family_params
from torso_planner.world.files import write_family
from torso_planner.model.margins import Margins
from torso_planner.tasks.scene_task import plan_scene_task
from torso_planner.cli.commands import COMMANDS


def register(sub) -> None:
    p = sub.add_parser("scene", help=COMMANDS["scene"][1],
                       description="Show, list and generate scenes: solids in the robot's base frame (docs/scenes.md).",
                       epilog="examples:" + __doc__.split("Examples::")[1].rstrip()
                       + "\n\nBad input exits with code 2 and a message.",
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    ss = p.add_subparsers(dest="scene_command", metavar="ACTION", required=True)
    show = ss.add_parser("show", help="draw a scene: side view in the plane of the object's azimuth, and a top view")
    show.add_argument("scene", metavar="FILE|NAME", help="a shipped scene name or a scene file (TOML)")
    show.add_argument("--out", default="out/scene", help="output directory (default out/scene)")
    show.add_argument("--state-deg", type=float, nargs=3, default=None, metavar=("Q1", "Q2", "Q3"),
                      help="robot state to draw [deg] (default: standing, facing the object)")
    show.add_argument("--held", action="store_true", help="draw the payload box held at the hands")
    show.add_argument("--format", default="png", choices=("png", "pdf", "svg"), help="figure format (png)")
    add_torso_argument(show)
    show.set_defaults(func=run_show)
    pl = ss.add_parser("plan", help="plan the pick (and place) phases in a scene: certified TCP paths, no retiming "
                                    "(exit 0 planned, 1 not)")
    pl.add_argument("scene", metavar="FILE|NAME", help="a shipped scene name or a scene file (TOML)")
    pl.add_argument("--payload-kg", type=float, default=10.0, help="the object's mass [kg] (10)")
    pl.add_argument("--place", default=None, metavar="TARGET", help="a place target of the scene (default: lift only)")
    pl.add_argument("--planner", default="RRTConnect", help="OMPL planner (RRTConnect)")
    pl.add_argument("--seed", type=int, default=0, help="planner seed (0)")
    pl.add_argument("--time-limit-s", type=float, default=1.0, help="planner time limit per phase [s] (1)")
    pl.add_argument("--margin-mm", type=float, default=20.0, help="collision clearance kept along every edge [mm] (20)")
    pl.add_argument("--margins", default="default", help="workspace margins: default or none")
    pl.add_argument("--out", default="out/scene-plan", help="output directory: phases.json and a side view (out/scene-plan)")
    pl.add_argument("--json", action="store_true", help="print the summary as one JSON object")
    add_torso_argument(pl)
    pl.set_defaults(func=run_plan)
    ls = ss.add_parser("list", help="list the shipped scenes and the scene families with their parameters")
    ls.set_defaults(func=run_list)
    fam = ss.add_parser("family", help="generate scenes of a family for a range of seeds and write them as files")
    fam.add_argument("family", help="family name (torso scene list)")
    fam.add_argument("--seeds", default="0", help="which seeds: one seed N, a range A-B (inclusive) or a comma-separated list (default: seed 0)")
    fam.add_argument("--param", action="append", default=[], metavar="KEY=VALUE",
                     help="a family parameter [m], repeatable")
    fam.add_argument("--out", default="out/scenes", help="output directory (default out/scenes)")
    fam.set_defaults(func=run_family)


MAX_SEEDS = 100_000
"""Most seeds one ``torso scene family`` writes (one scene file each)."""

MAX_SEED = 2 ** 63 - 1
"""Largest seed: a scene file records it as a TOML integer (64-bit)."""

STATE_LIMIT_DEG = 360.0
"""``--state-deg`` values lie in [-360, 360] deg."""


def _seed_ranges(text: str) -> list[tuple[int, int]]:
    """The (first, last) seed of every item of ``--seeds``, not yet expanded."""
    ranges = []
    try:
        for item in (t.strip() for t in text.split(",") if t.strip()):
            a, b = (int(v) for v in item.split("-", 1)) if "-" in item else (int(item), int(item))
            if b < a:
                raise ValueError
            ranges.append((a, b))
    except ValueError:
        raise InvalidInputError("--seeds", f"expected N, A-B or a comma-separated list of integers >= 0, got {text!r}") from None
    return ranges


def _seeds(text: str) -> list[int]:
    ranges = _seed_ranges(text)
    if not ranges:
        raise InvalidInputError("--seeds", f"names no seed, got {text!r}")
    if min(a for a, _ in ranges) < 0 or max(b for _, b in ranges) > MAX_SEED:
        raise InvalidInputError("--seeds", f"seeds must be in [0, {MAX_SEED}], got {text!r}")
    count = sum(b - a + 1 for a, b in ranges)          # counted before the list is built
    if count > MAX_SEEDS:
        raise InvalidInputError("--seeds", f"{text!r} is {count} seeds; at most {MAX_SEEDS} are allowed")
    out = [s for a, b in ranges for s in range(a, b + 1)]
    if len(set(out)) < len(out):
        twice = next(s for s, n in Counter(out).items() if n > 1)
        raise InvalidInputError("--seeds", f"seed {twice} is given twice in {text!r} (each seed is one file)")
    return out


def _params(items) -> dict:
    out = {}
    for item in items:
        key, sep, val = item.partition("=")
        key = key.strip()
        try:
            if not sep or not key:
                raise ValueError
            value = float(val)
        except ValueError:
            raise InvalidInputError("--param", f"expected KEY=VALUE with a number, got {item!r}") from None
        if not math.isfinite(value):
            raise InvalidInputError("--param", f"{key}: must be finite, got {val}")
        if key in out:
            raise InvalidInputError("--param", f"{key} is given twice ({key}={out[key]:g} and {item!r}); "
                                    "give each parameter once")
        out[key] = value
    return out


def _state_rad(state_deg):
    """``--state-deg`` in radians (None: the default state); each value finite, in [-360, 360] deg."""
    if state_deg is None:
        return None
    for name, v in zip(("Q1", "Q2", "Q3"), state_deg):
        if not (math.isfinite(v) and abs(v) <= STATE_LIMIT_DEG):
            raise InvalidInputError("--state-deg", f"{name} = {v:g} deg: must be finite and in "
                                    f"[-{STATE_LIMIT_DEG:g}, {STATE_LIMIT_DEG:g}] deg")
    return [math.radians(v) for v in state_deg]


def run_show(args) -> int:
    state = _state_rad(args.state_deg)
    sc = load_scene(args.scene)
    model = RobotCollisionModel.default(resolve(args.torso))
    out = output_directory(args.out)
    side = side_view(sc, out / f"{sc.name}-side.{args.format}", model=model, state_rad=state, held=args.held)
    top = top_view(sc, out / f"{sc.name}-top.{args.format}", model=model, state_rad=state, held=args.held)
    q = robot_state(sc, state)
    contact = SceneClearance(model, sc, held=args.held).contact(q)
    print(f"scene {sc.name!r}: {len(sc.solids)} solids + floor"
          + (f", object at {sc.object.distance_m:.3f} m, azimuth {math.degrees(sc.object.azimuth_rad):.1f} deg"
             if sc.object is not None else "")
          + (f", place targets: {', '.join(p.name for p in sc.places)}" if sc.places else ""))
    print(f"robot at q = ({', '.join(f'{math.degrees(v):.1f}' for v in q)}) deg: {contact.describe()}")
    print(f"wrote {side}")
    print(f"wrote {top}")
    return 0


def run_list(args) -> int:
    print("shipped scenes:")
    for n in shipped_names():
        print(f"  {n:12s} {load_scene(n).description}")
    print("scene families (parameters and defaults):")
    for n in FAMILIES:
        ps = ", ".join(f"{k}={v:g}" for k, v in family_params(n).items())
        print(f"  {n:12s} {ps}")
    return 0


def run_family(args) -> int:
    seeds = _seeds(args.seeds)
    params = _params(args.param)
    check_params(args.family, params, seed=seeds[0], where="--param")     # before any file is written
    out = output_directory(args.out)
    paths = write_family(args.family, seeds, out, **params)
    print(f"wrote {len(paths)} scene(s) of family {args.family!r} to {out}")
    return 0


def run_plan(args) -> int:
    for name, v, lo, hi in (("--payload-kg", args.payload_kg, 0.0, 1000.0), ("--time-limit-s", args.time_limit_s, 1e-3, 600.0),
                            ("--margin-mm", args.margin_mm, 0.0, 500.0)):
        if not (math.isfinite(v) and lo <= v <= hi):
            raise InvalidInputError(name, f"must be in [{lo:g}, {hi:g}], got {v:g}")
    if args.seed < 0:
        raise InvalidInputError("--seed", f"must be >= 0, got {args.seed}")
    sc = load_scene(args.scene)
    torso = resolve(args.torso)
    out = output_directory(args.out)
    r = plan_scene_task(sc, args.payload_kg, place=args.place, torso=torso, margins=Margins.named(args.margins),
                        planner=args.planner, seed=args.seed, time_limit_s=args.time_limit_s,
                        margin_m=args.margin_mm / 1000.0)
    phases = [{"name": p.name, "status": p.status.value, "reason": p.reason, "held": p.held,
               "straight_valid": p.straight_valid, "time_ms": p.time_s * 1e3,
               "path": None if p.path is None else p.path.tolist()} for p in r.phases]
    summary = {"scene": sc.name, "status": r.status.value, "reason": r.reason, "payload_kg": args.payload_kg,
               "place": args.place, "planner": args.planner, "seed": args.seed, "margin_mm": args.margin_mm,
               "support": r.support, "grasp_tcp": None if r.grasp_tcp is None else list(map(float, r.grasp_tcp)),
               "payload_offset_m": r.payload_offset_m, "total_ms": r.timings["total_s"] * 1e3, "phases": phases}
    write_text_atomic(out / "phases.json", json.dumps(summary, indent=2) + "\n")
    model = RobotCollisionModel.default(torso)
    state = None
    if r.grasp_tcp is not None and sc.object is not None:
        q23, _ = torso.ik(r.grasp_tcp)
        state = [sc.object.azimuth_rad, float(q23[0]), float(q23[1])]
    fig = side_view(sc, out / f"{sc.name}-plan-side.png", model=model, state_rad=state,
                    paths=[(p.name, p.path) for p in r.phases if p.path is not None])
    if args.json:
        print(json.dumps({k: v for k, v in summary.items() if k != "phases"}
                         | {"phases": [{k: v for k, v in p.items() if k != "path"} for p in phases]}))
    else:
        print(f"scene {sc.name!r}: {r.status.value}: {r.reason} ({summary['total_ms']:.0f} ms)")
        for p in r.phases:
            print(f"  {p.name:9s} {p.status.value:16s} straight {'valid' if p.straight_valid else 'invalid':7s} "
                  f"{p.time_s * 1e3:7.1f} ms  {p.reason}")
        print(f"wrote {out / 'phases.json'}")
        print(f"wrote {fig}")
    return 0 if r.ok else 1
