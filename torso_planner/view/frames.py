"""The animation frames of a view: which samples of the file are shown and the robot's solids at each.

The file is sampled at 1 kHz; the page animates a subset (``FRAME_RATE_HZ``): frame k shows the
file's sample nearest t0 + k / rate, so every number shown at a frame is a number of the file.
The robot's solids are those of ``torso_planner.world.robot_model.RobotCollisionModel``: capsules
l2 (hip-elbow) and l3 (elbow-TCP), the chest box and, while the hands hold it, the payload box; in
a scene task the hands hold the scene's object (its box, at the recorded hold of each phase), in
any other task the robot file's payload box at the default hold while the payload column is > 0.
Positions are in the base frame [m] (origin on the floor on the q1 axis, z up).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from torso_planner.errors import TorsoError, TrajectoryFileError
from torso_planner.verify.phase_context import move_contexts, phase_contexts
from torso_planner.world.robot_model import RobotCollisionModel

from torso_planner.view.source import ViewSource

FRAME_RATE_HZ = 50.0
"""Frames per second of trajectory time the page animates (the file's samples nearest those times)."""

OBJECT_NONE, OBJECT_AT_START, OBJECT_HELD, OBJECT_AT_TARGET = -1, 0, 1, 2
"""Where a scene's object is at a frame: no object, standing where it starts, in the hands, placed."""


def frame_indices(t_s: np.ndarray, rate_hz: float = FRAME_RATE_HZ, extra=()) -> np.ndarray:
    """(F,) sorted unique row indices of ``t_s`` (K,) [s] nearest the times t0 + k / rate_hz, plus the
    last row and the rows ``extra`` (so that a frame shows exactly those samples)."""
    t = np.asarray(t_s, float)
    n = max(1, int(np.floor((t[-1] - t[0]) * rate_hz)) + 1)
    want = t[0] + np.arange(n) / rate_hz
    right = np.clip(np.searchsorted(t, want), 1, len(t) - 1) if len(t) > 1 else np.zeros(n, int)
    left = np.maximum(right - 1, 0)
    near = np.where(np.abs(t[left] - want) <= np.abs(t[right] - want), left, right)
    return np.unique(np.concatenate([near, [len(t) - 1], np.asarray(extra, int)]))


@dataclass(frozen=True)
class RobotFrames:
    """The robot's solids at F frames [m, rad].

    Attributes:
        hip: (3,) the q2 axis point; elbow, tcp, chest: (F, 3); yaw_rad: (F,) q1.
        link_radii_m: (2,) l2, l3; chest_half_m, payload_half_m: (3,) half sizes (forward, lateral, up).
        payload: (F, 3) held payload box centres, NaN rows where nothing is held.
        object_at: (F,) ``OBJECT_*``: where the scene's object stands at each frame.
    """

    hip: np.ndarray
    elbow: np.ndarray
    tcp: np.ndarray
    chest: np.ndarray
    yaw_rad: np.ndarray
    link_radii_m: np.ndarray
    chest_half_m: np.ndarray
    payload_half_m: np.ndarray
    payload: np.ndarray
    object_at: np.ndarray


def _holds(src: ViewSource, model: RobotCollisionModel) -> tuple[RobotCollisionModel, dict | None]:
    """(model, {phase: PayloadHold or None}) of a task in a scene; (model, None) elsewhere (the
    payload column decides, at the default hold)."""
    side, scene = src.sidecar, src.scene
    if side is None or scene is None:
        return model, None
    try:
        if side.moves:
            ctx = move_contexts(scene, model, side.loads())
        elif scene.object is not None:
            model = model.holding_object(scene.object)
            ctx = phase_contexts(scene, model, side.phases, side.holds or {}, side.place)
        else:
            return model, None
    except TorsoError as exc:
        raise TrajectoryFileError(side.path, f"holds / scene: {exc}") from None
    return model, {name: c.hold for name, c in ctx.items()}


def robot_frames(src: ViewSource, idx: np.ndarray) -> RobotFrames:
    """The robot's solids at the rows ``idx`` (F,) of ``src.table``."""
    reach = src.sidecar.reach if src.sidecar is not None else None
    model, holds = _holds(src, RobotCollisionModel.default(src.torso, reach))
    tab = src.table
    q = tab.q[idx, :3]
    phases = tab.phase[idx]
    base = model.parts(q)
    payload = np.full((len(idx), 3), np.nan)
    held = np.zeros(len(idx), bool)
    groups, default = {}, model.hold()
    for k, ph in enumerate(phases):
        if holds is not None and ph in holds:
            hold = holds[ph]
        else:
            hold = default if tab.payload_kg[idx[k]] > 0.0 else None
        if hold is not None:
            groups.setdefault(id(hold), (hold, []))[1].append(k)
    for hold, rows in groups.values():
        rows = np.asarray(rows)
        payload[rows] = model.parts(q[rows], held=True, payload_offset_m=hold).payload_centre
        held[rows] = True
    return RobotFrames(hip=base.hip[0], elbow=base.elbow, tcp=base.tcp, chest=base.chest_centre, yaw_rad=base.yaw_rad,
                       link_radii_m=base.link_radii_m, chest_half_m=base.chest_half_m,
                       payload_half_m=np.asarray(model.geometry.payload_half_extents_m, float), payload=payload,
                       object_at=_object_at(src, phases, held))


def _object_at(src: ViewSource, phases: np.ndarray, held: np.ndarray) -> np.ndarray:
    """(F,) where the scene's object stands: in the hands while held; placed in the phase after it
    was released (``return``); where it starts otherwise. A general task's object stays put."""
    if src.scene is None or src.scene.object is None:
        return np.full(len(phases), OBJECT_NONE)
    if src.sidecar is not None and src.sidecar.moves:
        return np.full(len(phases), OBJECT_AT_START)
    out = np.where(held, OBJECT_HELD, OBJECT_AT_START)
    placed = src.sidecar is not None and src.sidecar.place is not None
    return np.where(placed & (phases == "return"), OBJECT_AT_TARGET, out)
