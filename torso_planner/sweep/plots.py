"""Figures of a sweep (matplotlib, imported lazily, Agg backend): from the records of ``SweepStore``.

* ``success_vs_payload.png``: lift success rate vs payload with 95 % Wilson score intervals, one
  line per setting (planner x margins x torque limit);
* ``plan_times.png``: distributions of the plan time and of the end-to-end time per setting;
* ``duration_vs_payload.png``: trajectory duration of the successful lifts vs payload (median and
  the individual runs);
* ``workspace_map.png``: grasp positions (TCP x, z) of successful lifts, each cell shaded by the
  largest payload lifted from it;
* ``success_planned_vs_executed.png`` (sweeps that execute their lifts, ``execute = true``): one
  panel per setting, side by side: the planned success rate, the executed one (planned *and*
  executed within tolerance in MuJoCo, of all runs), and the executed share of the planned lifts
  split by whether the drawn actual payload was inside or outside the payload tolerance; 95 %
  Wilson intervals. Records without execution fields (a sweep that did not execute, or records
  written before they existed) are left out;
* a sweep with scenes also gets ``torso_planner.sweep.scene_plots``' figures: success vs payload per
  scene and planner, plan time per motion phase per scene and planner, retimed duration per planner.
"""
from __future__ import annotations

import math
from collections import defaultdict
from pathlib import Path

import numpy as np

from torso_planner.errors import InvalidInputError
from torso_planner.plotting import pyplot, save_and_close
from torso_planner.sweep.records import RUN_STATUSES, planner_label
from torso_planner.sweep.scene_plots import plot_scene_figures
from torso_planner.sweep.stats import n_label, rate_arrays, tally, wilson_interval  # wilson_interval: also this API


def _setting(r: dict) -> tuple:
    return (planner_label(r), r["margins"], float(r["tau_limit_nm"]))


def _labels(settings) -> dict:
    """Label each setting by the parts that vary between them."""
    settings = list(settings)
    vary = [len({s[i] for s in settings}) > 1 for i in range(3)]
    fmt = (lambda v: str(v), lambda v: f"margins {v}", lambda v: f"{v:g} N m")
    out = {}
    for s in settings:
        parts = [fmt[i](s[i]) for i in range(3) if vary[i] or i == 0]
        out[s] = ", ".join(parts)
    return out


def success_table(records) -> dict:
    """{setting: (payloads (P,), successes (P,), trials (P,))}; setting = (planner, margins, tau_limit_nm)."""
    acc: dict = defaultdict(lambda: defaultdict(lambda: [0, 0]))
    for r in records:
        tally(acc[_setting(r)][float(r["payload_kg"])], r["success"])
    return {s: rate_arrays(by_p) for s, by_p in acc.items()}


def has_execution(record: dict) -> bool:
    """The record carries an execution outcome (``executed_ok`` true or false; NaN when it was not executed)."""
    return isinstance(record.get("executed_ok"), bool)


def execution_table(records) -> dict:
    """{setting: {series: (payloads (P,), successes (P,), trials (P,))}} of the records that carry an execution.

    Series (``EXEC_SERIES_STYLE``): ``planned`` (``success`` of all runs), ``executed`` (``executed_ok``
    of all runs: planned and executed within tolerance, so never above ``planned``), and the
    executed share of the *planned* lifts whose drawn actual payload was inside / outside the
    tolerance (``executed | planned, inside tolerance`` / ``... outside tolerance``).
    """
    acc: dict = defaultdict(lambda: defaultdict(lambda: defaultdict(lambda: [0, 0])))
    for r in records:
        if not has_execution(r):
            continue
        p = float(r["payload_kg"])
        cells = acc[_setting(r)]
        planned = bool(r["success"])
        side = "inside" if r.get("payload_error_inside") is True else "outside"
        counts = [("planned", planned), ("executed", r["executed_ok"])]
        if planned:
            counts.append((f"executed | planned, {side} tolerance", r["executed_ok"]))
        for series, ok in counts:
            tally(cells[series][p], ok)
    return {s: {series: rate_arrays(by_p) for series, by_p in by_series.items()} for s, by_series in acc.items()}


EXEC_SERIES_STYLE = {"planned": ("o-", "C0"), "executed": ("D-", "C1"),
                     "executed | planned, inside tolerance": ("s--", "C2"),
                     "executed | planned, outside tolerance": ("^:", "C3")}
"""Marker/line style and colour of each series of ``success_planned_vs_executed.png``."""


