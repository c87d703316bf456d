"""``torso lift`` (one lift-from-floor task, or a lift / pick and place in a scene with ``--scene``) and
``torso demo`` (the main job: a 10 kg lift with figures).

Examples::

    torso lift --payload-kg 10 --object-distance-m 0.5 --out out/lift
    torso lift --scene in-bin --payload-kg 10 --out out/bin
    torso lift --scene place-table --place on-table --out out/place
"""
from __future__ import annotations

import json
import math
import sys

from torso_planner.files import locked_directory, output_directory

from torso_planner.cli.task_args import add_settings_args, settings_from_args, write_view_beside
from torso_planner.errors import InvalidInputError
from torso_planner.tasks.export import export_result
from torso_planner.tasks.lift import LiftTask, solve_lift
from torso_planner.tasks.moves import read_task_table
from torso_planner.tasks.capability import capability_hint
from torso_planner.cli.commands import COMMANDS


LIFT_OPTIONS = ("object_distance_m", "payload_kg", "object_azimuth_deg", "place")
"""Options of ``torso lift`` that are ``LiftTask`` fields besides the shared ones (``cli.task_args``); their
defaults are LiftTask's, so a --task file is only overridden on purpose."""


def add_task_args(p, payload_default: float) -> None:
    """The options of ``torso lift`` (and ``torso demo``) on parser ``p``."""
    p.add_argument("--task", default=None, metavar="FILE",
                   help="start from a task file: JSON or TOML with the LiftTask fields (a trajectory.json sidecar "
                        "works too: its 'task' is used); the options below override it")
    p.add_argument("--object-distance-m", type=float, default=None,
                   help="object distance from the hip axis [m] (0.5); not with --scene (the scene places the object)")
    p.add_argument("--payload-kg", type=float, default=None, help=f"payload mass [kg] ({payload_default:g})")
    p.add_argument("--object-azimuth-deg", type=float, default=None,
                   help="object direction about the vertical [deg] (0); not with --scene")
    p.add_argument("--place", default=None, metavar="TARGET",
                   help="with --scene: place the object on this place target of the scene (pick and place)")
    add_settings_args(p, per="phase", out_default="out/lift",
                      scene_help="plan among the obstacles of a scene (a shipped name: torso scene list, or a scene "
                                 "file); its object is where the scene places it, so --object-distance-m and "
                                 "--object-azimuth-deg are refused with it (default: the empty world)")
    p.set_defaults(payload_default=payload_default)


def register(sub) -> None:
    p = sub.add_parser("lift", help=COMMANDS["lift"][1], description=__doc__)
    add_task_args(p, 10.0)
    p.set_defaults(func=run)


def _print_summary(res, files, out=None) -> None:
    out = sys.stdout if out is None else out       # not a default argument: sys.stdout may be replaced
    s = res.summary()
    w = lambda *a: print(*a, file=out)  # noqa: E731
    w(f"status: {s['status']}" + (f" ({s['reason']})" if s["reason"] else ""))
    w(f"robot: {res.task.robot().name}" + ("" if isinstance(res.task.torso, str) and res.task.torso == res.task.robot().name
                                          else f" ({res.task.torso if isinstance(res.task.torso, str) else 'task table'})"))
    where = (f"at {res.task.object_distance_m:g} m, azimuth {res.task.object_azimuth_deg:g} deg" if res.task.scene is None
             else f"in scene {res.task.scene_obj().name}")
    w(f"task: {res.task.payload_kg:g} kg {where}, "
      f"margins {res.task.margins if isinstance(res.task.margins, str) else 'custom'}, planner {res.task.planner}, seed {res.task.seed}")
    if s["grasp_tcp_m"]:
        w(f"grasp pose: TCP = ({s['grasp_tcp_m'][0]:.3f}, {s['grasp_tcp_m'][1]:.3f}) m, "
          f"clearance {res.grasp.clearance_m * 1000:.1f} mm")
    if res.task.scene is not None:
        sc = res.task.scene_obj()
        w(f"scene: {sc.name} (object at {sc.object.distance_m:.3f} m, azimuth "
          f"{math.degrees(sc.object.azimuth_rad):.0f} deg)" + (f", place on {res.task.place}" if res.task.place else ""))
        c = s.get("collision")
        if c:
            w(f"collision re-check at every sample: clearance >= {c['min_clearance_m'] * 1000:.1f} mm certified "
              f"(required {c['required_m'] * 1000:.0f} mm; binding {c['part']} to {c['obstacle']!r} in {c['phase']}); "
              f"smallest evaluated {c['min_evaluated_m'] * 1000:.1f} mm")
    for ph in s["phases"]:
        w(f"  {ph['name']:<9s} {ph['status']:<18s} {ph['duration_s']:7.3f} s  payload {ph['payload_kg']:g} kg"
          + ("  (direct segment)" if ph["direct"] else ""))
    if res.ok:
        w(f"total duration: {s['duration_s']:.3f} s; peak |tau|/limit: tau2 {s['peak_tau_ratio'][0]:.3f}, "
          f"tau3 {s['peak_tau_ratio'][1]:.3f}; verified at 1 kHz")
    t = s["timings_s"]
    w("timings: " + ", ".join(f"{k[:-2]} {v * 1000:.1f} ms" for k, v in t.items()))
    for k, v in files.items():
        w(f"wrote {v}")


