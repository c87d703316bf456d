"""``torso workspace``: draw the load-dependent workspace (paper Fig. 3 / Fig. 4, the load-sweep video).

Examples::

    torso workspace --force-n 550 --alpha-deg 90 --tau-limit-nm 230 --out fig.png
    torso workspace --payload-kg 20 --margins default --out lift20.png
    torso workspace --panel --out fig4.png --gif sweep.gif --kinematic fig3.png
"""
from __future__ import annotations

import argparse
import math

import numpy as np

from torso_planner.errors import InvalidInputError
from torso_planner.model.load import MAX_FORCE_N, Load
from torso_planner.model.margins import Margins
from torso_planner.model.torso import GRAVITY_M_S2, Torso

from torso_planner.cli.robot_arg import add_torso_argument, resolve
from torso_planner.workspace import plots
from torso_planner.workspace.workspace import Workspace
from torso_planner.cli.commands import COMMANDS


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "workspace", help=COMMANDS["workspace"][1],
        description="Draw the load-dependent workspace of the torso (paper Fig. 3 / Fig. 4, the load-sweep video).",
        epilog="examples:" + __doc__.split("Examples::")[1].rstrip() + "\n\nBad input exits with code 2 and a message.",
        formatter_class=argparse.RawDescriptionHelpFormatter)
    load = p.add_mutually_exclusive_group()
    load.add_argument("--force-n", type=float, default=None,
                      help="load magnitude F_load at the TCP [N] (default 550, eq. 4)")
    load.add_argument("--payload-kg", type=float, default=None,
                      help="instead of --force-n: the robot's upper body (Justin: 470 N) plus this payload, straight down")
    p.add_argument("--alpha-deg", type=float, default=None,
                   help="load direction [deg], 90 = straight down (default 90)")
    p.add_argument("--tau-limit-nm", type=float, default=None,
                   help="symmetric motor torque limit +-T for tau2 and tau3 [N m] (default: the robot's)")
    p.add_argument("--tau-limits-nm", type=float, nargs=4, default=None,
                   metavar=("T2MIN", "T2MAX", "T3MIN", "T3MAX"), help="asymmetric torque limits [N m]")
    p.add_argument("--margins", default="none", help="safety margins: none (the paper's region) or default")
    add_torso_argument(p, aliases=("--preset",))
    p.add_argument("--out", default="workspace.png", help="figure file (.png, .pdf, .svg)")
    p.add_argument("--panel", action="store_true",
                   help="write the 2x2 panel of the paper's four Fig. 4-like load cases to --out instead")
    p.add_argument("--gif", default=None, metavar="PATH",
                   help="also write an animated GIF of the workspace while the force sweeps 0..--gif-max-n")
    p.add_argument("--gif-frames", type=int, default=24, help="frames of the GIF (default 24)")
    p.add_argument("--gif-max-n", type=float, default=2000.0, help="largest force of the sweep [N] (default 2000)")
    p.add_argument("--kinematic", default=None, metavar="PATH", help="also write Fig. 3 (kinematic workspace)")
    p.set_defaults(func=run)


def _finite(value, name: str, *, positive=False, nonnegative=False) -> float:
    if value is None or not math.isfinite(value):
        raise InvalidInputError(name, f"must be a finite number, got {value}")
    if positive and value <= 0:
        raise InvalidInputError(name, f"must be > 0, got {value:g}")
    if nonnegative and value < 0:
        raise InvalidInputError(name, f"must be >= 0, got {value:g}")
    return float(value)


def _load(args, torso: Torso) -> Load:
    if args.payload_kg is not None:
        if args.alpha_deg is not None and args.alpha_deg != 90.0:
            raise InvalidInputError("--alpha-deg", f"cannot be combined with --payload-kg (a payload hangs "
                                    f"straight down, alpha = 90 deg), got {args.alpha_deg:g}")
        m = _finite(args.payload_kg, "--payload-kg", nonnegative=True)
        most = MAX_FORCE_N / GRAVITY_M_S2 - torso.upper_body_mass_kg
        if m > most:
            raise InvalidInputError("--payload-kg", f"must be at most {most:g} kg (a load of {MAX_FORCE_N:g} N), got {m:g}")
        return Load.carried(torso, m)
    force = 550.0 if args.force_n is None else _finite(args.force_n, "--force-n", nonnegative=True)
    if force > MAX_FORCE_N:
        raise InvalidInputError("--force-n", f"must be at most {MAX_FORCE_N:g} N, got {force:g}")
    alpha = 90.0 if args.alpha_deg is None else _finite(args.alpha_deg, "--alpha-deg")
    return Load(force, alpha)


def _limits(args, torso: Torso):
    if args.tau_limit_nm is not None and args.tau_limits_nm is not None:
        raise InvalidInputError("--tau-limit-nm", "give either --tau-limit-nm or --tau-limits-nm, not both")
    if args.tau_limits_nm is not None:
        a, b, c, d = (_finite(v, "--tau-limits-nm") for v in args.tau_limits_nm)
        return ((a, b), (c, d))
    if args.tau_limit_nm is not None:
        t = _finite(args.tau_limit_nm, "--tau-limit-nm", positive=True)
        return ((-t, t), (-t, t))
    return torso.tau_limits_nm


def run(args) -> int:
    torso = resolve(args.torso)
    margins = Margins.named(args.margins)
    limits = _limits(args, torso)
    load = _load(args, torso)
    if not 2 <= args.gif_frames <= 500:
        raise InvalidInputError("--gif-frames", f"must be in [2, 500], got {args.gif_frames}")
    gif_max = _finite(args.gif_max_n, "--gif-max-n", positive=True)
    if gif_max > MAX_FORCE_N:
        raise InvalidInputError("--gif-max-n", f"must be at most {MAX_FORCE_N:g} N, got {gif_max:g}")
    ws = Workspace(torso, load, limits, margins)             # validates the limits before any drawing
    plots.check_output_path(args.out, argument="--out")
    if args.kinematic:
        plots.check_output_path(args.kinematic, argument="--kinematic")
    if args.gif:
        plots.check_output_path(args.gif, (".gif",), argument="--gif")
    (a, b), (c, d) = ws.tau_limits_nm
    lim_txt = f"tau2 [{a:g}, {b:g}] N m, tau3 [{c:g}, {d:g}] N m, margins {args.margins}"
    if args.panel:
        out = plots.plot_load_cases(torso, plots.FIG4_LOADS, limits, margins, path=args.out)
        cases = "; ".join(ld.describe() for ld in plots.FIG4_LOADS)
        print(f"wrote {out} (2x2 panel: {cases}; {lim_txt})")
    else:
        fig = plots.plot_workspace(ws)
        out = plots.save_figure(fig, args.out)
        print(f"wrote {out} ({load.describe()}; {lim_txt}; tau3 semicircles: {len(ws.tau3_arcs)})")
    if args.kinematic:
        out = plots.save_figure(plots.plot_kinematic_workspace(torso), args.kinematic)
        print(f"wrote {out} (kinematic workspace, Table II arcs 1-6)")
    if args.gif:
        forces = np.linspace(0.0, gif_max, args.gif_frames)
        out = plots.animate_load_sweep(torso, forces, load.alpha_deg, limits, args.gif, margins=margins)
        print(f"wrote {out} ({args.gif_frames} frames, F = 0..{gif_max:g} N at alpha = {load.alpha_deg:g} deg; {lim_txt})")
    return 0
