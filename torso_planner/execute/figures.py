"""The figure of an execution: planned vs executed torques and TCP path, tracking error.

One PNG with four panels: tau2 and tau3 against time (the plan's feedforward, the unclipped
command, the applied torque, the limits, saturated ticks shaded), the TCP path (planned and
executed) on the workspace of the load case really carried after the grasp, and the TCP
tracking error with its tolerance. matplotlib's object API with the Agg canvas (no pyplot state).

The workspace shading (one grid of ``GRID_N`` columns) is computed on the numpy path of
``Workspace.valid`` (``torso_planner.workspace.compiled.backend("numpy")``): in a fresh ``torso execute``
process, loading the compiled kernel from numba's cache costs more (measured 0.43 s) than the grid
itself; the whole command of a 4 s lift went from 2.0 s to 1.5 s wall.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from torso_planner.plotting import new_figure
from torso_planner.workspace.compiled import backend
from torso_planner.workspace.plots import plot_workspace, save_figure

from torso_planner.execute.simulate import ExecutionResult
from torso_planner.execute.metrics import carried_workspace, tcp_3d

PLAN_COLOR = "#1f5fbf"
CMD_COLOR = "#ef8f00"
EXEC_COLOR = "#c62828"
GRID_N = 300
"""Columns of the workspace shading grid."""


def _shade_true(ax, t: np.ndarray, mask: np.ndarray, color: str, label: str) -> None:
    """Shade the time spans where ``mask`` (K,) is True."""
    if not mask.any():
        return
    edges = np.flatnonzero(np.diff(np.concatenate([[0], mask.astype(int), [0]])))
    dt = float(t[1] - t[0]) if len(t) > 1 else 0.0
    for n, (a, b) in enumerate(zip(edges[::2], edges[1::2])):
        ax.axvspan(t[a], t[b - 1] + dt, color=color, alpha=0.25, lw=0, label=label if n == 0 else None)


def execution_figure(result: ExecutionResult, path) -> Path:
    """Write the four-panel figure of ``result`` to ``path`` (.png/.pdf/.svg); returns the path."""
    fig = new_figure((13, 8.5))
    t = result.t_s
    for i, joint in ((1, "tau2"), (2, "tau3")):
        ax = fig.add_subplot(2, 2, i)
        lo, hi = result.ctrl_range[i]
        _shade_true(ax, t, result.saturated[:, i], EXEC_COLOR, "saturated")
        ax.plot(t, result.tau_ff[:, i], color=PLAN_COLOR, lw=1.4, ls="--", label="planned (feedforward)")
        ax.plot(t, result.tau_cmd[:, i], color=CMD_COLOR, lw=0.8, label="commanded (before clipping)")
        ax.plot(t, result.tau_applied[:, i], color=EXEC_COLOR, lw=1.2, label="applied")
        for lim in (lo, hi):
            ax.axhline(lim, color="k", lw=0.8, ls=":")
        span = hi - lo
        ax.set_ylim(lo - 0.15 * span, hi + 0.15 * span)
        ax.set_xlabel("t [s]")
        ax.set_ylabel(f"{joint} [N m]")
        ax.set_title(f"{joint}: limits [{lo:g}, {hi:g}] N m, saturated {result.metrics.saturation_time_s[i] * 1e3:.0f} ms",
                     fontsize=10)
        ax.grid(True, lw=0.4, alpha=0.5)
        ax.legend(loc="lower right", fontsize=7)
    ax = fig.add_subplot(2, 2, 3)
    torso = result.torso
    m_after = float(result.payload_kg.max())
    ws = carried_workspace(torso, m_after)
    with backend("numpy"):
        plot_workspace(ws, ax=ax, path=result.tcp_plan, grid_n=GRID_N,
                       title=f"TCP path on the workspace of {ws.load.describe()} (no margins)")
    ax.plot(result.tcp[:, 0], result.tcp[:, 1], color=EXEC_COLOR, lw=1.2, ls="--", zorder=7, label="executed TCP")
    handles, labels = ax.get_legend_handles_labels()
    leg = ax.get_legend()
    if leg is not None:
        handles = list(leg.legend_handles) + handles
        labels = [tx.get_text() for tx in leg.get_texts()] + labels
    ax.legend(handles, labels, loc="lower left", fontsize=6, framealpha=0.9)
    ax = fig.add_subplot(2, 2, 4)
    err = np.linalg.norm(tcp_3d(result.q[:, 0], result.tcp) - tcp_3d(result.q_plan[:, 0], result.tcp_plan), axis=1)
    _shade_true(ax, t, result.saturated.any(axis=1), EXEC_COLOR, "a motor saturated")
    ax.plot(t, err * 1e3, color=EXEC_COLOR, lw=1.2, label="TCP tracking error")
    ax.axhline(result.tolerances.tcp_error_m * 1e3, color="k", lw=0.8, ls=":", label="tolerance")
    ax.set_yscale("symlog", linthresh=0.1)
    ax.set_ylim(0.0, max(10.0, 2.0 * float(err.max()) * 1e3))
    ax.set_xlabel("t [s]")
    ax.set_ylabel("|TCP - planned TCP| [mm]")
    ax.grid(True, lw=0.4, alpha=0.5)
    ax.legend(loc="upper left", fontsize=7)
    m = result.metrics
    ax.set_title(f"max {m.max_tcp_error_m * 1e3:.2f} mm, final {m.final_tcp_error_m * 1e3:.2f} mm", fontsize=10)
    mm = result.mismatch
    fig.suptitle(f"Executed lift: {result.status}; payload planned {m.payload_planned_kg:g} kg, actual "
                 f"{m.payload_actual_kg:g} kg, delay {mm.delay_s * 1e3:g} ms, noise {mm.noise.q_rad:g} rad / "
                 f"{mm.noise.dq_rad_s:g} rad/s, PD {result.gains.bandwidth_hz:g} Hz", fontsize=11)
    # fixed margins for the fixed 2 x 2 layout: tight_layout would lay out every tick label once
    # more (measured 0.24 s of the figure's ~0.9 s)
    fig.subplots_adjust(left=0.06, right=0.985, bottom=0.06, top=0.925, wspace=0.16, hspace=0.26)
    return save_figure(fig, path)


__all__ = ["execution_figure"]