def _task_from_args(args, task_cls):
    over = dict(settings_from_args(args), **{k: getattr(args, k) for k in LIFT_OPTIONS if getattr(args, k) is not None})
    if args.task:             # a task file's own values, the options on top (a new --torso brings its stand and reach)
        task = task_cls.from_dict(dict(read_task_table(args.task, "LiftTask"), **over))
    else:
        over.setdefault("payload_kg", args.payload_default)
        task = task_cls(**over)
    _refuse_object_position_in_scene(args, task)
    return task


def _refuse_object_position_in_scene(args, task) -> None:
    """In a scene the object is where the scene places it (the task records that position): an
    explicit --object-distance-m or --object-azimuth-deg would be ignored, so it is refused."""
    if task.scene_obj() is None:
        return
    for flag, value, unit in (("--object-distance-m", args.object_distance_m, "m"),
                              ("--object-azimuth-deg", args.object_azimuth_deg, "deg")):
        if value is not None:
            raise InvalidInputError(flag, f"{value:g} {unit} is not used in a scene: the scene "
                                          f"{task.scene_obj().name!r} places the object at {task.object_distance_m:g} m, "
                                          f"azimuth {task.object_azimuth_deg:g} deg; give no --object-distance-m / "
                                          f"--object-azimuth-deg with --scene"
                                          + ("" if args.scene is not None else f" (the task file {args.task} names one)"))


def run(args) -> int:
    return run_lift(args)


def run_lift(args, extra_files=None, also_written=()) -> int:
    """``torso lift``: solve, write the outputs and print the summary. ``extra_files(task, result, out)
    -> {kind: path}`` writes further files (``torso demo``'s, named in ``also_written``) after the
    lift's and before the view."""
    if not 100.0 <= args.rate_hz <= 1e4:     # also rejects NaN; 1e4 Hz keeps the table below ~1 GB
        print(f"torso {args.command}: error: --rate-hz must be in [100, 1e4] Hz, got {args.rate_hz:g}", file=sys.stderr)
        return 2
    task = _task_from_args(args, LiftTask)
    out = output_directory(args.out)
    res = solve_lift(task, export_rate_hz=args.rate_hz)
    with locked_directory(out, f"torso {args.command}"):
        files = export_result(res, out, figures_too=not args.no_figures, also_written=also_written)
        if extra_files is not None:
            files.update(extra_files(task, res, out))
        write_view_beside(res.table, out, files, args)
    hint = ""
    if res.grasp is not None and not res.grasp.feasible:
        hint = capability_hint(task)
    if args.json:
        print(json.dumps(dict(res.summary(), files=files, hint=hint)))
    else:
        _print_summary(res, files)
        if hint:
            print(f"hint: {hint}")
    return 0 if res.ok else 1
