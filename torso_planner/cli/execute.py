"""``torso execute TRAJ.csv --out DIR``: execute a planned trajectory in MuJoCo; exit 0 within tolerance, 1 not, 2 bad input.

Runs the trajectory file (``torso lift``'s ``trajectory.csv`` or any file with its columns,
including tau2_nm and tau3_nm, the feedforward) on the MuJoCo model of the robot with a
feedforward + joint PD tracking controller and the mismatch given by the flags (all seeded). The
robot: ``--torso FILE|NAME`` (a shipped name or a robot file), else the robot the file's sidecar
(``trajectory.json`` next to it) records it was planned with, else ``justin``; the MJCF is
generated from it, its motor limits saturate the actuators. The file is held to that robot before
anything is simulated (exit 2 naming the column, row and time): its TCP columns x_m, z_m must be
the robot's forward kinematics of q2, q3 within 1 mm (an explicit ``--torso`` for another robot
is refused, naming the largest mismatch and both robots), the payload in [0, 1000] kg, the joints
inside Table I up to 0.5 deg, the speeds within twice the speed limits. ``--control-rate-hz`` must
divide the 2000 Hz physics rate (0.5 ms steps): 2000 / n Hz for n = 1..200. Writes to DIR:
``executed.csv`` (the trajectory-file format plus commands, feedforward, plan and saturation
flags; with ``--repulsion`` also the safety layer's torque and the boundary distance), ``execution.json`` (metrics, status, settings), ``execution.png`` (planned vs executed
torques and TCP path), ``model.xml`` (the MJCF it ran on) and, with ``--gif``, ``execution.gif``.

Within tolerance means: TCP tracking error <= ``--tcp-tol-mm`` (5 mm), motors saturated for at
most ``--saturation-tol-ms`` (0 ms), joints inside Table I up to ``--table1-tol-deg`` (0 deg), and,
when the sidecar records a scene, no robot-scene contact.

A task planned in a scene (its sidecar records the scene, the phases and the payload holds) is
executed among the scene's solids (``torso_planner.execute.scene_geoms``): MuJoCo checks the robot's
collision solids (``link_l2``, ``link_l3``, ``chest`` and the held ``payload``, the planner's own)
against ``solid:<name>``, the ``floor`` and the object, phase by phase like ``torso check``, with its
own collision routines; every penetration is reported (steps, pairs, depth) and fails the run.
``--no-contacts`` executes without the scene.

``--repulsion`` adds the safety layer (``torso_planner.execute.safety``): the paper's repulsion field (eq.
16-24, ``control/``) of the planned load case on top of the tracking command. It is exactly zero
while the measured TCP is farther than ``--repulsion-start-mm`` (5 mm) from every boundary of the
paper's workspace, pushes with up to ``--repulsion-force-n`` (50 N) at the boundary, damps along
its direction (``--repulsion-damping``, 0.3), and never moves a motor's command beyond its torque
limit (nor further beyond it than the tracking command already was). It costs about 0.1 ms per tick.
"""
from __future__ import annotations

import math
import sys
from pathlib import Path

from torso_planner.errors import InvalidInputError, TrajectoryFileError
from torso_planner.cli.robot_arg import add_torso_argument
from torso_planner.execute.controller import Gains
from torso_planner.execute.mismatch import Friction, Mismatch, SensorNoise
from torso_planner.execute.safety import Repulsion
from torso_planner.execute.verdict import Tolerances
from torso_planner.cli.robot_arg import resolve
from torso_planner.files import locked_directory, output_directory
from torso_planner.verify.table import TrajectoryTable
from torso_planner.execute.files import (recorded_contact_scene, recorded_robot, write_executed_csv,
                                         write_metrics_json, write_mjcf)
from torso_planner.execute.figures import execution_figure
from torso_planner.execute.reference import table_problem, tcp_mismatch
from torso_planner.execute.simulate import control_substeps, execute
from torso_planner.execute.animation import animate_execution
from torso_planner.cli.commands import COMMANDS
from torso_planner.view.page import write_view

_FLAGS = {
    "payload_actual_kg": "--payload-actual-kg", "friction_viscous_nms_rad": "--friction-viscous",
    "friction_coulomb_nm": "--friction-coulomb", "noise_q_rad": "--noise-rad", "noise_dq_rad_s": "--noise-rad-s",
    "delay_s": "--delay-ms", "seed": "--seed", "tcp_error_m": "--tcp-tol-mm", "saturation_s": "--saturation-tol-ms",
    "table1_rad": "--table1-tol-deg", "bandwidth_hz": "--bandwidth-hz", "damping_ratio": "--damping-ratio",
    "hold_s": "--hold-s", "control_rate_hz": "--control-rate-hz", "tau1_limit_nm": "--tau1-limit-nm",
    "repulsion_force_n": "--repulsion-force-n", "repulsion_start_m": "--repulsion-start-mm",
    "repulsion_damping_ratio": "--repulsion-damping",
}
"""Library argument name -> the flag that sets it (errors name the flag)."""

