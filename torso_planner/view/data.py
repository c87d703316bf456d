"""The JSON a view page carries: frames, the robot and scene solids, paths, workspace grids and curves.

Lengths in m (rounded to 0.1 mm for drawing), angles in rad, torques in N m, times in s. The
numbers a frame shows (``frames``: t, payload, tau2, tau3, x, z, q) are the file's values at that
frame's sample, unrounded. The keys are those ``torso_planner.view.script`` reads.
"""
from __future__ import annotations

import math

import numpy as np

from torso_planner.verify.table import TrajectoryTable

from torso_planner.view.frames import RobotFrames, frame_indices, robot_frames
from torso_planner.view.sagittal import SagittalPanel, sagittal_panel
from torso_planner.view.series import envelope, series_data
from torso_planner.view.source import ViewSource

PHASE_COLORS = ("#1f77b4", "#ff7f0e", "#2ca02c", "#9467bd", "#8c564b", "#e377c2", "#17becf", "#bcbd22",
                "#7f7f7f", "#d62728")
"""Colour of each phase's path, by the phase's first occurrence."""


def _r(a, digits: int = 4) -> list:
    """A rounded array as (nested) lists, NaN rows as None."""
    a = np.round(np.asarray(a, float), digits)
    if a.ndim == 2:
        return [None if np.isnan(row).any() else row.tolist() for row in a]
    return a.tolist()


def _runs(phase: np.ndarray) -> list[tuple[str, int, int]]:
    """(name, first, stop) of each run of one phase in ``phase`` (F,); ``stop`` includes the next
    run's first element so that the drawn paths join."""
    starts = np.concatenate([[0], np.flatnonzero(phase[1:] != phase[:-1]) + 1])
    stops = np.concatenate([starts[1:] + 1, [len(phase)]])
    return [(str(phase[a]), int(a), int(b)) for a, b in zip(starts, stops)]


def _scene(src: ViewSource, rf: RobotFrames) -> dict:
    """The scene's solids, object, place target and the drawn bounds [x0, x1, y0, y1, z_top] [m]."""
    sc = src.scene
    pts = [rf.tcp, rf.elbow, rf.hip[None, :], rf.chest]
    boxes, cylinders, obj, target = [], [], None, None
    if sc is not None:
        for s in sc.solids:
            c = np.asarray(s.centre_m, float)
            if s.kind == "box":
                h = 0.5 * np.asarray(s.size_m, float)
                boxes.append({"name": s.name, "c": _r(c), "h": _r(h), "yaw": math.radians(s.yaw_deg)})
                pts.append(np.vstack([np.append(s.corners_xy(), [[z]] * 4, axis=1) for z in s.z_range_m]))
            else:
                cylinders.append({"name": s.name, "c": _r(c), "r": s.radius_m, "hh": 0.5 * s.height_m})
                pts.append(c[None, :] + np.array([[-s.radius_m, -s.radius_m, -0.5 * s.height_m],
                                                  [s.radius_m, s.radius_m, 0.5 * s.height_m]]))
        if sc.object is not None:
            o = sc.object
            obj = {"c": _r(o.centre_m), "h": _r(0.5 * np.asarray(o.size_m)), "yaw": math.radians(o.yaw_deg)}
            pts.append(np.asarray([o.centre_m]))
            if src.sidecar is not None and src.sidecar.place is not None:
                target = _r(sc.place(src.sidecar.place).centre_m)
                pts.append(np.asarray([target]))
    p = np.vstack(pts)
    lo, hi = p.min(axis=0) - 0.35, p.max(axis=0) + 0.35
    bounds = [float(lo[0]), float(hi[0]), float(lo[1]), float(hi[1]), float(max(hi[2], 1.6))]
    return {"boxes": boxes, "cylinders": cylinders, "object": obj, "target": target, "bounds": _r(bounds, 3)}


