"""Figures of a scene: a side view in the vertical plane of the object's azimuth and a top view.

Side view: the solids *cut* by the vertical plane through the q1 axis at azimuth phi (filled), with
their projections onto that plane (light outlines) behind; the robot drawn in that plane at a
state (default: standing, facing the object). Top view: footprints of all solids, the object, the
place targets, the azimuth line and the robot's footprint. matplotlib is imported lazily (Agg);
the functions write PNG (or PDF/SVG) files and return their paths.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from torso_planner.plotting import pyplot, save_and_close

from torso_planner.model.torso import Torso
from torso_planner.world.robot_model import RobotCollisionModel
from torso_planner.world.scene import Scene
from torso_planner.world.solids import Box, Cylinder



def _line_box_section(box: Box, phi: float):
    """(s0, s1) of the line {s e(phi)} inside the footprint of ``box``, or None."""
    c, s = math.cos(math.radians(box.yaw_deg)), math.sin(math.radians(box.yaw_deg))
    e = np.array([math.cos(phi), math.sin(phi)])
    o = -np.asarray(box.centre_m[:2])
    lo_, hi_ = -math.inf, math.inf
    for axis, h in ((np.array([c, s]), 0.5 * box.size_m[0]), (np.array([-s, c]), 0.5 * box.size_m[1])):
        p0, dp = float(axis @ o), float(axis @ e)
        if abs(dp) < 1e-12:
            if abs(p0) > h:
                return None
            continue
        t0, t1 = sorted(((-h - p0) / dp, (h - p0) / dp))
        lo_, hi_ = max(lo_, t0), min(hi_, t1)
    return (lo_, hi_) if lo_ < hi_ else None


def _line_disc_section(cyl: Cylinder, phi: float):
    e = np.array([math.cos(phi), math.sin(phi)])
    c = np.asarray(cyl.centre_m[:2])
    m = float(c @ e)
    d2 = cyl.radius_m ** 2 - (float(c @ c) - m * m)
    if d2 <= 0.0:
        return None
    return (m - math.sqrt(d2), m + math.sqrt(d2))


def _projection(solid, phi: float) -> tuple[float, float]:
    e = np.array([math.cos(phi), math.sin(phi)])
    if isinstance(solid, Box):
        p = solid.corners_xy() @ e
        return float(p.min()), float(p.max())
    m = float(np.asarray(solid.centre_m[:2]) @ e)
    return m - solid.radius_m, m + solid.radius_m


def _all_solids(scene: Scene):
    out = [(s, "#9aa5b1") for s in scene.solids]
    if scene.object is not None:
        out.append((scene.object.as_box(), "#e39b2d"))
    return out


def robot_state(scene: Scene, state_rad):
    if state_rad is not None:
        return np.asarray(state_rad, float)
    phi = scene.object.azimuth_rad if scene.object is not None else 0.0
    q2, q3 = Torso.justin().stand_q_deg                # the standing pose drawn by default
    return np.array([phi, math.radians(q2), math.radians(q3)])


def side_view(scene: Scene, path, *, model: RobotCollisionModel | None = None, state_rad=None,
              held: bool = False, paths=()) -> Path:
    """Side view in the plane of the object's azimuth (the robot's q1 at ``state_rad``[0]).

    ``paths``: (name, (K, 3) (q1, x, z)) TCP paths to draw, each point at its distance along its
    own azimuth (x) and its height (hip height + z).
    """
    from matplotlib.patches import Rectangle
    plt = pyplot()
    model = RobotCollisionModel.default() if model is None else model
    q = robot_state(scene, state_rad)
    phi = float(q[0])
    fig, ax = plt.subplots(figsize=(8, 6))
    for solid, colour in _all_solids(scene):
        z0, z1 = solid.z_range_m
        p0, p1 = _projection(solid, phi)
        ax.add_patch(Rectangle((p0, z0), p1 - p0, z1 - z0, fill=False, ec=colour, lw=0.8, ls="--", zorder=1))
        sec = _line_box_section(solid, phi) if isinstance(solid, Box) else _line_disc_section(solid, phi)
        if sec is not None:
            ax.add_patch(Rectangle((sec[0], z0), sec[1] - sec[0], z1 - z0, color=colour, alpha=0.85, zorder=2))
            ax.text(0.5 * (sec[0] + sec[1]), z1 + 0.01, solid.name, ha="center", va="bottom", fontsize=7)
    for p in scene.places:
        s_ = float(np.asarray(p.centre_m[:2]) @ [math.cos(phi), math.sin(phi)])
        ax.plot(s_, p.centre_m[2], marker="x", color="seagreen", ms=9, zorder=5)
        ax.text(s_, p.centre_m[2] + 0.02, f"place {p.name} (projected)", fontsize=7, color="seagreen", ha="center")
    parts = model.parts(q, held=held)
    # robot points by their coordinate along e(phi): exact when q1 = phi (the default state)
    e = np.array([math.cos(phi), math.sin(phi)])
    for a, b, r in ((parts.hip[0], parts.elbow[0], parts.link_radii_m[0]),
                    (parts.elbow[0], parts.tcp[0], parts.link_radii_m[1])):
        _stadium(ax, (float(a[:2] @ e), a[2]), (float(b[:2] @ e), b[2]), r)
    boxes = [(parts.chest_centre[0], parts.chest_half_m, "chest")]
    if parts.payload_centre is not None:
        boxes.append((parts.payload_centre[0], parts.payload_half_m, "payload"))
    for centre, half, name in boxes:
        s_ = float(centre[:2] @ e)
        ax.add_patch(Rectangle((s_ - half[0], centre[2] - half[2]), 2 * half[0], 2 * half[2], fill=False,
                               ec="#3465a4", lw=1.5, zorder=4))
        ax.text(s_, centre[2], name, ha="center", va="center", fontsize=7, color="#3465a4")
    ax.plot(float(parts.tcp[0, :2] @ e), parts.tcp[0, 2], "o", color="#3465a4", ms=4, zorder=5)
    for k, (name, pts) in enumerate(paths):
        pts = np.asarray(pts, float)
        ax.plot(pts[:, 1], model.hip_height_m + pts[:, 2], "-", lw=1.6, color=f"C{k % 10}", label=name, zorder=6)
    if len(paths):
        ax.legend(loc="upper right", fontsize=7, title="TCP paths")
    ax.axhline(0.0, color="k", lw=1.0)
    ax.set_aspect("equal")
    ax.set_xlim(-1.0, 1.6)
    ax.set_ylim(-0.05, 2.0)
    ax.set_xlabel(f"distance along azimuth {math.degrees(phi):.0f} deg [m]")
    ax.set_ylabel("z [m]")
    ax.set_title(f"scene {scene.name!r}: side view (section filled, projections dashed)")
    return save_and_close(plt, fig, path)


def _stadium(ax, a, b, r):
    """Outline of a capsule of radius r around the segment a-b (2-D)."""
    from matplotlib.patches import Circle
    a, b = np.asarray(a, float), np.asarray(b, float)
    d = b - a
    n = np.array([-d[1], d[0]]) / (np.linalg.norm(d) or 1.0)
    for sgn in (1.0, -1.0):
        ax.plot([a[0] + sgn * r * n[0], b[0] + sgn * r * n[0]], [a[1] + sgn * r * n[1], b[1] + sgn * r * n[1]],
                color="#3465a4", lw=1.2, zorder=4)
    for c in (a, b):
        ax.add_patch(Circle(c, r, fill=False, ec="#3465a4", lw=1.2, zorder=4))
    ax.plot([a[0], b[0]], [a[1], b[1]], color="#3465a4", lw=0.6, ls=":", zorder=4)


def top_view(scene: Scene, path, *, model: RobotCollisionModel | None = None, state_rad=None,
             held: bool = False) -> Path:
    """Top view: footprints of the solids, object, place targets, the robot and the azimuth line."""
    from matplotlib.patches import Circle, Polygon
    plt = pyplot()
    model = RobotCollisionModel.default() if model is None else model
    q = robot_state(scene, state_rad)
    fig, ax = plt.subplots(figsize=(7, 7))
    for solid, colour in _all_solids(scene):
        if isinstance(solid, Box):
            ax.add_patch(Polygon(solid.corners_xy(), closed=True, color=colour, alpha=0.6, zorder=2))
        else:
            ax.add_patch(Circle(solid.centre_m[:2], solid.radius_m, color=colour, alpha=0.6, zorder=2))
        ax.text(solid.centre_m[0], solid.centre_m[1], f"{solid.name}\n{solid.z_range_m[1]:.2f} m", fontsize=6,
                ha="center", va="center", zorder=6)
    if scene.object is not None:
        for p in scene.places:
            ax.add_patch(Polygon(scene.object.as_box(p.centre_m, p.name).corners_xy(), closed=True, fill=False,
                                 ec="seagreen", lw=1.5, ls="--", zorder=5))
            ax.text(p.centre_m[0], p.centre_m[1], f"place {p.name}", fontsize=7, color="seagreen", ha="center")
    parts = model.parts(q, held=held)
    e = np.array([math.cos(q[0]), math.sin(q[0])])
    ax.plot([0.0, 1.5 * e[0]], [0.0, 1.5 * e[1]], color="#3465a4", lw=0.8, ls=":", zorder=3)
    boxes = [(parts.chest_centre[0], parts.chest_half_m)]
    if parts.payload_centre is not None:
        boxes.append((parts.payload_centre[0], parts.payload_half_m))
    for centre, half in boxes:
        b = Box("robot", tuple(centre), tuple(2 * half), math.degrees(q[0]))
        ax.add_patch(Polygon(b.corners_xy(), closed=True, fill=False, ec="#3465a4", lw=1.5, zorder=4))
    for a, b_, r in ((parts.hip[0], parts.elbow[0], parts.link_radii_m[0]),
                     (parts.elbow[0], parts.tcp[0], parts.link_radii_m[1])):
        _stadium(ax, a[:2], b_[:2], r)
    ax.plot(0.0, 0.0, "+", color="k", ms=10)
    ax.set_aspect("equal")
    ax.set_xlim(-1.2, 1.6)
    ax.set_ylim(-1.4, 1.4)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title(f"scene {scene.name!r}: top view (labels: top height)")
    return save_and_close(plt, fig, path)
