"""Figures of the workspace: the paper's Fig. 3 and Fig. 4, a 2x2 load-case panel, the load-sweep video.

matplotlib is imported lazily inside the functions and only through its object API with the Agg
canvas (no pyplot state, never ``show()``), so ``import feasibility`` stays light and the
functions are safe in headless jobs. Every function either draws into a given ``ax`` and returns
its Figure, or writes a file and returns its ``Path``.

Colours follow the paper: the kinematic workspace yellow (Fig. 3), the combined valid set green
with a dashed outline (Fig. 4); tau2 belt blue, tau3_min semicircles red, tau3_max orange.
The shaded region is computed on a grid from ``Workspace.valid``; the boundaries are drawn from
the primitives (``ws.kinematic_arcs``, ``ws.tau2_lines``, ``ws.tau3_arcs``).
"""
from __future__ import annotations

import logging
import math
from pathlib import Path

import numpy as np

from torso_planner.errors import InvalidInputError
from torso_planner.plotting import check_output_path, new_figure, save_figure  # noqa: F401 -- part of this module's API
from torso_planner.model.load import Load
from torso_planner.model.margins import Margins
from torso_planner.model.torso import Torso
from torso_planner.workspace.workspace import Workspace
from torso_planner.workspace.boundaries import kinematic_arcs
from torso_planner.validate import as_points, expect_type

log = logging.getLogger(__name__)

FIG4_LOADS: tuple[Load, ...] = (Load(800.0, 90.0), Load(900.0, 150.0), Load(1200.0, 90.0), Load(550.0, 90.0))
"""Four Fig. 4-like load cases (a)-(d). The paper gives the numbers of (d) only (550 N, 90 deg:
the tau3 semicircles vanish); (a)-(c) are representative choices with (a) -> (c) the same direction
and a growing force, as in the paper's remark that the semicircles approach as F_load shrinks."""

KINEMATIC_COLOR = "#f2d13c"     # Fig. 3 yellow
VALID_COLOR = "#3aa655"         # Fig. 4 green
TAU2_COLOR = "#1f5fbf"
TAU3_MIN_COLOR = "#c62828"
TAU3_MAX_COLOR = "#ef8f00"


# ------------------------------------------------------------------ helpers
def _axes(ax, figsize=(6.4, 5.6)):
    if ax is not None:
        return ax.figure, ax
    fig = new_figure(figsize)
    return fig, fig.add_subplot(1, 1, 1)


def _box(torso: Torso, pad_m: float = 0.06) -> tuple[float, float, float, float]:
    """Axis box (x0, x1, z0, z1) [m] around the kinematic workspace of ``torso``."""
    pts = np.concatenate([a.sample(200) for a in kinematic_arcs(torso)])
    x0, z0 = pts.min(axis=0) - pad_m
    x1, z1 = pts.max(axis=0) + pad_m
    return float(x0), float(x1), float(z0), float(z1)


