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
from torso_planner.tasks.capability import DEFAULT_SETTINGS, CapabilitySetting, capability_map, write_csv
from torso_planner.tasks.capability_plots import plot_curves, plot_top_view
from torso_planner.execute.animation import animate_execution
from torso_planner.execute.simulate import execute
from torso_planner.errors import InvalidInputError
from torso_planner.tasks.export import export_result
from torso_planner.tasks.lift import LiftTask, solve_lift
from torso_planner.tasks.moves import read_task_table
from torso_planner.tasks.capability import capability_hint
from torso_planner.model.margins import Margins
from torso_planner.workspace.plots import plot_kinematic_workspace, plot_load_cases, save_figure
from torso_planner.cli.commands import COMMANDS


LIFT_OPTIONS = ("object_distance_m", "payload_kg", "object_azimuth_deg", "place")
"""Options of ``torso lift`` that are ``LiftTask`` fields besides the shared ones (``cli.task_args``); their
defaults are LiftTask's, so a --task file is only overridden on purpose."""


def _add_task_args(p, payload_default: float) -> None:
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
    _add_task_args(p, 10.0)
    p.set_defaults(func=run)
    d = sub.add_parser("demo", help=COMMANDS["demo"][1])
    _add_task_args(d, 10.0)
    d.set_defaults(func=run, demo=True)


DEMO_FILES = ("paper_fig3.png", "paper_fig4.png", "capability.png", "capability_top.png", "capability.csv",
              "execution.gif")
"""What ``torso demo`` writes besides the lift's files."""


def _demo_capability(task, out) -> dict:
    """The capability map of the demo (5 mm, the task's settings and the paper's region; certified,
    no planned confirmations): where else on the floor this payload could be lifted."""
    import numpy as np

    d = np.round(np.arange(0.0, 1.1 + 1e-9, 0.005), 6)
    curves = capability_map([CapabilitySetting.of_task(task), DEFAULT_SETTINGS[1]], d, step_m=0.005,
                            torso=task.robot())
    torso = task.torso_model()
    return {"capability_csv": str(write_csv(curves, out / "capability.csv")),
            "capability_png": str(plot_curves(curves, out / "capability.png")),
            "capability_top_png": str(plot_top_view(curves[0], torso.q1_range_rad, out / "capability_top.png"))}


def _demo_execution(res, out) -> dict:
    """The demo's lift executed in MuJoCo with the nominal payload, as an animation (stick figure on
    the workspace of the carried load, torque bars)."""
    run = execute(res.table, res.task.torso_model())
    return {"execution_gif": str(animate_execution(run, out / "execution.gif"))}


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

    if not 100.0 <= args.rate_hz <= 1e4:     # also rejects NaN; 1e4 Hz keeps the table below ~1 GB
        print(f"torso {args.command}: error: --rate-hz must be in [100, 1e4] Hz, got {args.rate_hz:g}", file=sys.stderr)
        return 2
    demo_figures = getattr(args, "demo", False) and not args.no_figures
    task = _task_from_args(args, LiftTask)
    out = output_directory(args.out)
    res = solve_lift(task, export_rate_hz=args.rate_hz)
    with locked_directory(out, f"torso {args.command}"):
        files = export_result(res, out, figures_too=not args.no_figures,
                              also_written=DEMO_FILES if demo_figures else ())
        if demo_figures:
            torso = task.torso_model()
            files["paper_fig4_png"] = str(plot_load_cases(torso, tau_limits_nm=torso.tau_limits_nm,
                                                          margins=Margins.none(), path=out / "paper_fig4.png"))
            files["paper_fig3_png"] = str(save_figure(plot_kinematic_workspace(torso), out / "paper_fig3.png"))
            files.update(_demo_capability(task, out))
            if res.ok:
                files.update(_demo_execution(res, out))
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
