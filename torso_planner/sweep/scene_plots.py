"""Figures of a sweep with scenes (matplotlib, lazily, Agg), from the records of ``SweepStore``.

* ``scene_success_vs_payload.png``: task success rate vs payload, one panel per scene (family, or
  listed scene; ``->target`` for a pick and place), one line per planner, 95 % Wilson intervals;
* ``scene_plan_times.png``: plan time of every planned motion phase [ms], per scene x planner
  (box plots, log axis; timings are noisy on a loaded machine);
* ``scene_durations.png``: retimed duration of the successful tasks [s] per planner, one group per
  scene and one over all (box plots with the individual runs).
Records without a scene are left out. Called by ``sweep_plots.plot_all`` when records have scenes.
"""
from __future__ import annotations

import math
from collections import defaultdict
from pathlib import Path

import numpy as np

from torso_planner.errors import InvalidInputError

from torso_planner.plotting import pyplot, save_and_close
from torso_planner.sweep.records import planner_label
from torso_planner.sweep.scene_report import ALL, has_scene, phase_times, scene_key
from torso_planner.sweep.stats import n_label, rate_arrays, tally, wilson_interval


def success_by_scene(records) -> dict:
    """{scene: {planner: (payloads (P,), successes (P,), trials (P,))}} of the scene records."""
    acc: dict = defaultdict(lambda: defaultdict(lambda: defaultdict(lambda: [0, 0])))
    for r in records:
        if not has_scene(r):
            continue
        tally(acc[scene_key(r)][planner_label(r)][float(r["payload_kg"])], r["success"])
    return {s: {p: rate_arrays(by_m) for p, by_m in sorted(acc[s].items())} for s in sorted(acc)}


def _grid(n: int):
    cols = min(n, 3)
    return (n + cols - 1) // cols, cols


def plot_scene_success(records, path) -> Path:
    table = success_by_scene(records)
    if not table:
        raise InvalidInputError("records", "no record has a scene")
    plt = pyplot()
    rows, cols = _grid(len(table))
    fig, axes = plt.subplots(rows, cols, figsize=(4.6 * cols, 3.6 * rows), sharey=True, squeeze=False)
    planners = sorted({p for by_p in table.values() for p in by_p})
    colour = {p: f"C{i}" for i, p in enumerate(planners)}
    for ax, s in zip(axes.flat, table):
        span = max((ms.max() - ms.min() for ms, _, _ in table[s].values()), default=0.0) or 1.0
        for j, (p, (ms, k, n)) in enumerate(table[s].items()):
            lo, hi = wilson_interval(k, n)
            off = (j - (len(table[s]) - 1) / 2) * 0.01 * span
            ax.plot(ms + off, k / n, "o-", ms=4, color=colour[p], label=f"{p} (n = {n_label(n)})")
            ax.vlines(ms + off, lo, hi, color=colour[p], lw=1.0, alpha=0.7)
        ax.set(title=s, xlabel="payload [kg]", ylim=(-0.02, 1.02))
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="lower left")
    for ax in axes.flat[len(table):]:
        ax.set_visible(False)
    for row in axes:
        row[0].set_ylabel("task success rate")
    fig.suptitle("Success vs payload per scene and planner (95 % Wilson intervals)", fontsize=10)
    return save_and_close(plt, fig, path)


def _boxes(ax, groups: dict, ylabel: str, log: bool) -> None:
    """Box plots of {(scene, planner): values}, grouped by scene, coloured by planner."""
    keys = sorted(groups, key=lambda k: (k[0] == ALL, k))
    planners = sorted({p for _, p in keys})
    colour = {p: f"C{i}" for i, p in enumerate(planners)}
    pos, x, ticks, labels = [], 0.0, [], []
    last = None
    for s, p in keys:
        if s != last:
            if last is not None:
                x += 0.8
            ticks.append(x + 0.5 * (len([k for k in keys if k[0] == s]) - 1))
            labels.append(s)
            last = s
        pos.append(x)
        x += 1.0
    data = [groups[k] or [math.nan] for k in keys]
    bp = ax.boxplot(data, positions=pos, widths=0.7, showfliers=False, patch_artist=True)
    for patch, (s, p) in zip(bp["boxes"], keys):
        patch.set(facecolor=colour[p], alpha=0.35)
    rng = np.random.default_rng(0)                 # jitter of the dots only
    for xp, k in zip(pos, keys):
        v = np.asarray(groups[k], float)
        ax.plot(xp + rng.uniform(-0.2, 0.2, v.size), v, ".", ms=2, color=colour[k[1]], alpha=0.5)
    ax.set_xticks(ticks, labels, rotation=20, fontsize=8)
    for p in planners:
        ax.plot([], [], "s", color=colour[p], alpha=0.5, label=p)
    ax.legend(fontsize=7)
    if log and any(len(v) for v in groups.values()):
        ax.set_yscale("log")
    ax.set_ylabel(ylabel)
    ax.grid(alpha=0.3, axis="y")


def plot_scene_plan_times(records, path) -> Path:
    acc = phase_times([r for r in records if has_scene(r)])
    groups = {(s, p): [1e3 * t for t in v if t > 0] for s, by_p in acc.items() for p, v in by_p.items()}
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(max(6.0, 0.55 * len(groups) + 2), 4.2))
    if groups:
        _boxes(ax, groups, "plan time per motion phase [ms]", log=True)
    else:
        ax.text(0.5, 0.5, "no planned motion phases", transform=ax.transAxes, ha="center", va="center")
    ax.set_title("Plan time per motion phase, per scene and planner (wall clock)")
    return save_and_close(plt, fig, path)


def plot_scene_durations(records, path) -> Path:
    groups: dict = defaultdict(list)
    for r in records:
        d = r.get("duration_s")
        if has_scene(r) and r["success"] and isinstance(d, (int, float)) and math.isfinite(d):
            groups[(scene_key(r), planner_label(r))].append(float(d))
            groups[(ALL, planner_label(r))].append(float(d))
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(max(6.0, 0.55 * len(groups) + 2), 4.2))
    if groups:
        _boxes(ax, dict(groups), "retimed task duration [s]", log=True)
    else:
        ax.text(0.5, 0.5, "no successful task", transform=ax.transAxes, ha="center", va="center")
    ax.set_title("Retimed duration of the verified tasks per planner (per scene and over all)")
    return save_and_close(plt, fig, path)


def plot_scene_figures(records, out_dir) -> dict[str, Path]:
    """The three figures into ``out_dir``; {} when no record has a scene."""
    records = [r for r in records if has_scene(r)]
    if not records:
        return {}
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    return {"scene_success_vs_payload": plot_scene_success(records, out_dir / "scene_success_vs_payload.png"),
            "scene_plan_times": plot_scene_plan_times(records, out_dir / "scene_plan_times.png"),
            "scene_durations": plot_scene_durations(records, out_dir / "scene_durations.png")}


__all__ = ["plot_scene_figures", "plot_scene_success", "plot_scene_plan_times", "plot_scene_durations",
           "success_by_scene", "has_scene"]
