"""A general task as data: ``Move`` (the TCP from a start to a goal pose with one payload) and ``Task``
(an ordered list of moves in a scene, with the robot, margins, robustness and retiming settings).

A pose is (x, z[, q1]): the TCP in the sagittal plane relative to the hip axis [m] and the torso's
turn about the vertical q1 [deg] (default: the previous move's goal q1, else 0). A move's start may
be left out after the first: it is the previous move's goal. Where two moves carry different
payloads, the task dwells at rest for ``transfer_dwell_s`` while the load moves over
(``torso_planner.tasks.load_transfer``): a hand-over, a pick from a shelf, a stow.

Task files are TOML (or JSON) tables of the ``Task`` fields with ``[[moves]]`` entries::

    scene = "place-shelf"          # optional: a shipped scene, a scene file or a table
    payload_tolerance_kg = 0.5     # optional; default 10 % of each move's payload
    [[moves]]
    start = [0.35, 0.55]           # x, z [m] (q1 [deg] optional third)
    goal = [0.5, 0.3, 30]
    payload_kg = 0
    [[moves]]
    goal = [0.35, 0.55]
    payload_kg = 8

Building a task is separate from solving it (``torso_planner.tasks.plan_moves.plan_task``).
"""
from __future__ import annotations

import json
import math
import tomllib
from dataclasses import dataclass, fields, replace
from pathlib import Path

from torso_planner.errors import InvalidInputError, TaskFileError
from torso_planner.model.margins import Margins
from torso_planner.model.robot_file import torso_to_dict
from torso_planner.model.torso import Torso
from torso_planner.retime.robust import Robustness
from torso_planner.tasks.task_settings import MAX_DWELL_S, MIN_DWELL_S, TaskSettings, check_settings
from torso_planner.validate import number, text
from torso_planner.verify.check_basis import MAX_PAYLOAD_KG
from torso_planner.world import Scene, load_scene

MAX_MOVES = 50
"""Most moves in one task (each is planned, retimed and verified; the file grows with them)."""
MAX_COORD_M = 10.0
"""Largest |x|, |z| of a pose accepted [m] (the torso reaches about 0.8 m)."""


def parse_pose(value, what: str) -> tuple[float, ...]:
    """A pose (x [m], z [m][, q1 [deg]]) from a sequence or a text "X,Z[,Q1_DEG]"; InvalidInputError else."""
    if isinstance(value, str):
        parts = [p.strip() for p in value.split(",")]
        try:
            value = [float(p) for p in parts]
        except ValueError:
            raise InvalidInputError(what, f"expected X,Z[,Q1_DEG] (numbers in m, m, deg), got {value!r}") from None
    if isinstance(value, (bytes, dict)) or not hasattr(value, "__len__") or len(value) not in (2, 3):
        raise InvalidInputError(what, f"expected (x, z) or (x, z, q1_deg), got {value!r}")
    x = number(value[0], f"{what}.x", lo=-MAX_COORD_M, hi=MAX_COORD_M, unit="m")
    z = number(value[1], f"{what}.z", lo=-MAX_COORD_M, hi=MAX_COORD_M, unit="m")
    if len(value) == 2:
        return (x, z)
    return (x, z, number(value[2], f"{what}.q1_deg", lo=-360.0, hi=360.0, unit="deg"))


