"""``torso check TRAJ.csv [TRAJ.csv ...]``: re-verify trajectory files; exit 0 valid, 1 invalid, 2 unreadable.

Several files are checked in one process, each in turn with the same flags (and its own sidecar), so a
CI job pays the start-up once; the exit code is the worst of the files' (2 when any file could not be
read, else 1 when any is not valid), and ``--junit`` writes one test suite per file.

A trajectory planned in a scene (``torso lift --scene``) is also checked for collision clearance at
every sample against the scene its sidecar names (or ``--scene FILE|NAME``; when the named scene file
is not found from here, against the scene table the sidecar records, and the output says so). When
the collisions of a scene task cannot be checked (no sidecar for a file with the phases of a scene
task, or a recorded scene table that lacks a solid its own [family] record implies) the verdict says
so and the exit code is 1; ``--no-collision`` asks explicitly for a check without collisions.

The robot, limits and payloads come from the flags, else from the ``.json`` sidecar next to the
file (it records the robot description the trajectory was planned for), else from the default
robot ``justin`` (a sidecar can only tighten the robot's limits); the output says which were
applied and where they came from.
"""
from __future__ import annotations

import math
import sys
from dataclasses import replace
from pathlib import Path

from torso_planner import verify
from torso_planner.cli.robot_arg import add_torso_argument
from torso_planner.verify.check import check_file
from torso_planner.verify.check_basis import NO_COLLISION
from torso_planner.verify.file_checks import COLLISION_FAMILY
from torso_planner.verify.report import Violation
from torso_planner.verify.sidecar import LIFT_PHASES, PLACE_PHASES
from torso_planner.verify.table import TrajectoryTable
from torso_planner.cli.commands import COMMANDS
from torso_planner.errors import TorsoError


def register(sub) -> None:
    p = sub.add_parser("check", help=COMMANDS["check"][1],
                       description=__doc__)
    p.add_argument("trajectory", nargs="+", metavar="TRAJ.csv",
                   help="trajectory CSV written by `torso lift` or `torso plan` (or any file with its columns); "
                        "several are checked in turn")
    p.add_argument("--payload-kg", type=float, default=None,
                   help="check every row with this payload [kg] instead of the file's column and the sidecar's task")
    p.add_argument("--tau-limit-nm", type=float, default=None,
                   help="symmetric tau2/tau3 limit [N m] (default: the robot's, tightened by the sidecar's)")
    p.add_argument("--accel-limit-rad-s2", type=float, default=None,
                   help="symmetric joint acceleration limit q1..q3 [rad/s^2] (default: the sidecar task's, else none)")
    add_torso_argument(p, default=None, default_text="the robot recorded in the sidecar, else justin")
    p.add_argument("--scene", default=None, metavar="FILE|NAME",
                   help="for a task planned in a scene: check the clearance at every sample against this scene "
                        "(default: the sidecar task's scene, which must equal the scene table the sidecar records; "
                        "the recorded table when the task's scene file is not found from here)")
    p.add_argument("--no-collision", action="store_true",
                   help="check without the collision clearance to a scene, on purpose: without it a file that "
                        "needs a collision check that cannot be made (the phases of a scene task but no sidecar, "
                        "or a recorded scene that lacks solids of its [family] record) is not VALID (exit 1)")
    r = p.add_argument_group("robustness (default: the sidecar task's; without one, the nominal model only)")
    r.add_argument("--robust", choices=("none",), default=None, help="'none': check the nominal model only")
    r.add_argument("--payload-tolerance-kg", type=float, default=None,
                   help="every payload within +- this of each row's non-zero payload must be inside the limits [kg]")
    r.add_argument("--force-margin-n", type=float, default=None, help="bound on an external force at the TCP [N]")
    r.add_argument("--headroom-nm", type=float, default=None, help="torque kept free on every motor limit [N m]")
    p.add_argument("--torque-rate-limit-nm-s", type=float, default=None,
                   help="bound on |d tau/dt| of the recomputed tau2, tau3 [N m/s] (default: the sidecar task's, else none)")
    p.add_argument("--junit", default=None, metavar="XML",
                   help="also write a JUnit XML report (one test suite per file, one test case per check family)")
    p.add_argument("--max-violations", type=int, default=10, help="how many violations to print (>= 0)")
    p.add_argument("--min-rate-hz", type=float, default=100.0,
                   help="coarsest sampling that can be verified between samples [Hz] (default 100)")
    p.add_argument("--no-sidecar", action="store_true",
                   help="ignore the .json sidecar next to the file (its robot, limits, task payload and phases)")
    p.set_defaults(func=run)


def _error(msg: str) -> int:
    print(f"torso check: error: {msg}", file=sys.stderr)
    return 2


SCENE_ONLY_PHASES = tuple(p for p in PLACE_PHASES if p not in LIFT_PHASES)
"""Phases only a task planned in a scene has: lift-off, carry, set-down, release, return."""


def scene_phases_unchecked(basis, path) -> str | None:
    """Why collisions were not checked for a file without a sidecar whose phases are a scene task's
    (lift-off, carry, ...): no scene is known. None when there is a sidecar, a scene, or --no-collision."""
    if basis.sidecar is not None or basis.no_collision or basis.scene is not None:
        return None
    found = [str(p) for p in dict.fromkeys(TrajectoryTable.read_csv(path).phase.tolist()) if p in SCENE_ONLY_PHASES]
    if not found:
        return None
    what = f"phases {', '.join(found)} are" if len(found) > 1 else f"phase {found[0]} is"
    return f"the file's {what} of a task planned in a scene, but without its sidecar no scene is known"