def valid_grid(ws: Workspace, box, n: int = 500) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Grid of ``ws.valid`` over ``box`` = (x0, x1, z0, z1) [m]: (xs (n,), zs (m,), valid (m, n) bool)."""
    x0, x1, z0, z1 = box
    xs = np.linspace(x0, x1, n)
    zs = np.linspace(z0, z1, max(2, int(round(n * (z1 - z0) / (x1 - x0)))))
    gx, gz = np.meshgrid(xs, zs)
    ok = ws.valid(np.column_stack([gx.ravel(), gz.ravel()])).reshape(gx.shape)
    return xs, zs, ok


def _shade(ax, xs, zs, ok, color, alpha, zorder=1):
    from matplotlib.colors import ListedColormap
    img = np.where(ok, 1.0, np.nan)
    dx, dz = (xs[1] - xs[0]) / 2, (zs[1] - zs[0]) / 2
    ax.imshow(img, origin="lower", extent=(xs[0] - dx, xs[-1] + dx, zs[0] - dz, zs[-1] + dz),
              cmap=ListedColormap([color]), vmin=0, vmax=1, alpha=alpha, interpolation="nearest",
              zorder=zorder, aspect="equal")


def _outline(ax, xs, zs, ok, **kw):
    """Dashed outline of the valid set (the paper's green/dashed), from the grid."""
    if ok.any() and not ok.all():
        ax.contour(xs, zs, ok.astype(float), levels=[0.5], **kw)


def _finish(ax, box, title):
    x0, x1, z0, z1 = box
    ax.set_xlim(x0, x1)
    ax.set_ylim(z0, z1)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("z [m]")
    ax.grid(True, lw=0.4, alpha=0.5)
    ax.plot([0.0], [0.0], marker="o", color="k", ms=4, zorder=6)          # the q2 axis (hip)
    if title:
        ax.set_title(title, fontsize=10)


def _circle(arc) -> np.ndarray:
    """(300, 2) points of the whole circle of ``arc`` [m]."""
    t = np.linspace(0, 2 * math.pi, 300)
    return np.asarray(arc.center) + arc.radius_m * np.column_stack([np.sin(t), np.cos(t)])


def _proxy(color, alpha):
    from matplotlib.patches import Patch
    return Patch(facecolor=color, alpha=alpha, edgecolor="none")


# ---------------------------------------------------------------- Fig. 3
def plot_kinematic_workspace(torso: Torso, ax=None, title: str | None = None):
    """Fig. 3: the kinematic workspace of the TCP (shaded) bounded by the six numbered Table II arcs.

    Returns the Figure (``ax.figure`` when an ``ax`` is given).
    """
    expect_type(torso, Torso, "torso")
    fig, ax = _axes(ax)
    ws = Workspace(torso, Load(0.0), ((-1.0, 1.0), (-1.0, 1.0)), Margins.none())   # kinematics only
    box = _box(torso)
    xs, zs, ok = valid_grid(ws, box)
    _shade(ax, xs, zs, ok, KINEMATIC_COLOR, 0.75)
    for arc in ws.kinematic_arcs:
        num = arc.name.split(" ")[0][3:]
        pts = arc.sample(200)
        ax.plot(pts[:, 0], pts[:, 1], color="k", lw=1.8, zorder=4)
        circ = _circle(arc)                     # the full circle, faint, as in the paper's construction
        ax.plot(circ[:, 0], circ[:, 1], color="0.6", lw=0.5, ls=":", zorder=2)
        tm = 0.5 * (arc.theta_start_rad + arc.theta_end_rad)
        mid = arc.point_at(tm)
        # label on the side away from the workspace (outward normal of the valid side)
        out = np.array([math.sin(tm), math.cos(tm)]) * (1.0 if arc.valid_inside else -1.0)
        lab = mid + 0.035 * out
        ax.annotate(num, lab, ha="center", va="center", fontsize=11, fontweight="bold",
                    bbox=dict(boxstyle="circle,pad=0.2", fc="white", ec="k", lw=0.8), zorder=7)
    # an example pose: q2 = 30 deg, q3 = 45 deg, links drawn
    q = np.radians([30.0, 45.0])
    elbow = torso.l2_m * np.array([math.sin(q[0]), math.cos(q[0])])
    tcp = torso.fk(q)
    ax.plot([0, elbow[0], tcp[0]], [0, elbow[1], tcp[1]], color="0.25", lw=2.5, marker="o", ms=4,
            zorder=5, label="links l2, l3 (q2 = 30 deg, q3 = 45 deg)")
    ax.plot([tcp[0], tcp[0]], [tcp[1], tcp[1] + 0.08], color="0.25", lw=2.5, zorder=5)   # the upright chest
    handles, labels = ax.get_legend_handles_labels()
    from matplotlib.lines import Line2D
    handles = [_proxy(KINEMATIC_COLOR, 0.75), Line2D([], [], color="k", lw=1.8)] + handles
    labels = ["kinematic workspace of the TCP", "Table II arcs 1-6"] + labels
    ax.legend(handles, labels, loc="lower left", fontsize=8, framealpha=0.9)
    _finish(ax, box, title if title is not None else
            f"Kinematic workspace ({torso.name}: l2 = {torso.l2_m:g} m, l3 = {torso.l3_m:g} m)")
    return fig


# ---------------------------------------------------------------- Fig. 4
def plot_workspace(ws: Workspace, ax=None, path=None, title: str | None = None, grid_n: int = 500):
    """Fig. 4 style: kinematic arcs, tau2 belt lines, tau3 semicircles and the shaded valid set.

    Args:
        ws: the workspace (torso, load, limits, margins) to draw.
        ax: matplotlib Axes to draw into; a new Agg figure when None.
        path: optional TCP path to overlay, (K, 2) of (x, z) [m].
        title: axes title; default: the load case and limits.
        grid_n: grid points across x for the shading.

    Returns the Figure.
    """
    expect_type(ws, Workspace, "ws")
    from matplotlib.lines import Line2D
    fig, ax = _axes(ax)
    torso = ws.torso
    box = _box(torso)
    xs, zs, ok = valid_grid(ws, box, grid_n)
    _shade(ax, xs, zs, ok, VALID_COLOR, 0.45)
    _outline(ax, xs, zs, ok, colors=[VALID_COLOR], linestyles="--", linewidths=1.6, zorder=5)
    handles = [_proxy(VALID_COLOR, 0.45)]
    labels = ["valid set (kinematic x dynamic)" if ok.any() else "valid set (empty)"]

    for arc in ws.kinematic_arcs:
        pts = arc.sample(200)
        ax.plot(pts[:, 0], pts[:, 1], color="k", lw=1.2, zorder=3)
    handles.append(Line2D([], [], color="k", lw=1.2))
    labels.append("kinematic boundary (Table II)")

    for ln in ws.tau2_lines:
        seg = ln.clip(box)
        if seg is not None:
            ax.plot(seg[:, 0], seg[:, 1], color=TAU2_COLOR, lw=1.4, zorder=3)
    if ws.tau2_lines:
        lo, hi = ws.tau2_bounds_nm
        handles.append(Line2D([], [], color=TAU2_COLOR, lw=1.4))
        labels.append(f"tau2 belt (eq. 8): [{lo:g}, {hi:g}] N m"
                      + (f", before the {ws.rho_n:.0f} N load-disc shift" if ws.rho_n > 0 else ""))

    for label, color in (("tau3_min", TAU3_MIN_COLOR), ("tau3_max", TAU3_MAX_COLOR)):
        arcs = [a for a in ws.tau3_arcs if a.name.startswith(label)]
        for arc in arcs:
            full = _circle(arc)
            ax.plot(full[:, 0], full[:, 1], color=color, lw=0.6, ls=":", alpha=0.7, zorder=2)
            pts = arc.sample(200)
            ax.plot(pts[:, 0], pts[:, 1], color=color, lw=1.6, zorder=3)
            ax.plot(*arc.center, marker="x", color=color, ms=5, zorder=3)
        if arcs:
            bound = ws.tau3_bounds_nm[0 if label == "tau3_min" else 1]
            handles.append(Line2D([], [], color=color, lw=1.6))
            labels.append(f"{label.replace('_', ',')} semicircles (Table III): {bound:g} N m")
    if not ws.tau3_arcs and ws.load.force_n > 0:
        handles.append(Line2D([], [], color="none"))
        labels.append("no tau3 boundary (eq. 10)")

    if path is not None:
        p, _ = as_points(path, "path")
        ax.plot(p[:, 0], p[:, 1], color="#6a1b9a", lw=2.0, zorder=6)
        ax.plot(p[0, 0], p[0, 1], marker="o", color="#6a1b9a", ms=6, zorder=6)
        ax.plot(p[-1, 0], p[-1, 1], marker="s", color="#6a1b9a", ms=6, zorder=6)
        handles.append(Line2D([], [], color="#6a1b9a", lw=2.0, marker="o", ms=4))
        labels.append("TCP path (start o, goal s)")

    # the load direction, drawn at the corner
    if ws.load.force_n > 0:
        x0, x1, z0, z1 = box
        f = ws.load.force_vector / ws.load.force_n
        base = np.array([x1 - 0.09, z1 - 0.09])
        ax.annotate("", base + 0.07 * f, base, arrowprops=dict(arrowstyle="-|>", color="k", lw=1.5), zorder=7)
        ax.text(base[0], base[1] + 0.06, f"F = {ws.load.force_n:.0f} N", ha="center", fontsize=8, zorder=7)

    ax.legend(handles, labels, loc="lower left", fontsize=7, framealpha=0.9)
    if title is None:
        (a, b), (c, d) = ws.tau_limits_nm
        m = "no margins" if ws.margins == Margins.none() else "with margins"
        title = f"{ws.load.describe()}, tau2 in [{a:g}, {b:g}], tau3 in [{c:g}, {d:g}] N m, {m}"
    _finish(ax, box, title)
    return fig


def plot_load_cases(torso: Torso, loads=FIG4_LOADS, tau_limits_nm=None, margins: Margins | None = None,
                    path=None, titles=None):
    """2x2 panel (Fig. 4 a-d) of up to four load cases; writes ``path`` (.png/.pdf/.svg) if given.

    Args:
        torso: the robot model.
        loads: 1-4 ``Load`` cases (default: ``FIG4_LOADS``).
        tau_limits_nm: ((tau2_min, tau2_max), (tau3_min, tau3_max)) [N m]; default the torso's.
        margins: default ``Margins.none()`` (the paper's region).
        path: output file; when None the Figure is returned instead.
        titles: optional titles, one per load.

    Returns the written ``Path``, or the Figure when ``path`` is None.
    """
    loads = tuple(loads)
    if not 1 <= len(loads) <= 4 or not all(isinstance(ld, Load) for ld in loads):
        raise InvalidInputError("loads", f"expected 1 to 4 Load objects, got {len(loads)} items")
    margins = Margins.none() if margins is None else margins
    out = None if path is None else check_output_path(path)
    rows = 1 if len(loads) <= 2 else 2
    cols = 1 if len(loads) == 1 else 2
    fig = new_figure((6.2 * cols, 5.4 * rows))
    for k, load in enumerate(loads):
        ax = fig.add_subplot(rows, cols, k + 1)
        ws = Workspace(torso, load, tau_limits_nm, margins)
        t = titles[k] if titles is not None else f"({'abcd'[k]}) {load.describe()}"
        plot_workspace(ws, ax=ax, title=t, grid_n=350)
    (a, b), (c, d) = Workspace(torso, loads[0], tau_limits_nm, margins).tau_limits_nm
    sep = ": " if cols == 2 else "\n"
    fig.suptitle(f"Torso workspace of {torso.name}{sep}tau2 in [{a:g}, {b:g}] N m, tau3 in [{c:g}, {d:g}] N m"
                 + ("" if margins == Margins.none() else " (with safety margins)"), fontsize=11)
    fig.tight_layout()
    if out is None:
        return fig
    fig.savefig(out, dpi=110)
    log.info("wrote %s", out)
    return out


# ------------------------------------------------------------------ video
def animate_load_sweep(torso: Torso, forces_n, alpha_deg, tau_limits_nm, out_path, *,
                       margins: Margins | None = None, fps: float = 6.0, dpi: int = 70) -> Path:
    """Animated GIF of the workspace while the load sweeps (the paper's video), Pillow writer.

    Args:
        torso: the robot model.
        forces_n: (K,) load magnitudes [N], one frame each.
        alpha_deg: load direction [deg], scalar or (K,).
        tau_limits_nm: ((tau2_min, tau2_max), (tau3_min, tau3_max)) [N m] or None (the torso's).
        out_path: the .gif file to write.
        margins: default ``Margins.none()``.
        fps: frames per second.
        dpi: resolution of the frames.

    Returns the written ``Path``.
    """
    from matplotlib.animation import PillowWriter
    f = np.atleast_1d(np.asarray(forces_n, dtype=float))
    if f.ndim != 1 or f.size == 0 or not np.isfinite(f).all() or (f < 0).any():
        raise InvalidInputError("forces_n", f"expected a non-empty (K,) array of finite forces >= 0 N, got {forces_n!r}")
    try:
        a = np.broadcast_to(np.asarray(alpha_deg, dtype=float), f.shape)
    except (TypeError, ValueError):
        a = None
    if a is None or not np.isfinite(a).all():
        raise InvalidInputError("alpha_deg", f"expected a scalar or {f.shape} finite angles [deg], got {alpha_deg!r}")
    if not (math.isfinite(fps) and fps > 0):
        raise InvalidInputError("fps", f"must be > 0, got {fps!r}")
    out = check_output_path(out_path, (".gif",), "out_path")
    margins = Margins.none() if margins is None else margins
    fig = new_figure((6.4, 5.6))
    writer = PillowWriter(fps=fps)
    with writer.saving(fig, str(out), dpi):
        for k in range(f.size):
            fig.clear()
            ax = fig.add_subplot(1, 1, 1)
            ws = Workspace(torso, Load(float(f[k]), float(a[k])), tau_limits_nm, margins)
            plot_workspace(ws, ax=ax, title=f"frame {k + 1}/{f.size}: {ws.load.describe()}", grid_n=260)
            fig.tight_layout()
            writer.grab_frame()
    log.info("wrote %s (%d frames)", out, f.size)
    return out
