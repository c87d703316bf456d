"""``torso control``: the paper's repulsion-controller experiments in simulation.

    torso control exp1 --out DIR [--duration 30]     # hand guiding, xi = 0.3, d_start = 0.1 m
    torso control exp2 --out DIR [--duration 5]      # torque profile, d_start = 0.14 m, xi in {0, 0.3, 0.6}
    torso control exp1 --out DIR --torso my_robot.toml  # another robot (default justin-conservative)

Each writes PNG figures (like the paper's Fig. 5-8) and a metrics JSON into DIR and prints a summary.
``--duration`` is the simulated time of each run, in (0, 600] s. Progress (about every 10 % of
each simulated run) goes to stderr, the summary to stdout.
"""
from __future__ import annotations

import json
import sys
import time
from torso_planner.control import experiments
from torso_planner.cli.robot_arg import add_torso_argument, resolve
from torso_planner.cli.commands import COMMANDS

MAX_DURATION_S = 600.0
"""Upper bound of ``--duration`` [s]; the same as ``torso_planner.control.experiments.MAX_DURATION_S`` (checked in a test)."""


def _print_runs(metrics: dict) -> None:
    for name, m in metrics["runs"].items():
        pen = {k: v for k, v in m["max_penetration_m"].items() if v > 0.0}
        print(f"{name}: {m['status']}; max penetration {json.dumps(pen)} m; torque excess "
              f"{json.dumps(m['max_torque_excess_nm'])} N m over {m['time_outside_torque_limits_s']} s; "
              f"dissipated {m['dissipated_j']} J (eq. 17) + {m['base_dissipated_j']} J (baseline)")


def _progress_printer(experiment: str):
    """Callback for ``write_exp*``: one stderr line per 10 % of the whole experiment and per finished run."""
    start = time.monotonic()
    shown = {"tenths": 0}

    def show(p) -> None:
        tenths = int(10 * p.fraction + 1e-9)
        done = p.t_s >= p.duration_s
        if tenths <= shown["tenths"] and not done:
            return
        shown["tenths"] = max(shown["tenths"], tenths)
        print(f"torso control {experiment}: {p.fraction:4.0%} (run {p.index}/{p.total} {p.name}: {p.t_s:.1f} / "
              f"{p.duration_s:g} s simulated, {time.monotonic() - start:.0f} s elapsed)", file=sys.stderr, flush=True)

    return show


def _run(args) -> int:
    default = 30.0 if args.experiment == "exp1" else 5.0
    duration = default if args.duration is None else args.duration
    if not 0.0 < duration <= MAX_DURATION_S:       # also rejects NaN
        print(f"torso {args.command}: error: --duration must be in (0, {MAX_DURATION_S:g}] s, got {duration:g}",
              file=sys.stderr)
        return 2
    write = experiments.write_exp1 if args.experiment == "exp1" else experiments.write_exp2
    torso = resolve(args.torso, experiments.DEFAULT_ROBOT)
    metrics = write(args.out, duration_s=duration, progress=_progress_printer(args.experiment), torso=torso)
    _print_runs(metrics)
    print(f"wrote figures and {args.experiment}_metrics.json to {args.out}")
    return 0


def register(subparsers) -> None:
    p = subparsers.add_parser("control", help=COMMANDS["control"][1],
                              description=__doc__.splitlines()[0])
    p.add_argument("experiment", choices=("exp1", "exp2"), help="which experiment of Sec. III")
    p.add_argument("--out", required=True, help="output directory for figures and metrics JSON")
    p.add_argument("--duration", type=float, default=None,
                   help=f"simulated time of each run [s], in (0, {MAX_DURATION_S:g}] (default 30 for exp1, 5 for exp2)")
    add_torso_argument(p, default=None, default_text="justin-conservative, the +-140 N m of the experiments")
    p.set_defaults(func=_run)
