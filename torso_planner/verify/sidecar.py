"""The JSON sidecar written next to a trajectory CSV by ``torso lift``, read back with validation.

The sidecar (``trajectory.json``) records the task a trajectory was planned for. ``torso check``
uses it to know what to hold the file to: the robot (its name or file, and the full robot
description it was planned with, ``robot``: the table of a robot file), the torque and
acceleration limits of the task, the payload of each phase, the phase sequence, the number of rows and the status of the
run that wrote it. Every field it uses is validated here; a sidecar that is not a JSON object or
holds a wrong-typed field is unreadable (``TrajectoryFileError``), never silently skipped.

Sidecars written since the robustness record hold every resolved number: the task's torque-rate
limit as a number or null, and ``robustness`` (payload tolerance and interval [kg], force margin
[N], headroom [N m], torque-rate limit [N m/s] the retiming applied). Older sidecars with
``"torque_rate_limit_nm_s": "default"`` are resolved by the rule of ``LiftTask.torque_rate_nm_s``.
The ``robustness`` record is for readers: the check holds the file to the numbers its task and
``margins`` give (``_robustness``, ``_torque_rate``), whatever the record says.

The recorded scene table is compared with a scene (``scene_difference``) and with its own
``[family]`` record (``family_gap``) here too.
"""
from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

from torso_planner.errors import TrajectoryFileError
from torso_planner.errors import TorsoError
from torso_planner.model.reach import ReachModel
from torso_planner.world import Scene
from torso_planner.world.families import replay
from torso_planner.model.robot_file import torso_from_dict
from torso_planner.retime.robust import default_torque_rate_nm_s
from torso_planner.retime.robust import DEFAULT_PAYLOAD_TOLERANCE, Robustness
from torso_planner.errors import InvalidInputError
from torso_planner.verify.phase_loads import lift_phase_loads, phase_loads_of_records

MOVES_KIND = "moves"
"""``task.kind`` of a general task (a list of moves, ``torso_planner.tasks.moves``); its sidecar records
the payload of every phase (``phase_loads``: ``PhaseLoad.as_dict`` records) instead of one payload."""

LIFT_PHASES = ("approach", "grasp", "lift")
"""The phases of a lift, in order; ``approach`` carries no payload, ``grasp`` and ``lift`` the task's."""
PICK_PHASES = ("approach", "grasp", "lift-off", "lift")
"""The phases of a lift in a scene without a place target."""
PLACE_PHASES = PICK_PHASES + ("carry", "set-down", "release", "return")
"""The phases of a pick and place in a scene; ``approach`` and ``return`` carry no payload."""


def phases_of(scene, place) -> tuple[str, ...]:
    """The phase sequence of a task with this scene (None: the empty world) and place target."""
    if scene is None:
        return LIFT_PHASES
    return PICK_PHASES if place is None else PLACE_PHASES