@dataclass(frozen=True)
class Move:
    """One rest-to-rest move of the TCP carrying one payload.

    Attributes:
        goal: (x, z[, q1_deg]) [m, m, deg].
        start: the same, or None (the previous move's goal; the first move needs one).
        payload_kg: the payload held during the move [kg] (0: empty-handed).
        name: the phase name in the trajectory file (None: ``move-<i>``, 1-based).
    """

    goal: tuple
    start: tuple | None = None
    payload_kg: float = 0.0
    name: str | None = None

    def __post_init__(self):
        object.__setattr__(self, "goal", parse_pose(self.goal, "goal"))
        if self.start is not None:
            object.__setattr__(self, "start", parse_pose(self.start, "start"))
        object.__setattr__(self, "payload_kg", number(self.payload_kg, "payload_kg", lo=0.0, hi=MAX_PAYLOAD_KG,
                                                      unit="kg"))
        if self.name is not None:
            name = text(self.name, "name")
            if len(name) > 40 or name.startswith("transfer-") or "," in name:
                raise InvalidInputError("name", f"a move name has 1-40 characters, no comma and does not start "
                                                f"with 'transfer-', got {name!r}")

    def as_dict(self) -> dict:
        d = {"goal": list(self.goal), "payload_kg": self.payload_kg}
        if self.start is not None:
            d["start"] = list(self.start)
        if self.name is not None:
            d["name"] = self.name
        return d

    @classmethod
    def from_dict(cls, d, where: str = "move") -> "Move":
        if isinstance(d, Move):
            return d
        if not isinstance(d, dict):
            raise InvalidInputError(where, f"expected a table with goal, start, payload_kg, name, got {d!r}")
        extra = set(d) - {f.name for f in fields(cls)}
        if extra:
            raise InvalidInputError(where, f"unknown field(s) {', '.join(sorted(extra))}; known: goal, start, "
                                           "payload_kg, name")
        if "goal" not in d:
            raise InvalidInputError(where, "has no goal")
        return cls(**d)


@dataclass(frozen=True)
class Task(TaskSettings):
    """A list of moves and how they are planned, retimed and verified (units in the names).

    Attributes:
        moves: the ``Move`` s in order (tables are accepted).
        scene: None (the empty world: the floor only), a shipped scene name, a scene file or a table
            (a ``Scene`` too); its solids, its object where it stands and the floor are obstacles.
        torso: a shipped robot name, a robot file or a ``Torso`` (a table in a task file).
        margins: "default", "none" or a ``Margins`` (table).
        robust: retime for the payload interval, the force margin and the headroom (``LiftTask``'s).
        payload_tolerance_kg: +- this around every non-zero payload [kg] (None: 10 % of each).
        torque_rate_limit_nm_s: bound on |d tau/dt| [N m/s] everywhere, the load transfers included;
            "default": the robust tasks' default; None: none.
        transfer_dwell_s: the dwell at rest where the payload changes between two moves [s].
        planner, seed, time_limit_s, allow_direct, objective: per move, as ``torso lift``.
        tau_limit_nm, accel_limit_rad_s2, gridpoints, retime_method: as ``LiftTask``.
    """

    moves: tuple = ()
    scene: object = None
    torso: str | Torso = "justin"
    margins: str | Margins = "default"
    robust: bool = True
    payload_tolerance_kg: float | None = None
    torque_rate_limit_nm_s: float | str | None = "default"
    transfer_dwell_s: float = 0.5
    planner: str = "RRTConnect"
    seed: int = 0
    time_limit_s: float = 1.0
    allow_direct: bool = True
    objective: str | None = None
    tau_limit_nm: float | None = None
    accel_limit_rad_s2: float | None = None
    gridpoints: int = 200
    retime_method: str = "optimal"

    def __post_init__(self):
        set_ = lambda name, v: object.__setattr__(self, name, v)  # noqa: E731
        if isinstance(self.moves, (str, bytes, dict)) or not hasattr(self.moves, "__iter__"):
            raise InvalidInputError("moves", f"expected a list of moves, got {self.moves!r}")
        moves = tuple(Move.from_dict(m, f"moves[{i}]") for i, m in enumerate(self.moves))
        if not 1 <= len(moves) <= MAX_MOVES:
            raise InvalidInputError("moves", f"expected 1 to {MAX_MOVES} moves, got {len(moves)}")
        if moves[0].start is None:
            raise InvalidInputError("moves[0].start", "the first move needs a start pose")
        names = [n for n in self.phase_names_of(moves) if not n.startswith("transfer-")]
        if len(set(names)) != len(names):
            raise InvalidInputError("moves", f"move names must be unique, got {', '.join(names)}")
        set_("moves", moves)
        check_settings(self)
        set_("transfer_dwell_s", number(self.transfer_dwell_s, "transfer_dwell_s", lo=MIN_DWELL_S, hi=MAX_DWELL_S,
                                        unit="s"))
        self.robot()                                  # a bad robot name or file fails here, by name
        set_("_scene", _resolve_scene(self.scene))
        if isinstance(self.scene, dict):
            set_("scene", self._scene)

    # ------------------------------------------------------------ derived
    @staticmethod
    def phase_names_of(moves) -> list[str]:
        """The trajectory's phase names: each move's, a ``transfer-<i>`` dwell before move i where the
        payload changes."""
        out = []
        for i, m in enumerate(moves):
            if i > 0 and m.payload_kg != moves[i - 1].payload_kg:
                out.append(f"transfer-{i + 1}")
            out.append(m.name or f"move-{i + 1}")
        return out

    @property
    def phase_names(self) -> tuple[str, ...]:
        return tuple(self.phase_names_of(self.moves))

    def scene_obj(self) -> Scene:
        """The task's scene (the empty world: a scene without solids)."""
        return self._scene

    def robustness(self, payload_kg: float) -> Robustness:
        """What a move carrying ``payload_kg`` must tolerate."""
        return self.robustness_of(payload_kg)

    def to_dict(self) -> dict:
        d = {f.name: getattr(self, f.name) for f in fields(self)}
        d["moves"] = [m.as_dict() for m in self.moves]
        d["margins"] = self.margins if isinstance(self.margins, str) else self.margins.as_dict()
        if isinstance(self.torso, Torso):
            d["torso"] = torso_to_dict(self.torso)
        if isinstance(self.scene, Scene):
            d["scene"] = self.scene.as_dict()
        return d

    @classmethod
    def from_dict(cls, d: dict) -> "Task":
        if not isinstance(d, dict):
            raise InvalidInputError("task", f"expected a table of Task fields, got {type(d).__name__}")
        d = {k: v for k, v in d.items() if k != "kind"}
        known = {f.name for f in fields(cls)}
        extra = set(d) - known
        if extra:
            raise InvalidInputError("task", f"unknown field(s) {', '.join(sorted(extra))}; known: "
                                            f"{', '.join(sorted(known))}")
        return cls(**d)

    def with_overrides(self, **kw) -> "Task":
        """A copy with the given fields replaced (None values ignored)."""
        return replace(self, **{k: v for k, v in kw.items() if v is not None})


