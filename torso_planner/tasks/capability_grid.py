"""The lower bound of a capability map: the best grid pose's closed-form capacity in each object distance's reach disc.

A TCP grid (default 1 mm) is scanned row by row; the reach disc moves along x with the object
distance, so each row contributes a sliding-window maximum (the whole map is one pass over the
grid); then a grid ten times finer around each distance's best pose raises the bound
(``torso_planner.tasks.capability``).
"""
from __future__ import annotations

import math

import numpy as np

from torso_planner.model.load import Load
from torso_planner.model.margins import Margins
from torso_planner.model.reach import ReachModel
from torso_planner.model.torso import Torso
from torso_planner.workspace.capacity import payload_capacity_kg
from torso_planner.workspace.workspace import Workspace


def grid_lower_bound(torso: Torso, reach: ReachModel, margins: Margins, distances: np.ndarray, step_m: float):
    """(capacity (N,) [kg] of the best grid pose in each disc, pose (N, 2)) by sliding-window maxima."""
    from scipy.ndimage import maximum_filter1d     # scipy.ndimage on first use (the CLI imports this stage)
    lim = torso.tau_limits_nm
    ws_a = Workspace(torso, Load.carried(torso), lim, margins)
    rmax = torso.l2_m + torso.l3_m
    centre0, radius = reach.disc(float(distances[0]))
    xc = distances - distances[0] + centre0[0]                     # disc centres' x, aligned with the grid
    zc = centre0[1]
    k_lo = int(math.floor((-rmax - radius - xc[0]) / step_m)) - 1
    k_hi = int(math.ceil((rmax + radius - xc[0]) / step_m)) + 1
    xs = xc[0] + step_m * np.arange(k_lo, k_hi + 1)
    col_of_centre = np.rint((xc - xs[0]) / step_m).astype(int)
    zs = np.arange(max(zc - radius, -rmax), min(zc + radius, rmax) + step_m / 2, step_m)
    inside_x = np.abs(xs) <= rmax
    best = np.full(distances.size, -np.inf)
    best_pose = np.full((distances.size, 2), np.nan)
    for z in zs:
        if (z - zc) ** 2 > radius * radius:          # the row misses every disc
            continue
        w = math.sqrt(radius * radius - (z - zc) ** 2)
        n = int(math.floor(w / step_m + 1e-9))
        row = np.full(xs.size, -np.inf)
        cols = np.flatnonzero(inside_x & (xs * xs + z * z <= rmax * rmax))
        if cols.size == 0:
            continue
        pts = np.column_stack([xs[cols], np.full(cols.size, z)])
        cap = payload_capacity_kg(torso, margins, lim, pts)
        cap = np.where(ws_a.valid(pts), cap, -np.inf)
        row[cols] = cap
        if not np.isfinite(row).any() and not np.isposinf(row).any():
            continue
        win = maximum_filter1d(row, size=2 * n + 1, mode="constant", cval=-np.inf)
        v = win[col_of_centre]
        better = v > best
        if better.any():
            best = np.where(better, v, best)
            for i in np.flatnonzero(better):       # the pose: the best column inside this row's window
                c = col_of_centre[i]
                a, b = max(c - n, 0), min(c + n + 1, row.size)
                best_pose[i] = (xs[a + int(np.argmax(row[a:b]))], z)
    return best, best_pose


def refine_locally(torso: Torso, reach: ReachModel, margins: Margins, distances: np.ndarray, best: np.ndarray,
                   pose: np.ndarray, step_m: float, factor: int = 10):
    """Raise each distance's lower bound on a grid ``factor`` times finer within +-1.5 cells of its best pose."""
    lim = torso.tau_limits_nm
    ws_a = Workspace(torso, Load.carried(torso), lim, margins)
    off = np.arange(-1.5 * factor, 1.5 * factor + 1) * (step_m / factor)
    ox, oz = np.meshgrid(off, off)
    local = np.column_stack([ox.ravel(), oz.ravel()])                  # (L, 2)
    idx = np.flatnonzero(np.isfinite(pose).all(axis=1) & np.isfinite(best))
    best, pose = best.copy(), pose.copy()
    for chunk in np.array_split(idx, max(1, idx.size // 64)):
        if chunk.size == 0:
            continue
        pts = (pose[chunk, None, :] + local[None, :, :]).reshape(-1, 2)
        centres = np.array([reach.disc(float(distances[i]))[0] for i in chunk])
        radius = reach.disc(float(distances[chunk[0]]))[1]
        inside = np.hypot(*(pts.reshape(chunk.size, -1, 2) - centres[:, None, :]).transpose(2, 0, 1)) <= radius
        cap = payload_capacity_kg(torso, margins, lim, pts)
        cap = np.where(ws_a.valid(pts) & inside.ravel(), cap, -np.inf).reshape(chunk.size, -1)
        k = np.argmax(cap, axis=1)
        v = cap[np.arange(chunk.size), k]
        better = v > best[chunk]
        best[chunk[better]] = v[better]
        pose[chunk[better]] = pts.reshape(chunk.size, -1, 2)[better, k[better]]
    return best, pose
