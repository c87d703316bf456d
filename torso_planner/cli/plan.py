"""``torso plan``: move the TCP between poses carrying payloads, in the empty world or a scene.

Examples::

    torso plan --start 0,0.59 --goal 0.3,0.35,30 --payload-kg 8 --out out/move
    torso plan --start 0,0.59 --goal 0.4,0.3 --payload-kg 5 --scene in-bin --out out/bin-move
    torso plan --task moves.toml --out out/sequence

A pose is X,Z[,Q1_DEG]: the TCP in the sagittal plane from the hip axis [m] and the turn about the
vertical [deg]. A task file (TOML or JSON) holds the ``Task`` fields with ``[[moves]]`` entries (each
a goal, an optional start and a payload; see ``torso_planner.tasks.moves``). The files written are
the ones ``torso check`` accepts. Exit 0: every move planned and verified; 1: a move is infeasible
or failed (the reason names the move, the constraint and the amount); 2: bad input.
"""
from __future__ import annotations

import json
import sys

from torso_planner.cli.commands import COMMANDS
from torso_planner.cli.task_args import add_settings_args, settings_from_args, write_view_beside
from torso_planner.errors import InvalidInputError
from torso_planner.files import locked_directory, output_directory
from torso_planner.tasks.move_export import export_task_result
from torso_planner.tasks.moves import Move, Task, load_task_file, parse_pose
from torso_planner.tasks.plan_moves import plan_task


def register(sub) -> None:
    p = sub.add_parser("plan", help=COMMANDS["plan"][1], description=__doc__)
    p.add_argument("--start", default=None, metavar="X,Z[,Q1_DEG]", help="start pose of the move [m, m, deg]")
    p.add_argument("--goal", default=None, metavar="X,Z[,Q1_DEG]", help="goal pose of the move [m, m, deg]")
    p.add_argument("--payload-kg", type=float, default=None, help="payload carried during the move [kg] (0)")
    p.add_argument("--task", default=None, metavar="FILE", help="a task file with a list of moves (TOML or JSON); "
                   "the options below override its fields")
    p.add_argument("--transfer-dwell-s", type=float, default=None,
                   help="dwell at rest where the payload changes between moves [s] (0.5)")
    add_settings_args(p, per="move", out_default="out/plan",
                      scene_help="plan among a scene's obstacles (a shipped name: torso scene list, or a scene file; "
                                 "default: the empty world, the floor only)")
    p.set_defaults(func=run)


def task_from_args(args) -> Task:
    """The ``Task`` of the command line: a task file with the options on top, or one move."""
    over = settings_from_args(args)
    if args.transfer_dwell_s is not None:
        over["transfer_dwell_s"] = args.transfer_dwell_s
    if args.task is not None:
        for flag, v in (("--start", args.start), ("--goal", args.goal), ("--payload-kg", args.payload_kg)):
            if v is not None:
                raise InvalidInputError(flag, f"is not used with --task (the task file {args.task} lists the moves)")
        return Task.from_dict(dict(load_task_file(args.task).to_dict(), **over))
    if args.start is None or args.goal is None:
        raise InvalidInputError("--start/--goal", "a move needs --start X,Z[,Q1_DEG] and --goal X,Z[,Q1_DEG] "
                                                  "(or --task FILE)")
    move = Move(parse_pose(args.goal, "--goal"), parse_pose(args.start, "--start"),
                0.0 if args.payload_kg is None else args.payload_kg)
    return Task(moves=(move,), **over)


def _print(res, files, out) -> None:
    s = res.summary()
    w = lambda *a: print(*a, file=out)  # noqa: E731
    w(f"status: {s['status']}" + (f" ({s['reason']})" if s["reason"] else ""))
    w(f"robot: {res.task.robot().name}; scene: {s['scene']}; {len(res.task.moves)} move(s)")
    for ph in s["phases"]:
        w(f"  {ph['name']:<12s} {ph['status']:<18s} {ph['duration_s']:7.3f} s  payload {ph['payload_kg']:g} kg"
          + ("  (direct segment)" if ph["direct"] else ""))
    if res.ok:
        c = s["collision"]
        w(f"total duration: {s['duration_s']:.3f} s; verified at 1 kHz (torques, torque rate, limits); clearance "
          f">= {c['min_clearance_m'] * 1000:.1f} mm at every sample (required {c['required_m'] * 1000:.0f} mm, "
          f"binding {c['part']} to {c['obstacle']!r} in {c['phase']})")
    for v in files.values():
        w(f"wrote {v}")


def run(args) -> int:
    if not 100.0 <= args.rate_hz <= 1e4:
        raise InvalidInputError("--rate-hz", f"must be in [100, 1e4] Hz, got {args.rate_hz:g}")
    task = task_from_args(args)
    out = output_directory(args.out)
    res = plan_task(task, export_rate_hz=args.rate_hz)
    with locked_directory(out, "torso plan"):
        files = export_task_result(res, out, figures_too=not args.no_figures)
        write_view_beside(res.table, out, files, args)
    if args.json:
        print(json.dumps(dict(res.summary(), files=files)))
    else:
        _print(res, files, sys.stdout)
    return 0 if res.ok else 1
