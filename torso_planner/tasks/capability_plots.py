"""Figures of the capability map: largest payload vs distance, and a top view of the floor."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from torso_planner.plotting import pyplot, save_and_close

BASE_RADIUS_M = 0.35
"""Radius of the mobile base drawn in the top view [m] (schematic: an assumption, not a measured footprint)."""


def plot_curves(curves, path, marks_kg=(10.0, 20.0)) -> Path:
    """Largest liftable payload vs object distance, one curve per setting, with the certified band."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(8, 4.8))
    drawn = set()
    for c in curves:
        line, = ax.plot(c.distances_m, c.payload_kg, lw=1.6, label=c.setting.name)
        if np.isfinite(c.upper_kg).any():
            ax.fill_between(c.distances_m, c.payload_kg, c.upper_kg, color=line.get_color(), alpha=0.25, lw=0)
        if not np.isfinite(c.payload_kg).any():
            line.set_label(f"{c.setting.name}: nothing liftable")
        for d, (status, motion) in sorted(c.confirm.items()):
            static = c.payload_kg[int(np.argmin(np.abs(c.distances_m - d)))]
            if status == "ok":
                ax.plot([d], [static], "o", color=line.get_color(), ms=3.5, mfc="none")
                drawn.add("o")
            else:
                ax.plot([d], [static], "x", color=line.get_color(), ms=6)
                drawn.add("x")
                if motion is not None:
                    ax.plot([d], [motion], "v", color=line.get_color(), ms=4)
                    drawn.add("v")
    for m in marks_kg:
        ax.axhline(m, color="0.6", lw=0.7, ls=":")
    ax.set_xlabel("object distance from the hip axis d [m]")
    ax.set_ylabel("largest liftable payload [kg]")
    keys = {"o": "o: lift verified", "x": "x: grasp holds, motion fails", "v": "v: largest payload that moves"}
    legend = "; ".join(["band: certified bound"] + [keys[k] for k in "oxv" if k in drawn])
    ax.set_title(f"Largest payload liftable from the floor\n({legend})", fontsize=9)
    ax.set_ylim(bottom=0.0)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return save_and_close(plt, fig, path)


def plot_top_view(curve, q1_range_rad, path) -> Path:
    """The floor seen from above: the largest payload at every place the torso can turn to (the
    q1 sector) and reach; the robot's base drawn schematically at the origin."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(7.4, 6.2), subplot_kw={"projection": "polar"})
    lo, hi = q1_range_rad
    th = np.linspace(lo, hi, 181)
    r = curve.distances_m
    pay = np.ma.masked_invalid(curve.payload_kg)
    T, R = np.meshgrid(th, r)
    P = np.tile(pay[:, None], (1, th.size))
    pcm = ax.pcolormesh(T, R, P, shading="auto", cmap="viridis")
    ax.set_theta_zero_location("N")          # forward (x of the robot) up
    ax.set_theta_direction(1)
    ring = np.linspace(0, 2 * math.pi, 200)
    ax.plot(ring, np.full(ring.size, BASE_RADIUS_M), color="k", lw=1.2, ls="-.", zorder=3)
    ax.text(math.radians(180), BASE_RADIUS_M * 0.5, f"mobile base\n(schematic,\nr = {BASE_RADIUS_M:g} m)",
            ha="center", va="center", fontsize=7, zorder=4)
    for m, style in ((10.0, "-"), (20.0, "--")):
        rng = curve.range_for(m)
        if rng:
            for rr in rng:
                ax.plot(th, np.full(th.size, rr), color="red", lw=1.0, ls=style)
    ax.set_rmax(float(r.max()))
    ax.set_title(f"Largest payload [kg] by object position ({curve.setting.name});\n"
                 f"red: 10 kg (solid) and 20 kg (dashed) ranges; q1 sector {math.degrees(lo):.0f}..{math.degrees(hi):.0f} deg"
                 f"; 0 deg = forward",
                 fontsize=9)
    fig.colorbar(pcm, ax=ax, shrink=0.7, label="kg")
    return save_and_close(plt, fig, path)