def _frames(src: ViewSource, idx: np.ndarray, rf: RobotFrames, sag: SagittalPanel, phases, bindings) -> dict:
    tab = src.table
    ph = {name: n for n, name in enumerate(phases)}
    bi = {name: n for n, name in enumerate(bindings)}
    return {"t": tab.t_s[idx].tolist(), "row": idx.tolist(), "phase": [ph[str(p)] for p in tab.phase[idx]],
            "payload": tab.payload_kg[idx].tolist(), "tau2": tab.tau[idx, 0].tolist(), "tau3": tab.tau[idx, 1].tolist(),
            "x": tab.tcp[idx, 0].tolist(), "z": tab.tcp[idx, 1].tolist(), "q": tab.q[idx, :3].tolist(),
            "level": sag.level.tolist(), "binding": [bi[b] for b in sag.binding],
            "clearance_mm": np.round(sag.clearance_m * 1000.0, 1).tolist(), "object_at": rf.object_at.tolist()}


def _executed(ex: TrajectoryTable, hip_height_m: float) -> dict:
    """The executed file's TCP path (3-D and sagittal) and applied torques."""
    keep = envelope(ex.tcp[:, 0], 1500)
    x, z, q1 = ex.tcp[keep, 0], ex.tcp[keep, 1], ex.q[keep, 0]
    out = {"tcp3d": {"x": _r(x * np.cos(q1)), "y": _r(x * np.sin(q1)), "z": _r(z + hip_height_m)},
           "xz": {"x": _r(x), "z": _r(z)}}
    for j, name in enumerate(("tau2", "tau3")):
        k = envelope(ex.tau[:, j])
        out[name] = {"t": _r(ex.t_s[k]), "v": _r(ex.tau[k, j], 2)}
    return out


def view_data(src: ViewSource, extra_rows=(), executed: TrajectoryTable | None = None) -> dict:
    """The page's JSON for ``src`` (``extra_rows``: samples that must be frames, e.g. the smallest
    torque margin; ``executed``: an executed trajectory drawn beside the plan)."""
    idx = frame_indices(src.table.t_s, extra=extra_rows)
    rf = robot_frames(src, idx)
    sag = sagittal_panel(src, idx)
    phases = src.phase_names
    bindings = sorted({str(b) for b in sag.binding})
    colors = {name: PHASE_COLORS[n % len(PHASE_COLORS)] for n, name in enumerate(phases)}
    runs = _runs(src.table.phase[idx])
    hip_z = float(rf.hip[2])
    data = {
        "frames": _frames(src, idx, rf, sag, phases, bindings), "phases": list(phases), "binding_names": bindings,
        "robot": {"hip": _r(rf.hip), "elbow": _r(rf.elbow), "tcp": _r(rf.tcp), "chest": _r(rf.chest),
                  "yaw": _r(rf.yaw_rad, 5), "payload": _r(rf.payload), "radii": _r(rf.link_radii_m),
                  "chest_half": _r(rf.chest_half_m), "payload_half": _r(rf.payload_half_m)},
        "scene": _scene(src, rf),
        "path3d": [{"name": n, "color": colors[n], "x": _r(rf.tcp[a:b, 0]), "y": _r(rf.tcp[a:b, 1]),
                    "z": _r(rf.tcp[a:b, 2])} for n, a, b in runs],
        "sag": {"xs": _r(sag.xs), "zs": _r(sag.zs), "levels": [float(v) for v in sag.levels_kg],
                "clear": sag.clearance_mm.astype(int).tolist(),
                "arcs": {"x": sum((_r(a[:, 0]) + [None] for a in sag.arcs), []),
                         "z": sum((_r(a[:, 1]) + [None] for a in sag.arcs), [])},
                "path": [{"name": n, "color": colors[n], "x": _r(src.table.tcp[idx[a:b], 0]),
                          "z": _r(src.table.tcp[idx[a:b], 1])} for n, a, b in runs]},
        "series": series_data(src),
        "executed": None if executed is None else _executed(executed, hip_z),
    }
    return data