def plot_planned_vs_executed(records, path) -> Path:
    """``success_planned_vs_executed.png``: planned vs executed success per setting (see the module docstring)."""
    table = execution_table(records)
    if not table:
        raise InvalidInputError("records", "no record carries an execution outcome (run the sweep with --execute)")
    plt = pyplot()
    labels = _labels(table)
    keys = sorted(table)
    fig, axes = plt.subplots(1, len(keys), figsize=(5.2 * len(keys), 4.4), sharey=True, squeeze=False)
    for ax, s in zip(axes[0], keys):
        span = max((ps.max() - ps.min() for ps, _, _ in table[s].values()), default=0.0) or 1.0
        for j, series in enumerate(EXEC_SERIES_STYLE):
            if series not in table[s]:
                continue
            ps, k, n = table[s][series]
            lo, hi = wilson_interval(k, n)
            off = (j - 1.5) * 0.006 * span
            style, colour = EXEC_SERIES_STYLE[series]
            ax.plot(ps + off, k / n, style, ms=4, color=colour, label=f"{series} (n = {n_label(n)})")
            ax.vlines(ps + off, lo, hi, color=colour, lw=0.8, alpha=0.7)
        ax.set(xlabel="payload [kg]", title=labels[s], ylim=(-0.02, 1.02))
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="lower left")
    axes[0][0].set_ylabel("success rate")
    fig.suptitle("Planned vs executed in MuJoCo (executed: TCP <= 5 mm, no saturation, inside Table I; "
                 "95 % Wilson intervals)", fontsize=9)
    return save_and_close(plt, fig, path)


