"""``torso control``: the paper's repulsion-controller experiments in simulation.

    torso control exp1 --out DIR [--duration 30]     # hand guiding, xi = 0.3, d_start = 0.1 m
    torso control exp2 --out DIR [--duration 5]      # torque profile, d_start = 0.14 m, xi in {0, 0.3, 0.6}

Each writes PNG figures (like the paper's Fig. 5-8) and a metrics JSON into DIR and prints a summary.
"""
from __future__ import annotations

import json


def _print_runs(metrics: dict) -> None:
    for name, m in metrics["runs"].items():
        pen = {k: v for k, v in m["max_penetration_m"].items() if v > 0.0}
        print(f"{name}: {m['status']}; max penetration {json.dumps(pen)} m; torque excess "
              f"{json.dumps(m['max_torque_excess_nm'])} N m over {m['time_outside_torque_limits_s']} s; "
              f"dissipated {m['dissipated_j']} J (eq. 17) + {m['base_dissipated_j']} J (baseline)")


def _run(args) -> int:
    from . import experiments
    if args.experiment == "exp1":
        metrics = experiments.write_exp1(args.out, duration_s=30.0 if args.duration is None else args.duration)
    else:
        metrics = experiments.write_exp2(args.out, duration_s=5.0 if args.duration is None else args.duration)
    _print_runs(metrics)
    print(f"wrote figures and {args.experiment}_metrics.json to {args.out}")
    return 0


def register(subparsers) -> None:
    p = subparsers.add_parser("control", help="simulate the paper's boundary-repulsion controller (experiments 1, 2)",
                              description=__doc__.splitlines()[0])
    p.add_argument("experiment", choices=("exp1", "exp2"), help="which experiment of Sec. III")
    p.add_argument("--out", required=True, help="output directory for figures and metrics JSON")
    p.add_argument("--duration", type=float, default=None, help="simulated time [s] (default 30 for exp1, 5 for exp2)")
    p.set_defaults(func=_run)
