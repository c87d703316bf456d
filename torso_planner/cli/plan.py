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
from torso_planner.cli.robot_arg import add_torso_argument
from torso_planner.errors import InvalidInputError
from torso_planner.files import locked_directory, output_directory
from torso_planner.tasks.move_export import export_task_result
from torso_planner.tasks.moves import Move, Task, load_task_file, parse_pose
from torso_planner.tasks.plan_moves import plan_task

SETTINGS = ("scene", "torso", "margins", "payload_tolerance_kg", "transfer_dwell_s", "planner", "seed", "time_limit_s",
            "tau_limit_nm", "accel_limit_rad_s2", "gridpoints", "objective")
"""Options that override a task file's field of the same name."""


def _rate_arg(text: str):
    if text.strip().lower() == "none":
        return "none"
    return float(text)


def register(sub) -> None:
    p = sub.add_parser("plan", help=COMMANDS["plan"][1], description=__doc__)
    p.add_argument("--start", default=None, metavar="X,Z[,Q1_DEG]", help="start pose of the move [m, m, deg]")
    p.add_argument("--goal", default=None, metavar="X,Z[,Q1_DEG]", help="goal pose of the move [m, m, deg]")
    p.add_argument("--payload-kg", type=float, default=None, help="payload carried during the move [kg] (0)")
    p.add_argument("--task", default=None, metavar="FILE", help="a task file with a list of moves (TOML or JSON)")
    p.add_argument("--scene", default=None, metavar="FILE|NAME", help="plan among a scene's obstacles (torso scene "
                   "list; default: the empty world, the floor only)")
    add_torso_argument(p, default=None, default_text="the task file's, else justin")
    p.add_argument("--margins", default=None, help="safety margins: default | none")
    p.add_argument("--robust", choices=("default", "none"), default=None,
                   help="default: robust retiming (payload interval, force margin, headroom); none: nominal only")
    p.add_argument("--payload-tolerance-kg", type=float, default=None,
                   help="the payloads are known to +- this [kg] (default 10 %% of each)")
    p.add_argument("--torque-rate-limit-nm-s", type=_rate_arg, default=None, metavar="N_M_PER_S|none",
                   help="bound on |d tau/dt| everywhere [N m/s] (default: 2000 with robust retiming)")
    p.add_argument("--transfer-dwell-s", type=float, default=None,
                   help="dwell at rest where the payload changes between moves [s] (0.5)")
    p.add_argument("--planner", default=None, help="OMPL planner (RRTConnect)")
    p.add_argument("--objective", default=None, choices=("duration", "length"), help="OMPL optimization objective")
    p.add_argument("--seed", type=int, default=None, help="random seed (0)")
    p.add_argument("--time-limit-s", type=float, default=None, help="planning time limit per move [s] (1)")
    p.add_argument("--tau-limit-nm", type=float, default=None, help="symmetric tau2/tau3 limit [N m] (the robot's)")
    p.add_argument("--accel-limit-rad-s2", type=float, default=None, help="joint acceleration limit [rad/s^2]")
    p.add_argument("--gridpoints", type=int, default=None, help="TOPP-RA gridpoints per move (200)")
    p.add_argument("--rate-hz", type=float, default=1000.0, help="CSV sample rate [Hz] (100-10000; 1000)")
    p.add_argument("--out", default="out/plan", help="output directory")
    p.add_argument("--json", action="store_true", help="print the summary as one JSON object")
    p.add_argument("--no-figures", action="store_true", help="write only the CSV and JSON")
    p.set_defaults(func=run)


def task_from_args(args) -> Task:
    """The ``Task`` of the command line: a task file with the options on top, or one move."""
    over = {k: getattr(args, k) for k in SETTINGS if getattr(args, k) is not None}
    if args.robust is not None:
        over["robust"] = args.robust == "default"
    if args.torque_rate_limit_nm_s is not None:
        over["torque_rate_limit_nm_s"] = None if args.torque_rate_limit_nm_s == "none" else args.torque_rate_limit_nm_s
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
    if args.json:
        print(json.dumps(dict(res.summary(), files=files)))
    else:
        _print(res, files, sys.stdout)
    return 0 if res.ok else 1
