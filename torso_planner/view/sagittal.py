"""The sagittal-plane panel of a view: the workspace of the load carried, the TCP on it, binding and clearance.

The valid set of a load case is ``torso_planner.workspace.workspace.Workspace(torso,
Load.carried(torso, payload_kg), tau_limits, margins)``; the page draws it from a grid of its
signed clearance (``GRID_STEP_M``; the region where it is > 0, its boundary where it is 0), for a
few payload levels: the payload at both ends of every phase. A frame shows the level at or above
the payload it carries (during a load transfer, the workspace of the larger end), and the binding
constraint and clearance of its TCP in the workspace of exactly the payload of its sample.
Coordinates: (x, z) [m] of the TCP from the q2 axis in the plane turned by q1.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from torso_planner.model.load import Load
from torso_planner.workspace import compiled
from torso_planner.workspace.boundaries import kinematic_arcs
from torso_planner.workspace.workspace import Workspace

from torso_planner.view.source import ViewSource

GRID_STEP_M = 0.01
"""Spacing of the clearance grid [m] (the boundary is interpolated between grid points)."""
MAX_LEVELS = 8
"""Most payload levels drawn (evenly chosen among the distinct ones beyond that)."""
PAD_M = 0.05
"""Margin of the grid around the kinematic workspace [m]."""


@dataclass(frozen=True)
class SagittalPanel:
    """What the sagittal panel draws.

    Attributes:
        xs: (n,) and zs: (m,) grid coordinates [m].
        levels_kg: (L,) payload levels [kg]; clearance_mm: (L, m, n) signed clearance [mm].
        arcs: the Table II boundary arcs, each (P, 2) points [m].
        level: (F,) index into ``levels_kg`` of each frame.
        binding: (F,) name of the binding constraint at each frame's TCP.
        clearance_m: (F,) signed clearance of each frame's TCP [m].
    """

    xs: np.ndarray
    zs: np.ndarray
    levels_kg: np.ndarray
    clearance_mm: np.ndarray
    arcs: tuple
    level: np.ndarray
    binding: np.ndarray
    clearance_m: np.ndarray


def payload_levels(src: ViewSource) -> np.ndarray:
    """(L,) sorted payload levels [kg]: the sidecar's phase loads at both ends, else the payload
    column at the first and last sample of every run of one phase."""
    if src.sidecar is not None:
        vals = [v for p in src.sidecar.loads() for v in (p.from_kg, p.to_kg)]
    else:
        ph = src.table.phase
        cut = np.flatnonzero(ph[1:] != ph[:-1])
        ends = np.unique(np.concatenate([[0, len(ph) - 1], cut, cut + 1]))
        vals = src.table.payload_kg[ends].tolist()
    vals = np.unique(np.asarray(vals + [float(src.table.payload_kg.max())], float))
    if len(vals) > MAX_LEVELS:
        vals = vals[np.unique(np.linspace(0, len(vals) - 1, MAX_LEVELS).round().astype(int))]
    return vals


def _workspace(src: ViewSource, payload_kg: float) -> Workspace:
    return Workspace(src.torso, Load.carried(src.torso, payload_kg), src.tau_limits_nm, src.margins)


def sagittal_panel(src: ViewSource, idx: np.ndarray) -> SagittalPanel:
    """The panel for the frames at rows ``idx`` (F,) of ``src.table``."""
    arcs = tuple(a.sample(120) for a in kinematic_arcs(src.torso))
    pts = np.concatenate(arcs)
    (x0, z0), (x1, z1) = pts.min(axis=0) - PAD_M, pts.max(axis=0) + PAD_M
    xs = np.arange(x0, x1 + GRID_STEP_M / 2, GRID_STEP_M)
    zs = np.arange(z0, z1 + GRID_STEP_M / 2, GRID_STEP_M)
    gx, gz = np.meshgrid(xs, zs)
    grid = np.column_stack([gx.ravel(), gz.ravel()])
    levels = payload_levels(src)
    with compiled.numpy_unless_loaded():     # a one-off grid: milliseconds in numpy
        clear = np.stack([_workspace(src, m).clearance(grid).reshape(gx.shape) for m in levels])
    clear_mm = np.clip(np.round(clear * 1000.0), -999.0, 999.0)
    pay = src.table.payload_kg[idx]
    level = np.minimum(np.searchsorted(levels, pay - 1e-9), len(levels) - 1)
    tcp = src.table.tcp[idx]
    binding = np.empty(len(idx), dtype=object)
    clearance = np.empty(len(idx))
    with compiled.numpy_unless_loaded():
        for m in np.unique(pay):
            rows = np.flatnonzero(pay == m)
            ws = _workspace(src, float(m))
            binding[rows] = ws.binding(tcp[rows])
            clearance[rows] = ws.clearance(tcp[rows])
    return SagittalPanel(xs=xs, zs=zs, levels_kg=levels, clearance_mm=clear_mm, arcs=arcs, level=level,
                         binding=binding, clearance_m=clearance)
