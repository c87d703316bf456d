"""``torso check TRAJ.csv``: re-verify a trajectory file; exit 0 valid, 1 invalid, 2 unreadable."""
from __future__ import annotations

import sys
from pathlib import Path

from feasibility import Torso
from feasibility.errors import TorsoError


def register(sub) -> None:
    p = sub.add_parser("check", help="re-verify a trajectory CSV (exit 0 valid, 1 invalid, 2 unreadable)",
                       description=__doc__)
    p.add_argument("trajectory", help="trajectory CSV written by `torso lift` (or any file with its columns)")
    p.add_argument("--payload-kg", type=float, default=None, help="override the file's payload_kg column")
    p.add_argument("--tau-limit-nm", type=float, default=None, help="symmetric tau2/tau3 limit [N m] (default: preset)")
    p.add_argument("--torso", default="justin", help="torso preset (default: justin)")
    p.add_argument("--junit", default=None, metavar="XML", help="also write a JUnit XML report")
    p.add_argument("--max-violations", type=int, default=10, help="how many violations to print (>= 0)")
    p.add_argument("--min-rate-hz", type=float, default=100.0,
                   help="coarsest sampling that can be verified between samples [Hz] (default 100)")
    p.add_argument("--no-sidecar", action="store_true",
                   help="ignore the .json sidecar next to the file (its torque limits and task payload)")
    p.set_defaults(func=run)


def run(args) -> int:
    from .check import check_file, write_junit

    try:
        torso = Torso.preset(args.torso)
        lim = args.tau_limit_nm
        if lim is not None and not lim > 0:
            print(f"torso check: error: --tau-limit-nm must be > 0, got {lim:g}", file=sys.stderr)
            return 2
        if args.junit and not Path(args.junit).resolve().parent.is_dir():
            print(f"torso check: error: --junit: directory of {args.junit} does not exist", file=sys.stderr)
            return 2
        if not (args.min_rate_hz > 0 and args.min_rate_hz < float("inf")) or args.max_violations < 0:
            print("torso check: error: --min-rate-hz must be a positive number and --max-violations >= 0",
                  file=sys.stderr)
            return 2
        res = check_file(args.trajectory, torso, payload_kg=args.payload_kg, use_sidecar=not args.no_sidecar,
                         tau_limits_nm=None if lim is None else ((-lim, lim), (-lim, lim)),
                         min_rate_hz=args.min_rate_hz)
    except TorsoError as exc:
        print(f"torso check: error: {exc}", file=sys.stderr)
        return 2
    r = res.report
    print(f"{args.trajectory}: {res.n_samples} samples, peak |tau|/limit = {r.tau_ratios[0]:.3f} (tau2), "
          f"{r.tau_ratios[1]:.3f} (tau3), peak speed ratio {r.max_speed_ratio:.3f}")
    if res.ok:
        print("VALID: joint limits, coupling, speeds and rest at the ends, recomputed torques, torque columns, "
              "payload, sampling and q/dq/ddq/TCP consistency all pass")
    else:
        n = len(res.violations)
        print(f"INVALID: {n} violation(s) (showing {min(n, args.max_violations)}) in the checks "
              + ", ".join(f"{k}={v}" for k, v in res.checks.items() if v))
        for v in res.violations[: args.max_violations]:
            print(f"  t = {v.time_s:8.3f} s  {v.constraint:<24s} by {v.amount:.4g}: {v.message}")
    for note in res.notes:
        print(f"note: {note}")
    if args.junit:
        write_junit(res, args.junit, args.trajectory)
        print(f"wrote {args.junit}")
    return 0 if res.ok else 1