def plot_success_vs_payload(records, path) -> Path:
    plt = pyplot()
    table = success_table(records)
    labels = _labels(table)
    fig, ax = plt.subplots(figsize=(7, 4.2))
    span = max((max(ps) - min(ps) for ps, _, _ in table.values()), default=0.0) or 1.0
    for j, (s, (ps, k, n)) in enumerate(sorted(table.items())):
        lo, hi = wilson_interval(k, n)
        rate = k / n
        off = (j - (len(table) - 1) / 2) * 0.004 * span      # a small shift so that equal lines stay visible
        line, = ax.plot(ps + off, rate, "o-", ms=3, label=f"{labels[s]} (n = {n_label(n)} per payload)")
        ax.fill_between(ps + off, lo, hi, color=line.get_color(), alpha=0.15, lw=0)
        ax.vlines(ps + off, lo, hi, color=line.get_color(), lw=0.8, alpha=0.7)
    ax.set(xlabel="payload [kg]", ylabel="lift success rate", ylim=(-0.02, 1.02),
           title="Lift-from-floor success vs payload (95 % Wilson intervals)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return save_and_close(plt, fig, path)


def plot_plan_times(records, path) -> Path:
    plt = pyplot()
    groups: dict = defaultdict(lambda: ([], []))
    for r in records:
        if r["status"] in RUN_STATUSES:
            continue
        g = groups[_setting(r)]
        for lst, key in ((g[0], "plan_s"), (g[1], "total_s")):
            v = r.get(key)
            if isinstance(v, (int, float)) and math.isfinite(v) and v > 0:
                lst.append(1e3 * v)
    labels = _labels(groups)
    keys = sorted(groups)
    fig, axes = plt.subplots(1, 2, figsize=(9, 4))
    for ax, i, title in ((axes[0], 0, "plan time (both phases, incl. direct-segment checks)"), (axes[1], 1, "end-to-end time")):
        data = [groups[k][i] or [math.nan] for k in keys]
        ax.boxplot(data, showfliers=True, flierprops=dict(ms=2))
        ax.set_xticks(range(1, len(keys) + 1), [labels[k] for k in keys], rotation=20, fontsize=8)
        if any(groups[k][i] for k in keys):
            ax.set_yscale("log")
        else:                          # e.g. every run failed before planning: nothing to put on a log axis
            ax.text(0.5, 0.5, "no timed runs", transform=ax.transAxes, ha="center", va="center", color="0.4")
        ax.set(ylabel="time [ms]", title=title)
        ax.grid(alpha=0.3, axis="y")
    return save_and_close(plt, fig, path)


def plot_duration_vs_payload(records, path) -> Path:
    plt = pyplot()
    groups: dict = defaultdict(lambda: defaultdict(list))
    for r in records:
        if r["success"] and math.isfinite(float(r["duration_s"])):
            groups[_setting(r)][float(r["payload_kg"])].append(float(r["duration_s"]))
    labels = _labels(groups) if groups else {}
    fig, ax = plt.subplots(figsize=(7, 4.2))
    for j, (s, by_p) in enumerate(sorted(groups.items())):
        ps = np.array(sorted(by_p))
        off = (j - (len(groups) - 1) / 2) * 0.25
        for p in ps:
            ax.plot(np.full(len(by_p[p]), p + off), by_p[p], ".", ms=2, alpha=0.3, color=f"C{j}")
        ax.plot(ps + off, [np.median(by_p[p]) for p in ps], "o-", ms=4, color=f"C{j}", label=f"{labels[s]} (median)")
    ax.set(xlabel="payload [kg]", ylabel="trajectory duration [s]",
           title="Duration of the verified lifts (approach + grasp + lift)")
    ax.grid(alpha=0.3)
    if groups:
        ax.legend(fontsize=8)
    return save_and_close(plt, fig, path)


def liftable_map(records, cell_m: float = 0.02):
    """Largest payload lifted successfully per grasp cell: (x edges (X+1,), z edges (Z+1,), (Z, X) kg or NaN)."""
    pts = np.array([(float(r["grasp_x_m"]), float(r["grasp_z_m"]), float(r["payload_kg"])) for r in records
                    if r["success"] and math.isfinite(float(r["grasp_x_m"]))]).reshape(-1, 3)
    if pts.shape[0] == 0:
        return np.array([0.0, cell_m]), np.array([0.0, cell_m]), np.full((1, 1), np.nan)
    x0, z0 = np.floor(pts[:, :2].min(axis=0) / cell_m) * cell_m
    x1, z1 = np.ceil(pts[:, :2].max(axis=0) / cell_m + 1e-9) * cell_m + cell_m
    xe = np.arange(x0, x1 + cell_m / 2, cell_m)
    ze = np.arange(z0, z1 + cell_m / 2, cell_m)
    grid = np.full((len(ze) - 1, len(xe) - 1), np.nan)
    ix = np.clip(((pts[:, 0] - x0) / cell_m).astype(int), 0, len(xe) - 2)
    iz = np.clip(((pts[:, 1] - z0) / cell_m).astype(int), 0, len(ze) - 2)
    for i, j, p in zip(iz, ix, pts[:, 2]):
        grid[i, j] = p if np.isnan(grid[i, j]) else max(grid[i, j], p)
    return xe, ze, grid


def plot_workspace_map(records, path, cell_m: float = 0.02) -> Path:
    plt = pyplot()
    xe, ze, grid = liftable_map(records, cell_m)
    fig, ax = plt.subplots(figsize=(7.5, 4.8))
    mesh = ax.pcolormesh(xe, ze, np.ma.masked_invalid(grid), cmap="viridis", shading="flat")
    fig.colorbar(mesh, ax=ax, label="largest payload lifted [kg]", shrink=0.8)
    t = np.linspace(0, 2 * np.pi, 200)
    ax.plot(0.6 * np.sin(t), 0.6 * np.cos(t), "k:", lw=0.8, label="l2 + l3 reach")
    ax.plot([0], [0], "k+", ms=10, label="q2 axis (hip)")
    ax.set(xlabel="grasp TCP x [m]", ylabel="grasp TCP z [m]", aspect="equal",
           title=f"Largest liftable payload by grasp position ({cell_m * 100:g} cm cells)")
    pad = 0.1
    ax.set_xlim(min(xe[0], 0.0) - pad, max(xe[-1], 0.0) + pad)
    ax.set_ylim(min(ze[0], 0.0) - 2 * pad, max(ze[-1], 0.0) + 2 * pad)
    ax.legend(fontsize=8, loc="upper left")
    return save_and_close(plt, fig, path)


def plot_all(records, out_dir) -> dict[str, Path]:
    """All figures into ``out_dir`` (the planned-vs-executed one when a record carries an execution); returns {name: path}."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    records = list(records)
    if not records:
        raise InvalidInputError("records", "no runs to plot")
    out = {
        "success_vs_payload": plot_success_vs_payload(records, out_dir / "success_vs_payload.png"),
        "plan_times": plot_plan_times(records, out_dir / "plan_times.png"),
        "duration_vs_payload": plot_duration_vs_payload(records, out_dir / "duration_vs_payload.png"),
        "workspace_map": plot_workspace_map(records, out_dir / "workspace_map.png"),
    }
    if any(has_execution(r) for r in records):
        out["success_planned_vs_executed"] = plot_planned_vs_executed(records,
                                                                      out_dir / "success_planned_vs_executed.png")
    out.update(plot_scene_figures(records, out_dir))       # {} without scenes
    return out
