"""The sub-commands of ``torso``: where each is defined and its one-line help (read without importing them)."""

COMMANDS = {
    "workspace": ("torso_planner.cli.workspace", "draw the workspace of the torso for a load case (Fig. 3/4, GIF)"),
    "lift": ("torso_planner.cli.lift", "plan, retime and verify a lift-from-floor task"),
    "plan": ("torso_planner.cli.plan", "plan, retime and verify TCP moves between poses with payloads, in any scene "
             "(--start/--goal, or --task FILE with a list of moves)"),
    "demo": ("torso_planner.cli.demo", "the main job: a 10 kg lift from 0.5 m, figures and trajectory in --out"),
    "check": ("torso_planner.cli.check", "re-verify a trajectory CSV (exit 0 valid, 1 invalid, 2 unreadable)"),
    "capability": ("torso_planner.cli.capability", "map the largest liftable payload over object distances "
                   "(CSV + figures)"),
    "execute": ("torso_planner.cli.execute", "execute a trajectory in MuJoCo with a tracking controller and mismatch "
                "(exit 0 within tolerance, 1 not, 2 bad input)"),
    "control": ("torso_planner.cli.control", "simulate the paper's boundary-repulsion controller (experiments 1, 2)"),
    "bench": ("torso_planner.cli.bench", "run a benchmark sweep: plan success vs payload, OMPL logs, SQLite, figures "
              "(--execute: also execute every planned lift in MuJoCo)"),
    "robot": ("torso_planner.cli.robot", "show, export (URDF, MJCF, TOML) or import (URDF) a robot description"),
    "scene": ("torso_planner.cli.scene", "show, list and generate scenes (obstacles for planning)"),
    "view": ("torso_planner.cli.view", "write one self-contained interactive HTML page of a trajectory (3-D, workspace, torques)"),
}
"""Every sub-command: the module that defines it (``register(subparsers)``) and its one-line help.
Only the module of the command given is imported (``torso --help`` and ``torso check`` do not load
OMPL, TOPP-RA or MuJoCo); the other commands appear in the help by these lines."""