@dataclass(frozen=True)
class Sidecar:
    """What a sidecar says about its trajectory.

    In a scene (``task.scene``) the sidecar also records the full scene table it was planned in
    (``scene``, like ``robot``), the place target and the payload hold of each held motion phase
    (``holds``); the phases then follow from the task (``phases_of``), not from a free list.

    Attributes:
        path: the sidecar file.
        status: the status of the run that wrote it ("ok" for a verified trajectory).
        torso: the task's robot: a shipped name or a robot file path (str), or a ``Torso`` when the
            task carried its own description.
        robot: the full robot description recorded by the run (``Torso``), or None (older sidecars).
        payload_kg: the task's payload [kg].
        tau_limits_nm: ((tau2_lo, tau2_hi), (tau3_lo, tau3_hi)) the task was planned with [N m].
        accel_limit_rad_s2: the task's joint acceleration limit [rad/s^2] or None.
        rows: the number of CSV rows it wrote, or None if it records none.
        duration_s: the trajectory's duration [s] as recorded (rounded to 0.1 ms), or None.
        phases: the phase names in order.
        robust: the task's robustness: a ``torso_planner.retime.robust.Robustness`` for its payload-carrying
            phases, or None for a nominal (not robust) task.
        scene_ref: the task's scene as the task names it: a shipped name or file path (str), a
            ``torso_planner.world.Scene`` (the task carried a table), or None (the empty world).
        scene: the scene table recorded by the run (``torso_planner.world.Scene``) or None.
        place: the task's place target or None.
        holds: {phase: payload hold record} of the held motion phases, or None.
        reach: the task's own reach model (``ReachModel``) or None (the robot's).
    """

    path: Path
    status: str
    torso: object
    payload_kg: float
    tau_limits_nm: tuple[tuple[float, float], tuple[float, float]]
    accel_limit_rad_s2: float | None
    rows: int | None
    duration_s: float | None
    phases: tuple[str, ...] = LIFT_PHASES
    robust: object = None
    torque_rate_limit_nm_s: float | None = None
    robot: object = None
    scene_ref: object = None
    scene: object = None
    place: str | None = None
    holds: dict | None = None
    reach: object = None
    moves: bool = False
    phase_loads: tuple = ()

    def loads(self, tolerance_kg: float = 0.0) -> tuple:
        """The ``PhaseLoad`` of every phase: a general task's records, else the lift's phases carrying
        ``payload_kg`` with ``tolerance_kg``."""
        return self.phase_loads if self.moves else lift_phase_loads(self.phases, self.payload_kg, tolerance_kg)

    def phase_payload_kg(self, phase: str) -> float | None:
        """The payload the task carries in ``phase`` [kg] (None for a phase the task does not have; the
        larger end of a load transfer)."""
        by = {p.name: p for p in self.loads()}
        return None if phase not in by else by[phase].hi_kg


def sidecar_path(csv_path) -> Path:
    return Path(csv_path).with_suffix(".json")


def _number(d: dict, key: str, where: str, path: Path, *, optional: bool = False, lo: float | None = None,
            positive: bool = False):
    v = d.get(key)
    if v is None and optional:
        return None
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise TrajectoryFileError(path, f"{where}{key} must be a finite number, got {json.dumps(v)[:60]}")
    if lo is not None and v < lo:
        raise TrajectoryFileError(path, f"{where}{key} must be >= {lo:g}, got {v:g}")
    if positive and v <= 0:
        raise TrajectoryFileError(path, f"{where}{key} must be > 0, got {v:g}")
    return float(v)


def load_sidecar_json(csv_path) -> tuple[dict | None, Path]:
    """(the JSON object of the sidecar next to ``csv_path``, or None when there is none; its path);
    ``TrajectoryFileError`` when it is not readable JSON or not an object."""
    path = sidecar_path(csv_path)
    if not path.is_file():
        return None, path
    try:
        d = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, ValueError, RecursionError) as exc:
        raise TrajectoryFileError(path, f"sidecar is not readable JSON: {exc}") from None
    if not isinstance(d, dict):
        raise TrajectoryFileError(path, f"sidecar must be a JSON object, got a {type(d).__name__}")
    return d, path


