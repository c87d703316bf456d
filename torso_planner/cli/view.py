"""``torso view TRAJ.csv [--out view.html] [--executed EXECUTED.csv]``: one self-contained HTML page of a trajectory.

The page (``torso_planner.view``) works offline in any current browser: one time slider with
play/pause and speed drives the robot's collision solids in its scene (3-D), the sagittal plane
with the workspace of the load carried, tau2, tau3, joint speeds and torque rate against their
limits, and a summary. Exit 0 written, 2 for an unreadable file or an unusable path.
"""
from __future__ import annotations

from pathlib import Path

from torso_planner.cli.commands import COMMANDS
from torso_planner.view import write_view


def register(sub) -> None:
    p = sub.add_parser("view", help=COMMANDS["view"][1], description=__doc__)
    p.add_argument("trajectory", help="trajectory CSV written by `torso lift`, `torso plan` or `torso execute` "
                                      "(its .json sidecar gives the robot, scene, limits and margins)")
    p.add_argument("--out", default=None, metavar="HTML",
                   help="the page to write (default: view.html beside the trajectory file)")
    p.add_argument("--executed", default=None, metavar="EXECUTED.csv",
                   help="an executed trajectory (`torso execute`'s CSV): its TCP path and applied torques are "
                        "drawn beside the plan's")
    p.set_defaults(func=run)


def run(args) -> int:
    out = Path(args.trajectory).with_name("view.html") if args.out is None else args.out
    path = write_view(args.trajectory, out, executed_csv=args.executed)
    print(f"wrote {path}")
    return 0