OUTPUT_FILES = ("executed.csv", "execution.json", "execution.png", "model.xml", "execution.gif")


def register(sub) -> None:
    p = sub.add_parser("execute", help=COMMANDS["execute"][1], description=__doc__)
    p.add_argument("trajectory", help="trajectory CSV (t_s, phase, payload_kg, x_m, z_m, q*, dq*, ddq*, tau2_nm, tau3_nm)")
    p.add_argument("--out", required=True, help="output directory")
    p.add_argument("--no-view", action="store_true",
                   help="do not write view.html (the interactive page of the plan with the executed path beside it)")
    add_torso_argument(p, default=None, default_text="the robot recorded in the trajectory's sidecar, trajectory.json "
                                                     "next to it, else justin; an explicit robot must match the "
                                                     "file's TCP columns within 1 mm")
    g = p.add_argument_group("mismatch (all seeded)")
    g.add_argument("--payload-actual-kg", type=float, default=None,
                   help="mass really attached at the grasp [kg] (default: the file's payload)")
    g.add_argument("--friction-viscous", type=float, nargs="+", default=[0.0], metavar="NMS_RAD",
                   help="viscous joint friction on q1..q3 [N m s/rad]: one value or three (default 0)")
    g.add_argument("--friction-coulomb", type=float, nargs="+", default=[0.0], metavar="NM",
                   help="Coulomb joint friction on q1..q3 [N m]: one value or three (default 0)")
    g.add_argument("--noise-rad", type=float, default=0.0, help="std of the q measurement noise [rad] (0)")
    g.add_argument("--noise-rad-s", type=float, default=0.0, help="std of the dq measurement noise [rad/s] (0)")
    g.add_argument("--delay-ms", type=float, default=0.0,
                   help="measurement-to-torque delay [ms], 0-100, rounded to the 0.5 ms physics step (0)")
    g.add_argument("--seed", type=int, default=0, help="seed of the noise (0)")
    t = p.add_argument_group("tolerances")
    t.add_argument("--tcp-tol-mm", type=float, default=5.0, help="largest TCP tracking error accepted [mm] (5)")
    t.add_argument("--saturation-tol-ms", type=float, default=0.0, help="longest saturation accepted [ms] (0)")
    t.add_argument("--table1-tol-deg", type=float, default=0.0, help="largest Table I excursion accepted [deg] (0)")
    c = p.add_argument_group("controller and simulation")
    c.add_argument("--bandwidth-hz", type=float, default=5.0, help="PD bandwidth [Hz] (5, critically damped)")
    c.add_argument("--damping-ratio", type=float, default=1.0, help="PD damping ratio (1)")
    c.add_argument("--control-rate-hz", type=float, default=1000.0,
                   help="controller rate [Hz]: its period must be a whole number n of the 0.5 ms physics steps, "
                        "so 2000 / n Hz for n = 1..200: 2000, 1000, 666.667, 500, 400, ..., 20, 10 (1000)")
    c.add_argument("--hold-s", type=float, default=0.0, help="hold the final pose this long after the end [s] (0)")
    c.add_argument("--tau1-limit-nm", type=float, default=None,
                   help="q1 motor limit [N m] (default: the largest |tau2| limit; the paper gives none)")
    r = p.add_argument_group("safety layer (the paper's repulsion field, off by default)")
    r.add_argument("--repulsion", action="store_true",
                   help="add the repulsion field of the planned load case to the command near the workspace "
                        "boundary (never beyond the torque limits)")
    r.add_argument("--repulsion-force-n", type=float, default=50.0, help="force at the boundary [N] (50)")
    r.add_argument("--repulsion-start-mm", type=float, default=5.0,
                   help="distance from the boundary where the field starts [mm] (5)")
    r.add_argument("--repulsion-damping", type=float, default=0.3,
                   help="damping ratio along the repulsion direction (0.3)")
    p.add_argument("--no-contacts", action="store_true",
                   help="execute without the scene the sidecar records (no robot-scene contact check)")
    p.add_argument("--gif", action="store_true", help="also write execution.gif (stick figure + torque bars, 20 fps)")
    p.set_defaults(func=run)


def _per_joint(values, flag: str):
    if len(values) not in (1, 3):
        raise InvalidInputError(flag, f"expected one value or three (q1, q2, q3), got {len(values)}")
    return values[0] if len(values) == 1 else tuple(values)


def _scaled(value, factor: float):
    """``value * factor`` for finite values; NaN/inf pass through unchanged (so the error shows them)."""
    return value * factor if value is not None and math.isfinite(value) else value


