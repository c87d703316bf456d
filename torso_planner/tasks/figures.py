"""Figures of a lift result: TCP path on both workspaces, torques with the belts, joints and speeds.

matplotlib is imported lazily (Agg backend); functions write PNG files and return their paths.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from torso_planner.model.load import Load
from torso_planner.workspace.workspace import Workspace
from torso_planner.plotting import pyplot, save_and_close
from torso_planner.workspace.plots import plot_workspace
from torso_planner.world.figures import side_view
from torso_planner.tasks.scene_lift import collision_model


WORKSPACE_LAYOUT = {"left": 0.066, "right": 0.9875, "bottom": 0.09, "top": 0.9, "wspace": 0.153}
"""Subplot parameters of ``workspace_figure`` (12 x 5.6 in): room for the x labels below the equal-aspect
axes (which the tight layout had cut off) and for the titles above."""
TIME_LAYOUT = {"left": 0.084, "right": 0.985, "bottom": 0.0975, "top": 0.9556, "hspace": 0.1305}
"""Subplot parameters of the torque and joint figures (10 x 6 in, two rows, the phase names above the
top row): the tight layout of their labels (tick labels up to four characters wide), fixed."""
TICK_CHAR_LEFT = 0.0075
"""Left margin added per y tick label character beyond four (a 10 in wide figure at 10 pt)."""


def _time_layout(y_max: float) -> dict:
    """``TIME_LAYOUT`` with room for the y tick labels of an axis reaching +-``y_max``."""
    chars = len(f"{-abs(y_max):.0f}")
    return dict(TIME_LAYOUT, left=TIME_LAYOUT["left"] + TICK_CHAR_LEFT * max(0, chars - 4))


def _phase_spans(ax, table):
    colors = {"approach": "#e8f1fb", "grasp": "#fdf2e0", "lift-off": "#dff0e0", "lift": "#e9f7ea",
              "carry": "#eef4e4", "set-down": "#dff0e0", "release": "#fdf2e0", "return": "#e8f1fb"}
    names = table.phase
    start = 0
    for k in range(1, len(names) + 1):
        if k == len(names) or names[k] != names[start]:
            ax.axvspan(table.t_s[start], table.t_s[k - 1], color=colors.get(names[start], "#f0f0f0"), zorder=0)
            ax.text(0.5 * (table.t_s[start] + table.t_s[k - 1]), 1.0, names[start], ha="center", va="bottom",
                    transform=ax.get_xaxis_transform(), fontsize=8)
            start = k


def workspace_figure(result, path) -> Path:
    """Both load cases' workspaces (approach, lift) with the phase's TCP path drawn on each."""
    plt = pyplot()
    task = result.task
    torso, margins = task.torso_model(), task.margins_obj()
    fig, axes = plt.subplots(1, 2, figsize=(12, 5.6))
    cases = (("approach", Load.carried(torso)), ("lift", Load.carried(torso, task.payload_kg)))
    for ax, (name, load) in zip(axes, cases):
        ws = Workspace(torso, load, torso.tau_limits_nm, margins)
        ph = next((p for p in result.phases if p.name == name), None)
        path_xz = None if ph is None or ph.joint_path is None else ph.joint_path.tcp
        plot_workspace(ws, ax=ax, path=path_xz, title=f"{name}: {load.describe()}")
        # in a scene, the other phases of the same load case (lift-off, carry, set-down; return)
        for k, other in enumerate(p for p in result.phases if p.name in _SAME_CASE[name] and p.joint_path is not None):
            ax.plot(*other.joint_path.tcp.T, "-", lw=1.4, color=f"C{k + 2}", label=other.name, zorder=5)
        grasp = _grasp_tcp(result)
        if grasp is not None:
            ax.plot(*grasp, marker="*", ms=14, color="crimson", label="grasp pose", zorder=6)
            ax.legend(loc="lower left", fontsize=7)
    where = (f"at {task.object_distance_m:g} m" if task.scene is None
             else f"in scene {task.scene_obj().name!r}" + (f", placed on {task.place!r}" if task.place else ""))
    fig.suptitle(f"Lift of {task.payload_kg:g} kg {where}: TCP path on the workspace")
    return save_and_close(plt, fig, path, layout=WORKSPACE_LAYOUT)


_SAME_CASE = {"approach": ("return",), "lift": ("lift-off", "carry", "set-down")}
"""Scene phases drawn on the approach (upper body) and the lift (payload) workspace besides their own."""


def _grasp_tcp(result):
    if result.grasp is not None:
        return tuple(result.grasp.tcp)
    plan = getattr(result, "scene_plan", None)
    return None if plan is None or plan.grasp_tcp is None else tuple(plan.grasp_tcp)


def scene_figure(result, path) -> Path:
    """Side view of the task's scene in the plane of the object's azimuth with the planned TCP path of
    every phase, the robot drawn at the grasp pose (``torso_planner.world.figures.side_view``)."""

    task = result.task
    plan = result.scene_plan
    state = None
    grasp = _grasp_tcp(result)
    if grasp is not None:
        q23, _ = task.torso_model().ik(np.asarray(grasp, float))
        state = [task.scene_obj().object.azimuth_rad, float(q23[0]), float(q23[1])]
    paths = [] if plan is None else [(p.name, p.path) for p in plan.phases if p.path is not None]
    return side_view(task.scene_obj(), path, model=collision_model(task), state_rad=state, paths=paths)


def torque_figure(table, tau_limits_nm, path) -> Path:
    """Predicted motor torques tau2, tau3 vs time with their limit belts."""
    plt = pyplot()
    fig, axes = plt.subplots(2, 1, figsize=(10, 6), sharex=True)
    for i, ax in enumerate(axes):
        lo, hi = tau_limits_nm[i]
        _phase_spans(ax, table)
        ax.fill_between(table.t_s, lo, hi, color="0.92", zorder=0.5, label="limit belt")
        ax.axhline(lo, color="k", lw=0.8, ls="--")
        ax.axhline(hi, color="k", lw=0.8, ls="--")
        ax.plot(table.t_s, table.tau[:, i], color="C3" if i == 0 else "C0", label=f"tau{i + 2} predicted")
        ax.set_ylabel(f"tau{i + 2} [N m]")
        ax.set_ylim(lo * 1.15, hi * 1.15)
        ax.legend(loc="lower right", fontsize=8)
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel("time [s]")
    y_max = 1.15 * max(abs(v) for pair in tau_limits_nm for v in pair)
    return save_and_close(plt, fig, path, layout=_time_layout(y_max))


def joints_figure(table, speed_limits_rad_s, path) -> Path:
    """Joint angles and speeds vs time, with the speed limits."""
    plt = pyplot()
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(10, 6), sharex=True)
    for ax in (a1, a2):
        _phase_spans(ax, table)
        ax.grid(alpha=0.3)
    for j in range(4):
        a1.plot(table.t_s, np.degrees(table.q[:, j]), label=f"q{j + 1}")
        a2.plot(table.t_s, np.degrees(table.dq[:, j]), label=f"dq{j + 1}")
    vmax = np.degrees(max(speed_limits_rad_s))
    a2.axhline(vmax, color="k", ls="--", lw=0.8, label="speed limit q1-q3 (q4 is passive)")
    a2.axhline(-vmax, color="k", ls="--", lw=0.8)
    a1.set_ylabel("angle [deg]")
    a2.set_ylabel("speed [deg/s]")
    a2.set_xlabel("time [s]")
    a1.legend(loc="upper right", fontsize=8, ncol=4)
    a2.legend(loc="upper right", fontsize=8, ncol=5)
    return save_and_close(plt, fig, path, layout=TIME_LAYOUT)
