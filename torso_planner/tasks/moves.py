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
from torso_planner.model.robot_file import torso_from_dict, torso_to_dict
from torso_planner.model.torso import Torso
from torso_planner.plan.objectives import check_objective_name
from torso_planner.plan.registry import check_planner_name
from torso_planner.retime.robust import DEFAULT_PAYLOAD_TOLERANCE, Robustness, default_torque_rate_nm_s
from torso_planner.tasks.lift_task import MAX_ACCEL_RAD_S2, MAX_DWELL_S, MAX_GRIDPOINTS, MAX_TIME_LIMIT_S, MIN_DWELL_S
from torso_planner.validate import boolean, integer, number, text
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
class Task:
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
        tau_limit_nm, accel_limit_rad_s2, gridpoints: as ``LiftTask``.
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
        if isinstance(self.margins, str):
            Margins.named(self.margins)
        elif isinstance(self.margins, dict):
            set_("margins", Margins.from_dict(self.margins))
        elif not isinstance(self.margins, Margins):
            raise InvalidInputError("margins", f"expected 'default', 'none' or a table of Margins fields, got "
                                               f"{self.margins!r}")
        set_("robust", boolean(self.robust, "robust"))
        if self.payload_tolerance_kg is not None:
            set_("payload_tolerance_kg", number(self.payload_tolerance_kg, "payload_tolerance_kg", lo=0.0,
                                                hi=MAX_PAYLOAD_KG, unit="kg"))
        if self.torque_rate_limit_nm_s not in (None, "default"):
            set_("torque_rate_limit_nm_s", number(self.torque_rate_limit_nm_s, "torque_rate_limit_nm_s", lo=0.0,
                                                  lo_open=True, hi=1e7, unit="N m/s"))
        set_("transfer_dwell_s", number(self.transfer_dwell_s, "transfer_dwell_s", lo=MIN_DWELL_S, hi=MAX_DWELL_S,
                                        unit="s"))
        check_planner_name(text(self.planner, "planner"))
        set_("seed", integer(self.seed, "seed", lo=0, hi=2 ** 31 - 1))
        set_("time_limit_s", number(self.time_limit_s, "time_limit_s", lo=0.0, lo_open=True, hi=MAX_TIME_LIMIT_S,
                                    unit="s"))
        set_("allow_direct", boolean(self.allow_direct, "allow_direct"))
        if self.objective is not None:
            check_objective_name(text(self.objective, "objective"))
        if self.tau_limit_nm is not None:
            set_("tau_limit_nm", number(self.tau_limit_nm, "tau_limit_nm", lo=0.0, lo_open=True, hi=1e6, unit="N m"))
        if self.accel_limit_rad_s2 is not None:
            set_("accel_limit_rad_s2", number(self.accel_limit_rad_s2, "accel_limit_rad_s2", lo=0.0, lo_open=True,
                                              hi=MAX_ACCEL_RAD_S2, unit="rad/s^2"))
        set_("gridpoints", integer(self.gridpoints, "gridpoints", lo=10, hi=MAX_GRIDPOINTS))
        if isinstance(self.torso, dict):
            set_("torso", torso_from_dict(self.torso, "task.torso"))
        elif not isinstance(self.torso, Torso):
            text(self.torso, "torso")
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

    def robot(self) -> Torso:
        return Torso.load(self.torso)

    def torso_model(self) -> Torso:
        """The robot with the task's torque limit applied."""
        t = self.robot()
        if self.tau_limit_nm is not None:
            lim = float(self.tau_limit_nm)
            t = t.with_tau_limits(((-lim, lim), (-lim, lim)))
        return t

    def scene_obj(self) -> Scene:
        """The task's scene (the empty world: a scene without solids)."""
        return self._scene

    def margins_obj(self) -> Margins:
        return Margins.named(self.margins) if isinstance(self.margins, str) else self.margins

    def tolerance_kg(self, payload_kg: float) -> float:
        """The payload tolerance [kg] applied when carrying ``payload_kg``: 0 for a nominal task or no payload."""
        m = float(payload_kg)
        if not self.robust or m == 0.0:
            return 0.0
        return DEFAULT_PAYLOAD_TOLERANCE * m if self.payload_tolerance_kg is None else float(self.payload_tolerance_kg)

    def robustness(self, payload_kg: float) -> Robustness:
        """What a move carrying ``payload_kg`` must tolerate."""
        if not self.robust:
            return Robustness.nominal(float(payload_kg))
        return Robustness.of(float(payload_kg), self.tolerance_kg(payload_kg), self.margins_obj())

    @property
    def torque_rate_nm_s(self) -> float | None:
        """The torque-rate bound applied [N m/s] (None: none), "default" resolved."""
        if self.torque_rate_limit_nm_s == "default":
            return default_torque_rate_nm_s(self.robust, self.margins_obj().tau_margin_nm)
        return self.torque_rate_limit_nm_s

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


def load_task_file(path) -> Task:
    """The ``Task`` of a TOML or JSON task file (a ``trajectory.json`` of ``torso plan`` works too: its
    ``task``); ``TaskFileError`` naming the file for unreadable input, ``InvalidInputError`` for bad fields."""
    p = Path(path)
    try:
        raw = p.read_text(encoding="utf-8-sig")
    except UnicodeDecodeError:
        raise TaskFileError(p, "is not a text file (not UTF-8): expected a TOML or JSON task file") from None
    except OSError as exc:
        raise TaskFileError(p, f"cannot read task file: {exc}") from None
    try:
        d = tomllib.loads(raw) if p.suffix.lower() == ".toml" else json.loads(raw)
    except (ValueError, RecursionError) as exc:
        raise TaskFileError(p, f"not valid {'TOML' if p.suffix.lower() == '.toml' else 'JSON'}: {exc}") from None
    if isinstance(d, dict) and isinstance(d.get("task"), dict):
        d = d["task"]
    if not isinstance(d, dict) or "moves" not in d:
        raise TaskFileError(p, "expected a table of Task fields with [[moves]] entries")
    return Task.from_dict(d)


def q1_rad(pose: tuple, default_rad: float) -> float:
    """q1 [rad] of a pose (its third entry [deg], else ``default_rad``)."""
    return math.radians(pose[2]) if len(pose) == 3 else float(default_rad)