def _build(args):
    """The library objects from the flags; InvalidInputError names the flag."""

    try:
        torso = None if args.torso is None else resolve(args.torso)
        control_substeps(args.control_rate_hz)
        kw = dict(payload_actual_kg=args.payload_actual_kg,
                  friction=Friction(_per_joint(args.friction_viscous, "--friction-viscous"),
                                    _per_joint(args.friction_coulomb, "--friction-coulomb")),
                  noise=SensorNoise(args.noise_rad, args.noise_rad_s), delay_s=_scaled(args.delay_ms, 1e-3),
                  seed=args.seed, gains=Gains(args.bandwidth_hz, args.damping_ratio),
                  tolerances=Tolerances(_scaled(args.tcp_tol_mm, 1e-3), _scaled(args.saturation_tol_ms, 1e-3),
                                        _scaled(args.table1_tol_deg, math.pi / 180.0)),
                  control_rate_hz=args.control_rate_hz, hold_s=args.hold_s, tau1_limit_nm=args.tau1_limit_nm,
                  repulsion=Repulsion(args.repulsion_force_n, _scaled(args.repulsion_start_mm, 1e-3),
                                      args.repulsion_damping) if args.repulsion else None)
        # validate the payload, delay and seed now, before the file is read (execute() does it again)
        Mismatch(payload_actual_kg=kw["payload_actual_kg"], friction=kw["friction"], noise=kw["noise"],
                 delay_s=kw["delay_s"], seed=kw["seed"])
    except InvalidInputError as exc:
        raise _flagged(exc) from None
    return torso, kw


def _flagged(exc: InvalidInputError) -> InvalidInputError:
    base = exc.argument.split("[")[0]
    flag = _FLAGS.get(base)
    if flag is None:
        return exc
    detail = exc.detail
    if flag in ("--delay-ms", "--tcp-tol-mm", "--saturation-tol-ms", "--table1-tol-deg", "--repulsion-start-mm"):
        detail += f" (after converting {flag} to SI units)"
    return InvalidInputError(flag + exc.argument[len(base):], detail)


def _print_summary(res, path) -> None:
    m, mm = res.metrics, res.mismatch
    w = print
    w(f"executed {path}: {m.ticks} ticks, {m.duration_s:.3f} s on {res.torso.name} (MuJoCo, implicitfast "
      f"{res.timestep_s * 1e3:g} ms, controller {res.control_rate_hz:g} Hz, PD {res.gains.bandwidth_hz:g} Hz, "
      f"zeta {res.gains.damping_ratio:g}) in {res.timings['total_s']:.2f} s")
    w(f"mismatch: payload planned {m.payload_planned_kg:g} kg, actual {m.payload_actual_kg:g} kg; friction viscous "
      f"{list(mm.friction.viscous_nms_rad)} N m s/rad, Coulomb {list(mm.friction.coulomb_nm)} N m; noise "
      f"{mm.noise.q_rad:g} rad, {mm.noise.dq_rad_s:g} rad/s; delay {mm.delay_s * 1e3:g} ms ({res.delay_steps} "
      f"steps); seed {mm.seed}")
    w(f"tracking: max TCP error {m.max_tcp_error_m * 1e3:.3f} mm (RMS {m.rms_tcp_error_m * 1e3:.3f}, final "
      f"{m.final_tcp_error_m * 1e3:.3f}); max joint error q1..q3 "
      + ", ".join(f"{math.degrees(v):.3f}" for v in m.max_joint_error_rad) + " deg")
    w("saturation: " + ", ".join(f"tau{i + 1} {v * 1e3:.0f} ms" for i, v in enumerate(m.saturation_time_s))
      + f" (any {m.saturation_time_any_s * 1e3:.0f} ms); peak |tau|/limit commanded "
      + " ".join(f"{v:.3f}" for v in m.peak_commanded_ratio) + ", applied "
      + " ".join(f"{v:.3f}" for v in m.peak_applied_ratio) + ", planned " + " ".join(f"{v:.3f}" for v in m.planned_peak_ratio))
    t1 = "inside" if m.table1_excursion_rad == 0 else (f"outside by up to {math.degrees(m.table1_excursion_rad):.3f} deg "
                                                     f"for {m.table1_time_s * 1e3:.0f} ms")
    w(f"Table I: {t1}; workspace of the carried load (no margins): min clearance "
      f"{m.workspace_min_clearance_m * 1e3:.1f} mm ({m.workspace_binding}), outside for "
      f"{m.workspace_time_outside_s * 1e3:.0f} ms (planned path: {m.planned_min_clearance_m * 1e3:.1f} mm); "
      f"coupling |q2+q3+q4| <= {m.coupling_max_rad:.1e} rad")
    if res.repulsion is not None:
        rs, rp = res.safety_summary(), res.repulsion
        dmin = rs["min_boundary_distance_m"]
        w(f"safety layer (repulsion {rp.f_max_n:g} N from {rp.d_start_m * 1e3:g} mm, damping {rp.damping_ratio:g}): "
          f"acted for {rs['active_s'] * 1e3:.0f} ms ({rs['active_ticks']} ticks), largest added torque "
          + " ".join(f"{v:.2f}" for v in rs["max_abs_torque_nm"]) + " N m (tau1..tau3); closest boundary "
          + ("n/a" if dmin is None else f"{dmin * 1e3:.1f} mm"))
    if res.contacts is not None:
        _print_contacts(res.contacts)
    tol = res.tolerances
    if res.ok:
        w(f"WITHIN TOLERANCE: TCP error <= {tol.tcp_error_m * 1e3:g} mm, saturation <= {tol.saturation_s * 1e3:g} ms, "
          f"Table I excursion <= {math.degrees(tol.table1_rad):g} deg"
          + (", no robot-scene contact" if res.contacts is not None else ""))
    else:
        w(f"NOT WITHIN TOLERANCE ({res.status}): {res.reason}")