def read_sidecar(csv_path) -> Sidecar | None:
    """The validated sidecar next to ``csv_path`` (same name, ``.json``), or None if there is none."""
    d, path = load_sidecar_json(csv_path)
    if d is None:
        return None
    task = d.get("task")
    if not isinstance(task, dict):
        raise TrajectoryFileError(path, f"sidecar 'task' must be an object, got {json.dumps(task)[:60]}")
    moves = task.get("kind") == MOVES_KIND
    loads = _phase_loads(d, path) if moves else ()
    payload = max(p.hi_kg for p in loads) if moves else _number(task, "payload_kg", "task.", path, lo=0.0)
    accel = _number(task, "accel_limit_rad_s2", "task.", path, optional=True, positive=True)
    torso = task.get("torso", "justin")
    if isinstance(torso, dict):
        torso = _robot_table(torso, path, "task.torso")
    elif not isinstance(torso, str) or not torso.strip():
        raise TrajectoryFileError(path, f"task.torso must be a robot name, a robot file or a robot table, "
                                        f"got {json.dumps(torso)[:60]}")
    robot = None if d.get("robot") is None else _robot_table(d["robot"], path, "robot")
    lims = d.get("tau_limits_nm")
    try:
        pairs = tuple((float(a), float(b)) for a, b in lims)
        ok = (len(pairs) == 2 and all(not isinstance(v, bool) for pr in lims for v in pr)
              and all(math.isfinite(v) for pr in pairs for v in pr) and all(a < 0.0 < b for a, b in pairs))
    except (TypeError, ValueError):
        ok = False
    if not ok:
        raise TrajectoryFileError(path, "tau_limits_nm must be [[tau2_lo, tau2_hi], [tau3_lo, tau3_hi]] with "
                                        f"lo < 0 < hi [N m], got {json.dumps(lims)[:80]}")
    summary = d.get("summary")
    if not isinstance(summary, dict) or not isinstance(summary.get("status"), str):
        raise TrajectoryFileError(path, "sidecar 'summary' must be an object with a 'status' string")
    dur = _number(summary, "duration_s", "summary.", path, optional=True, lo=0.0)
    rows = None
    csv_info = d.get("csv")
    if csv_info is not None:
        if not isinstance(csv_info, dict):
            raise TrajectoryFileError(path, "sidecar 'csv' must be an object")
        r = csv_info.get("rows")
        if isinstance(r, bool) or not isinstance(r, int) or r < 0:
            raise TrajectoryFileError(path, f"csv.rows must be an integer >= 0, got {json.dumps(r)[:60]}")
        rows = r
    scene_ref, scene, place, holds = _scene(d, task, path, moves)
    robust = _robustness(d, task, payload, path, max((p.tolerance_kg for p in loads), default=None))
    return Sidecar(path=path, status=summary["status"], torso=torso, payload_kg=payload, tau_limits_nm=pairs,
                   accel_limit_rad_s2=accel, rows=rows, duration_s=dur, robust=robust,
                   torque_rate_limit_nm_s=_torque_rate(task, d.get("margins"), path), robot=robot,
                   phases=tuple(p.name for p in loads) if moves else phases_of(scene_ref, place), scene_ref=scene_ref,
                   scene=scene, place=place, holds=holds, reach=_reach(task, path), moves=moves, phase_loads=loads)


def _phase_loads(d: dict, path: Path) -> tuple:
    """The ``PhaseLoad`` records of a general task's sidecar (``phase_loads``)."""
    try:
        return phase_loads_of_records(d.get("phase_loads"), "phase_loads")
    except InvalidInputError as exc:
        raise TrajectoryFileError(path, str(exc)) from None


def _reach(task: dict, path: Path):
    r = task.get("reach")
    if r is None:
        return None
    try:
        return ReachModel.from_dict(r)
    except (TorsoError, TypeError, AttributeError) as exc:
        raise TrajectoryFileError(path, f"task.reach: {exc}") from None


def _scene_table(table, path: Path, key: str):
    if not isinstance(table, dict):
        raise TrajectoryFileError(path, f"{key} must be a scene table, got {json.dumps(table)[:60]}")
    try:
        return Scene.from_dict(table)
    except TorsoError as exc:
        raise TrajectoryFileError(path, f"{key}: {exc}") from None


def _scene(d: dict, task: dict, path: Path, moves: bool = False):
    """(scene reference, recorded scene, place, holds) of the sidecar; all None for the empty world (a
    general task's moves hold the payload at the robot's carry offset: it records no holds)."""
    ref = task.get("scene")
    place = task.get("place")
    if place is not None and (not isinstance(place, str) or not place):
        raise TrajectoryFileError(path, f"task.place must be a place target name or null, got {json.dumps(place)[:60]}")
    if ref is None:
        if place is not None:
            raise TrajectoryFileError(path, "task.place needs a task.scene")
        if d.get("scene") is not None:
            raise TrajectoryFileError(path, "the sidecar records a scene but its task has none")
        return None, None, None, None
    if isinstance(ref, dict):
        ref = _scene_table(ref, path, "task.scene")
    elif not isinstance(ref, str) or not ref.strip():
        raise TrajectoryFileError(path, f"task.scene must be a scene name, a scene file or a scene table, "
                                        f"got {json.dumps(ref)[:60]}")
    if d.get("scene") is None:
        raise TrajectoryFileError(path, "the task names a scene but the sidecar records no 'scene' table")
    scene = _scene_table(d["scene"], path, "scene")
    if moves:
        if place is not None:
            raise TrajectoryFileError(path, "task.place is not a field of a task of moves")
        return ref, scene, None, None
    holds = d.get("holds")
    if not isinstance(holds, dict):
        raise TrajectoryFileError(path, f"sidecar 'holds' must be an object (payload hold per phase), got "
                                        f"{json.dumps(holds)[:60]}")
    return ref, scene, place, holds