def _unchecked(res, reason: str):
    """``res`` marked not ok by one collision-family entry saying why collisions were not checked."""
    v = Violation(0.0, "collision unchecked", 1.0, f"collisions were not checked: {reason}", family=COLLISION_FAMILY)
    checks = dict(res.checks)
    checks[COLLISION_FAMILY] = checks.get(COLLISION_FAMILY, 0) + 1
    return replace(res, ok=False, violations=(v,) + res.violations, checks=checks,
                   basis=replace(res.basis, collision_unchecked=reason))


def run(args) -> int:
    if args.junit and not Path(args.junit).resolve().parent.is_dir():
        return _error(f"--junit: directory of {args.junit} does not exist")
    if not (0.0 < args.min_rate_hz <= 1e6) or not (0 <= args.max_violations <= 10 ** 6):
        return _error("--min-rate-hz must be in (0, 1e6] Hz and --max-violations in [0, 1e6]")
    for flag, v in (("--tau-limit-nm", args.tau_limit_nm), ("--accel-limit-rad-s2", args.accel_limit_rad_s2),
                    ("--torque-rate-limit-nm-s", args.torque_rate_limit_nm_s)):
        if v is not None and not (0.0 < v < math.inf):
            return _error(f"{flag} must be a positive finite number, got {v:g}")
    if args.no_collision and args.scene is not None:
        return _error(f"--no-collision checks without a scene, --scene {args.scene} against one: give one of them")
    entries = []
    many = len(args.trajectory) > 1
    for path in args.trajectory:
        entries.append((path, _check_one(args, path, many)))
        if many and not isinstance(entries[-1][1], str):
            print()
    codes = [2 if isinstance(res, str) else 0 if res.ok else 1 for _, res in entries]
    if many:
        print(f"{len(entries)} files: {codes.count(0)} valid, {codes.count(1)} not valid, "
              f"{codes.count(2)} not checked (unreadable or bad input)")
    if args.junit:
        try:
            verify.write_junit(entries, args.junit)     # loaded here, on first use
        except OSError as exc:
            return _error(f"--junit: cannot write {args.junit}: {exc.strerror or exc}")
        print(f"wrote {args.junit}")
    return max(codes)


def _check_one(args, path: str, many: bool = False):
    """Check one file and print its verdict: its ``CheckResult``, or the message of the error (printed to
    stderr, prefixed with the file when several are checked and the message does not name it) that
    stopped it -- an unreadable file, a sidecar or scene that cannot be used, a file system error."""
    try:
        res = check_file(path, args.torso, payload_kg=args.payload_kg, use_sidecar=not args.no_sidecar,
                         tau_limit_nm=args.tau_limit_nm, accel_limit_rad_s2=args.accel_limit_rad_s2,
                         min_rate_hz=args.min_rate_hz, robust=False if args.robust == "none" else None,
                         payload_tolerance_kg=args.payload_tolerance_kg, force_margin_n=args.force_margin_n,
                         headroom_nm=args.headroom_nm,
                         torque_rate_limit_nm_s=args.torque_rate_limit_nm_s,
                         scene=NO_COLLISION if args.no_collision else args.scene)
        unchecked = res.basis.collision_unchecked or scene_phases_unchecked(res.basis, path)
    except (TorsoError, OSError) as exc:
        msg = str(exc) if isinstance(exc, TorsoError) else f"{exc.strerror or exc}: {exc.filename or path}"
        if many and path not in msg:
            msg = f"{path}: {msg}"
        print(f"torso check: error: {msg}", file=sys.stderr)
        return msg
    passed = res.ok
    if unchecked:
        res = _unchecked(res, unchecked)
    r, basis = res.report, res.basis
    print(f"{path}: {res.n_samples} samples, peak |tau|/limit = {r.tau_ratios[0]:.3f} (tau2), "
          f"{r.tau_ratios[1]:.3f} (tau3), peak speed ratio {r.max_speed_ratio:.3f}")
    print("checked against:")
    for line in basis.describe():
        print(f"  {line}")
    if res.ok:
        print("VALID: joint limits, coupling, speeds and rest at the ends, recomputed torques, torque columns, "
              "payload, phases, sampling and q/dq/ddq/TCP consistency all pass"
              + ("; collision clearance to the scene at every sample" if basis.scene is not None else "")
              + ("; collisions NOT checked (--no-collision)" if basis.no_collision else ""))
    elif passed:
        print(f"NOT VALID: collisions were not checked: {unchecked}. Every other check passes (joint limits, "
              f"coupling, speeds, torques, payload, phases, sampling, consistency); give --no-collision to accept "
              f"a check without collisions")
    else:
        n = len(res.violations)
        print(f"INVALID: {n} violation(s) (showing {min(n, args.max_violations)}) in the checks "
              + ", ".join(f"{k}={v}" for k, v in res.checks.items() if v))
        for v in res.violations[: args.max_violations]:
            print(f"  t = {v.time_s:8.3f} s  {v.constraint:<24s} by {v.amount:.4g}: {v.message}")
    for note in res.notes:
        print(f"note: {note}")
    return res
