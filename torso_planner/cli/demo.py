"""``torso demo``: the main job, a 10 kg lift from 0.5 m (``torso lift``'s options and outputs) plus the
paper's figures 3 and 4, the capability map of the task's payload and the lift executed in MuJoCo.

Its own module, so that ``torso lift`` does not import what only the demo draws (MuJoCo execution,
the animation, the capability map and its figures).
"""
from __future__ import annotations

import numpy as np

from torso_planner.cli.commands import COMMANDS
from torso_planner.cli.lift import add_task_args, run_lift
from torso_planner.execute.animation import animate_execution
from torso_planner.execute.simulate import execute
from torso_planner.model.margins import Margins
from torso_planner.tasks.capability import DEFAULT_SETTINGS, CapabilitySetting, capability_map, write_csv
from torso_planner.tasks.capability_plots import plot_curves, plot_top_view
from torso_planner.workspace.plots import plot_kinematic_workspace, plot_load_cases, save_figure

DEMO_FILES = ("paper_fig3.png", "paper_fig4.png", "capability.png", "capability_top.png", "capability.csv",
              "execution.gif")
"""What ``torso demo`` writes besides the lift's files."""


def register(sub) -> None:
    d = sub.add_parser("demo", help=COMMANDS["demo"][1])
    add_task_args(d, 10.0)
    d.set_defaults(func=run, demo=True)


def run(args) -> int:
    if args.no_figures:
        return run_lift(args)
    return run_lift(args, extra_files=demo_files, also_written=DEMO_FILES)


def demo_files(task, res, out) -> dict:
    """Write the demo's figures, capability map and (for a successful lift) execution animation into
    ``out``; return {kind: path}."""
    torso = task.torso_model()
    files = {"paper_fig4_png": str(plot_load_cases(torso, tau_limits_nm=torso.tau_limits_nm, margins=Margins.none(),
                                                   path=out / "paper_fig4.png")),
             "paper_fig3_png": str(save_figure(plot_kinematic_workspace(torso), out / "paper_fig3.png"))}
    files.update(_demo_capability(task, out))
    if res.ok:
        files.update(_demo_execution(res, out))
    return files


def _demo_capability(task, out) -> dict:
    """The capability map of the demo (5 mm, the task's settings and the paper's region; certified,
    no planned confirmations): where else on the floor this payload could be lifted."""
    d = np.round(np.arange(0.0, 1.1 + 1e-9, 0.005), 6)
    curves = capability_map([CapabilitySetting.of_task(task), DEFAULT_SETTINGS[1]], d, step_m=0.005,
                            torso=task.robot())
    torso = task.torso_model()
    return {"capability_csv": str(write_csv(curves, out / "capability.csv")),
            "capability_png": str(plot_curves(curves, out / "capability.png")),
            "capability_top_png": str(plot_top_view(curves[0], torso.q1_range_rad, out / "capability_top.png"))}


def _demo_execution(res, out) -> dict:
    """The demo's lift executed in MuJoCo with the nominal payload, as an animation (stick figure on
    the workspace of the carried load, torque bars)."""
    run = execute(res.table, res.task.torso_model())
    return {"execution_gif": str(animate_execution(run, out / "execution.gif"))}