def _print_contacts(c) -> None:
    """The contact check: one line, and one CONTACT line per penetrating pair."""
    near = ("no pair within " f"{c.band_m * 1e3:g} mm" if c.min_distance_m is None else
            f"closest {c.closest[0]} - {c.closest[1]} {c.min_distance_m * 1e3:.1f} mm")
    print(f"contacts in scene {c.scene!r} (MuJoCo): {c.contact_steps} of {c.checked_steps} steps, "
          f"{len(c.pairs)} pair(s), deepest penetration {c.max_penetration_m * 1e3:.2f} mm; {near}")
    for p in c.pairs:
        print(f"CONTACT: {p.robot} - {p.obstacle}: penetrates by up to {p.max_penetration_m * 1e3:.2f} mm for "
              f"{p.steps} steps ({p.steps * c.timestep_s * 1e3:.1f} ms) from t = {p.first_t_s:.3f} s ({p.phase})")


def _robot(args, explicit, table):
    """The robot to execute ``table`` on (``--torso``, else the sidecar's, else justin), held to the
    file: its forward kinematics must match the TCP columns, and every cell must be plausible for it."""
    recorded, sidecar = recorded_robot(args.trajectory)
    torso = explicit if explicit is not None else recorded if recorded is not None else resolve(None)
    problem = tcp_mismatch(table, torso)
    if problem is not None:
        if explicit is not None:
            where = (f"its sidecar {sidecar} records the robot {recorded.name!r}: run without --torso to use it"
                     if recorded is not None else f"it has no sidecar ({sidecar}) recording its robot: pass the "
                                                  f"robot it was planned with (or was the file edited?)")
            raise InvalidInputError("--torso", f"{args.torso} (robot {explicit.name!r}) does not fit "
                                               f"{args.trajectory}: {problem}; {where}")
        where = (f"that is the robot its sidecar {sidecar} records: the file was edited or does not belong to "
                 f"this sidecar" if recorded is not None else
                 f"it has no sidecar ({sidecar}) recording its robot: a file planned for another robot needs "
                 f"--torso FILE|NAME (else its x_m, z_m or q2, q3 were edited)")
        raise TrajectoryFileError(args.trajectory, f"{problem}; {where}")
    problem = table_problem(table, torso)
    if problem is not None:
        raise TrajectoryFileError(args.trajectory, problem)
    return torso


def run(args) -> int:
    explicit, kw = _build(args)
    table = TrajectoryTable.read_csv(args.trajectory)
    torso = _robot(args, explicit, table)
    scene = None if args.no_contacts else recorded_contact_scene(args.trajectory, torso)
    out = output_directory(args.out)
    try:
        res = execute(table, torso, scene=scene, **kw)
    except InvalidInputError as exc:
        raise _flagged(exc) from None
    with locked_directory(out, f"torso {args.command}"):
        files = {"executed_csv": write_executed_csv(res, out / "executed.csv")}
        files["execution_json"] = write_metrics_json(res, out / "execution.json", trajectory=str(args.trajectory))
        files["model_xml"] = write_mjcf(res, out / "model.xml")
        files["execution_png"] = execution_figure(res, out / "execution.png")
        gif = Path(out) / "execution.gif"
        if args.gif:
            files["execution_gif"] = animate_execution(res, gif)
        else:
            gif.unlink(missing_ok=True)    # a stale GIF of an earlier run would not match these files
        view = Path(out) / "view.html"
        if args.no_view:
            view.unlink(missing_ok=True)
        else:
            files["view_html"] = write_view(args.trajectory, view, executed_csv=out / "executed.csv")
    _print_summary(res, args.trajectory)
    for v in files.values():
        print(f"wrote {v}")
    sys.stdout.flush()
    return 0 if res.ok else 1