def _robot_table(table, path: Path, key: str):
    """A robot description recorded in the sidecar (the table of a robot file) -> ``Torso``."""
    try:
        return torso_from_dict(table, key)
    except TorsoError as exc:
        raise TrajectoryFileError(path, f"{exc}") from None


def _torque_rate(task: dict, d_margins, path: Path) -> float | None:
    """The task's torque-rate bound [N m/s]: a number, null (none) or "default" (resolved by the
    rule of robust tasks, ``retime.robust.default_torque_rate_nm_s``, from the task's robust flag and
    the recorded torque margin)."""
    v = task.get("torque_rate_limit_nm_s")
    if v == "default":                       # as LiftTask.torque_rate_nm_s resolves it
        robust = task.get("robust", False)
        margins = d_margins if isinstance(d_margins, dict) else {}
        tau_margin = margins.get("tau_margin_nm")
        if not isinstance(robust, bool) or isinstance(tau_margin, bool) or not isinstance(tau_margin, (int, float)):
            raise TrajectoryFileError(path, "task: torque_rate_limit_nm_s is 'default' but the task's robust flag or "
                                            "the sidecar's margins.tau_margin_nm is missing, so its value is unknown")
        return default_torque_rate_nm_s(robust, float(tau_margin))
    return _number(task, "torque_rate_limit_nm_s", "task.", path, optional=True, positive=True)


def _robustness(d: dict, task: dict, payload: float, path: Path, tolerance_kg: float | None = None):
    """The task's robustness (sidecars of nominal tasks, or written before robust retiming: None);
    ``tolerance_kg``: a general task's largest phase tolerance (its task has no single one)."""
    robust = task.get("robust", False)
    if not isinstance(robust, bool):
        raise TrajectoryFileError(path, f"task.robust must be true or false, got {json.dumps(robust)[:60]}")
    if not robust:
        return None
    tol = tolerance_kg if tolerance_kg is not None else \
        _number(task, "payload_tolerance_kg", "task.", path, optional=True, lo=0.0)
    tol = DEFAULT_PAYLOAD_TOLERANCE * payload if tol is None else tol
    margins = d.get("margins")
    if not isinstance(margins, dict):
        raise TrajectoryFileError(path, "sidecar 'margins' must be an object for a robust task")
    f = _number(margins, "force_margin_n", "margins.", path, lo=0.0)
    h = _number(margins, "tau_margin_nm", "margins.", path, lo=0.0)
    return Robustness(max(0.0, payload - tol), payload + tol, f, h)


def scene_difference(recorded, scene) -> str | None:
    """None when two scenes hold the same solids, object and place targets; else what differs, naming
    the solid (or the object or target)."""
    a = {s.name: s for s in recorded.solids}
    b = {s.name: s for s in scene.solids}
    for name in b:
        if name not in a:
            return f"solid {name!r} is missing"
    for name in a:
        if name not in b:
            return f"there is a solid {name!r} that scene {scene.name!r} does not have"
        if a[name] != b[name]:
            return f"solid {name!r} is {a[name]!r}, not {b[name]!r}"
    if recorded.object != scene.object:
        return f"the object is {recorded.object!r}, not {scene.object!r}"
    if recorded.places != scene.places:
        return f"the place targets are {recorded.places!r}, not {scene.places!r}"
    return None


def family_gap(scene: Scene) -> str | None:
    """None when ``scene`` holds every solid its ``[family]`` record implies (or has no record); else the
    first solid it lacks (or holds changed)."""
    if not scene.family:
        return None
    have = {s.name: s for s in scene.solids}
    for s in replay(scene).solids:
        if have.get(s.name) != s:
            return (f"scene {scene.name!r} lacks solid {s.name!r} that its [family] record ({scene.family['name']}, "
                    f"seed {scene.family['seed']}) implies" + ("" if s.name not in have else f" (it holds {have[s.name]!r})"))
    return None