EMPTY_WORLD = Scene(name="empty", description="the empty world: the floor only")
"""The scene of a task without one: no solids, no object; the floor is an obstacle as in every scene."""


def _resolve_scene(scene) -> Scene:
    if scene is None:
        return EMPTY_WORLD
    if isinstance(scene, Scene):
        return scene
    if isinstance(scene, dict):
        return Scene.from_dict(scene)
    if isinstance(scene, str):
        return load_scene(text(scene, "scene"))
    raise InvalidInputError("scene", f"expected a shipped scene name, a scene file or a scene table, got {scene!r}")


def read_task_table(path, what: str) -> dict:
    """The table of a TOML (``.toml``) or JSON task file -- a sidecar's ``task`` when it is one --;
    ``TaskFileError`` naming the file for anything unreadable or not a table (``what``: the fields expected)."""
    p = Path(path)
    try:
        raw = p.read_text(encoding="utf-8-sig")
    except UnicodeDecodeError:
        raise TaskFileError(p, "is not a text file (not UTF-8): expected a JSON or TOML task file") from None
    except OSError as exc:
        raise TaskFileError(p, f"cannot read task file: {exc}") from exc
    toml = p.suffix.lower() == ".toml"
    try:
        d = tomllib.loads(raw) if toml else json.loads(raw)
    except (ValueError, RecursionError) as exc:
        raise TaskFileError(p, f"not valid {'TOML' if toml else 'JSON'}: {exc}") from exc
    if isinstance(d, dict) and isinstance(d.get("task"), dict):
        d = d["task"]
    if not isinstance(d, dict):
        raise TaskFileError(p, f"expected a table of {what} fields")
    return d


def load_task_file(path) -> Task:
    """The ``Task`` of a TOML or JSON task file (a ``trajectory.json`` of ``torso plan`` works too: its
    ``task``); ``TaskFileError`` naming the file for unreadable input, ``InvalidInputError`` for bad fields."""
    d = read_task_table(path, "Task")
    if "moves" not in d:
        raise TaskFileError(Path(path), "expected a table of Task fields with [[moves]] entries")
    return Task.from_dict(d)


def q1_rad(pose: tuple, default_rad: float) -> float:
    """q1 [rad] of a pose (its third entry [deg], else ``default_rad``)."""
    return math.radians(pose[2]) if len(pose) == 3 else float(default_rad)
