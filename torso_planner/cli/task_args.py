"""The options every planning command shares (``torso lift``, ``torso demo``, ``torso plan``): the robot,
the margins, the robustness, the planner and the retiming settings, and how they become task fields."""
from __future__ import annotations

import argparse

from torso_planner import view
from torso_planner.cli.robot_arg import add_torso_argument


def rate_arg(text: str):
    """``--torque-rate-limit-nm-s``: a number, or ``none`` (no bound; stored as a sentinel for the task)."""
    if text.strip().lower() == "none":
        return "none"
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number [N m/s] or 'none', got {text!r}") from None


def add_settings_args(p, *, per: str, scene_help: str, out_default: str) -> None:
    """Add the shared options to parser ``p`` (``per``: what a planning time limit applies to)."""
    p.add_argument("--payload-tolerance-kg", type=float, default=None,
                   help="the payload is known to +- this [kg] (default 10 %% of the payload); the motions are "
                        "retimed for every payload in the interval")
    p.add_argument("--torque-rate-limit-nm-s", type=rate_arg, default=None, metavar="N_M_PER_S|none",
                   help="bound on |d tau/dt| of tau2, tau3 everywhere [N m/s]: continuous torques, rest "
                        "to rest with zero acceleration (default: 2000 with robust retiming; none: no bound)")
    p.add_argument("--robust", dest="robust", choices=("default", "none"), default=None, type=str,
                   help="default: robust retiming (payload interval, the margins' force_margin_n as an external "
                        "force bound and tau_margin_nm as controller headroom); none: time-optimal for the "
                        "nominal model only")
    p.add_argument("--scene", default=None, metavar="FILE|NAME", help=scene_help)
    p.add_argument("--objective", default=None, choices=("duration", "length"),
                   help="the OMPL optimization objective in a scene (with an optimizing planner such as RRTstar "
                        "or BITstar): duration (an estimate of the retimed duration) or length")
    add_torso_argument(p, default=None, default_text="the task file's, else justin")
    p.add_argument("--tau-limit-nm", type=float, default=None, help="symmetric tau2/tau3 limit [N m] (the robot's)")
    p.add_argument("--margins", default=None, help="safety margins: default | none (exactly the paper's region)")
    p.add_argument("--planner", default=None, help="OMPL planner: RRTConnect (default), RRTstar, BITstar, ...")
    p.add_argument("--seed", type=int, default=None, help="random seed (0)")
    p.add_argument("--time-limit-s", type=float, default=None, help=f"planning time limit per {per} [s] (1)")
    p.add_argument("--gridpoints", type=int, default=None, help=f"TOPP-RA gridpoints per {per} (200)")
    p.add_argument("--retime", dest="retime_method", default=None, choices=("optimal", "smooth"),
                   help="torque-rate limited retiming: optimal (near time-optimal linear programs, default) or "
                        "smooth (TOPP-RA's law averaged over its largest torque step: faster to compute, longer)")
    p.add_argument("--accel-limit-rad-s2", type=float, default=None,
                   help="joint acceleration limit for the retiming [rad/s^2] (default: none)")
    p.add_argument("--no-direct", dest="allow_direct", action="store_const", const=False, default=None,
                   help="always plan with OMPL, even when the straight TCP segment is valid")
    p.add_argument("--rate-hz", type=float, default=1000.0,
                   help="CSV sample rate [Hz] (>= 100; default 1000, dense enough for `torso check` to verify ddq)")
    p.add_argument("--out", default=out_default, help="output directory")
    p.add_argument("--json", action="store_true", help="print the summary as one JSON object")
    p.add_argument("--no-figures", action="store_true", help="write only the CSV and JSON (no figures, no view)")
    p.add_argument("--no-view", action="store_true",
                   help="do not write view.html (the interactive page of the trajectory, `torso view`)")


def write_view_beside(table, out, files: dict, args) -> None:
    """Write ``view.html`` (``torso view``) next to the trajectory in ``out`` unless there is none or
    ``--no-figures`` / ``--no-view`` was given; add it to ``files``."""
    if table is not None and not args.no_figures and not args.no_view:      # ``view`` is loaded here, on first use
        files["view_html"] = str(view.write_view(out / "trajectory.csv", out / "view.html"))


SETTINGS = ("payload_tolerance_kg", "scene", "objective", "torso", "tau_limit_nm", "margins", "planner", "seed",
            "time_limit_s", "gridpoints", "retime_method", "accel_limit_rad_s2", "allow_direct")
"""The options of ``add_settings_args`` that are task fields of the same name as given."""


def settings_from_args(args) -> dict:
    """{task field: value} of the shared options given (None: not given), ``--robust`` and
    ``--torque-rate-limit-nm-s none`` turned into the task's values."""
    over = {k: getattr(args, k) for k in SETTINGS if getattr(args, k) is not None}
    if args.robust is not None:
        over["robust"] = args.robust == "default"
    if args.torque_rate_limit_nm_s is not None:
        over["torque_rate_limit_nm_s"] = None if args.torque_rate_limit_nm_s == "none" else args.torque_rate_limit_nm_s
    return over
