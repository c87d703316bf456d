"""``torso bench``: run a benchmark sweep, lifts from the floor or tasks in scenes (the options of
``python -m benchmarks sweep``)."""
from __future__ import annotations
from torso_planner.sweep.cli import add_arguments, run
from torso_planner.cli.commands import COMMANDS


def register(sub) -> None:
    """Add the ``bench`` sub-command to the ``torso`` CLI's subparsers."""
    p = sub.add_parser("bench", help=COMMANDS["bench"][1],
                       description="Run a lift-from-floor sweep (TOML spec or 'default' / 'small' / 'execute'), or a "
                                   "scene sweep ('scenes' / 'scenes-small', or --scenes / --family: the pick and place "
                                   "tasks of scene files and scene families, each scene written to <out>/scenes/); "
                                   "resumable; local cores or Dask. With --execute (spec key execute = true) every "
                                   "planned lift is also executed in MuJoCo with an actual payload drawn inside and "
                                   "outside the tolerance, 2 ms delay and sensor noise; the records carry planned-ok "
                                   "and executed-ok, the figures success_planned_vs_executed.png.")
    add_arguments(p)
    p.set_defaults(func=run)
