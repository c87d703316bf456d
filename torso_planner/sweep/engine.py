"""The sweep spec: a TOML file (plus command-line overrides) -> a list of fully determined runs.

A sweep varies the payload, the object position (a grid, or N seeded random draws), the planner,
the margin setting and the torque limit of the lift-from-floor task (``torso_planner.tasks.lift.LiftTask``).
Every run is fully determined by its ``LiftTask`` (which holds the OMPL seed), and its run id is a
hash of that task, so the same spec always gives the same runs with the same ids, whatever order
they are executed in, and a resumed sweep can skip the ids it already has.

File format (all keys optional; defaults below; a UTF-8 TOML file of at most 1 MiB)::

    [sweep]
    name = "default"                     # letters, digits, '.', '_', '-' (at most 100; not '.' or '..')
    payloads_kg = "0:40:2.5"             # "start:stop:step" (stop included) or a list [0, 10, 20]
    planners = ["RRTConnect", "KPIECE1"]
    margins = ["default"]                # "default" and/or "none"
    tau_limits_nm = [230.0]              # e.g. [230.0, 140.0]
    positions = "random"                 # "random" (draws per payload) or "grid"
    draws = 100                          # random: positions per payload
    distance_range_m = [0.2, 0.8]        # random: object distance from the hip axis, uniform
    azimuth_range_deg = [-45.0, 45.0]    # random: object azimuth, uniform
    distances_m = [0.3, 0.5]             # grid
    azimuths_deg = [0.0]                 # grid
    paired = true                        # random: draw k is the same position at every payload
    repetitions = 1                      # OMPL seeds per position
    seed = 0                             # master seed
    time_limit_s = 1.0                   # planner time limit per phase [s], in (0, 3600]
    gridpoints = 200                     # TOPP-RA gridpoints per phase
    allow_direct = true                  # take a valid straight TCP segment without OMPL (false: always plan)
    robust = true                        # robust retiming (payload interval, TCP force bound, headroom); false: nominal
    payload_tolerance = 0.1              # robust: the payload is known to +- this fraction, in [0, 1]
    run_timeout_s = 30.0                 # [s], in (0, 86400]: a run still going after this is killed and
                                         # recorded "run_timeout"
    execute = false                      # also execute every planned lift in MuJoCo (``torso_planner.sweep.execute``)
    execute_payload_error = [-0.2, 0.2]  # execute: relative error of the actual payload, drawn uniformly, in [-1, 10]
    execute_delay_ms = 2.0               # execute: measurement-to-torque delay [ms], in [0, 100]
    execute_noise_q_rad = 2e-5           # execute: std of the q measurement noise [rad]
    execute_noise_dq_rad_s = 2e-3        # execute: std of the dq measurement noise [rad/s]
    scenes = []                          # shipped scene names or scene files (``torso_planner.sweep.scenes``)
    place = "all"                        # scenes: "all" place targets of each scene, "none", or a list of names
    objectives = []                      # scenes: OMPL objectives ("length", "duration") of the optimizing planners
    [[sweep.families]]                   # scene families x seeds x parameter grid (or [[families]] at the top level)
    name = "in-bin"
    seeds = 4
    params = {bin_size_m = [0.45, 0.55]}

Scenes (``torso_planner.sweep.scenes``): with ``scenes`` or ``families`` the runs are the lifts (and
pick-and-place tasks) of every scene case instead of the drawn object positions (the object is the
scene's; the position keys are not used): payload x margins x torque limit x planner x scene case x
repetition. The OMPL seed of (scene case k, repetition r) is ``planner_seed(k, r)``, shared by all
planners and payloads. The run id of a scene run is ``run_id_of({"task": <task without the scene>,
"scene": {"sha": <SHA-1 of the scene file>, "place": <target>}})`` (plus the execution draw, if any),
and a spec without scenes hashes and numbers its runs exactly as before these keys existed.

Objectives (``objectives``, a sweep with scenes only; default none): every optimizing planner of
``planners`` (``torso_planner.plan.registry.OPTIMIZING``: RRTstar, InformedRRTstar, SORRTstar, BITstar, AORRTC) runs
once per listed objective (``LiftTask.objective``, ``torso_planner.plan.objectives``: "length", "duration"); a
feasibility planner ignores an objective (it returns its first solution), so it runs once, without one,
as the reference (its record's ``objective`` is ""). Records, reports, figures and OMPL logs group by
planner and objective ("BITstar/duration", ``sweep_records.planner_label``). Refused with a message
naming the key: an unknown objective name, objectives without scenes, objectives with no optimizing
planner among ``planners``, and ``"duration"`` with a planner that ignores a Python objective
(``registry.PYTHON_OBJECTIVE_UNSUPPORTED``: AORRTC). The run id of a run with an objective hashes it
(``LiftTask.to_dict`` writes ``objective`` only when set), so the runs without one, and the ids and
spec hash of a spec without ``objectives``, are those of before the key existed.

Every key is type-checked (a list where a list is expected, a number where a number is, ...);
a wrong type, an out-of-range value or an unknown key raises ``InvalidInputError`` naming the key.

Seeds: position draw k uses ``numpy.random.default_rng([seed, k])`` (``[seed, k, payload index]``
when not paired); the OMPL seed of (draw k, repetition r) is drawn from ``SeedSequence([seed, k, r, 1])``
and is shared by all planners, payloads, margins and torque limits (common random numbers).

Execution (``execute = true``): each run also carries an ``ExecutionDraw``: the actual payload
``payload_kg * (1 + e)`` with the relative error e drawn uniformly from ``execute_payload_error`` by
``numpy.random.default_rng([seed, k, r, payload index, 3])`` (shared by all planners, margins and
torque limits: common random numbers again), the delay and the sensor noise (seeded with the OMPL
seed). The draw is part of the run id (``run_id_of({"task": ..., "execution": ...})``), so an
executing sweep has its own ids; a sweep without execution keeps the ids it always had (its
records still resume).
"""
from __future__ import annotations

import hashlib
import importlib.resources
import json
import math
import numbers
import re
import tomllib
from dataclasses import asdict, dataclass, fields, replace
from pathlib import Path

import numpy as np

from torso_planner.execute.mismatch import MAX_NOISE_RAD, MAX_NOISE_RAD_S
from torso_planner.validate import finite_scalar, interval
from torso_planner.errors import InvalidInputError
from torso_planner.tasks.lift import LiftTask
from torso_planner.plan.registry import check_planner_name

from torso_planner.sweep.limits import MAX_NAME_LEN, MAX_RUN_TIMEOUT_S, MAX_TIME_LIMIT_S
from torso_planner.plan.objectives import OBJECTIVES
from torso_planner.plan.registry import OPTIMIZING, PYTHON_OBJECTIVE_UNSUPPORTED
from torso_planner.sweep.scenes import parse_families, parse_place, parse_scene_names, scene_cases

POSITION_MODES = ("random", "grid")


def _is_number(v) -> bool:
    """A real number, not a bool (TOML's true would otherwise pass as 1)."""
    return isinstance(v, numbers.Real) and not isinstance(v, (bool, np.bool_))


def _shown(value) -> str:
    """``value`` for a message: its repr (shortened) and its type."""
    text = repr(value)
    if len(text) > 60:
        text = text[:57] + "..."
    return f"{text} ({type(value).__name__})"


def parse_payloads(value) -> tuple[float, ...]:
    """Payloads [kg] from a list, a number, or a ``"start:stop:step"`` string (stop included).

    >>> parse_payloads("0:10:2.5")
    (0.0, 2.5, 5.0, 7.5, 10.0)
    """
    if isinstance(value, str):
        text = value.strip()
        if ":" in text:
            parts = text.split(":")
            if len(parts) != 3:
                raise InvalidInputError("payloads_kg", f"expected 'start:stop:step', got {value!r}")
            start, stop, step = (finite_scalar(p, "payloads_kg") for p in parts)
            if step <= 0 or stop < start:
                raise InvalidInputError("payloads_kg", f"need step > 0 and stop >= start, got {value!r}")
            n = int(math.floor((stop - start) / step + 1e-9)) + 1
            if n > 10_000:
                raise InvalidInputError("payloads_kg", f"{value!r} gives {n} payloads; at most 10000")
            return tuple(round(start + i * step, 9) for i in range(n))
        value = [v for v in text.split(",") if v.strip()]
    if _is_number(value):
        value = [value]
    if not isinstance(value, (list, tuple)) or not all(_is_number(v) or isinstance(v, str) for v in value):
        raise InvalidInputError("payloads_kg", f"expected 'start:stop:step', a number or a list of numbers [kg], "
                                f"got {_shown(value)}")
    try:
        out = tuple(finite_scalar(v, "payloads_kg", nonnegative=True) for v in value)
    except TypeError as exc:
        raise InvalidInputError("payloads_kg", f"expected a list of kg, got {value!r}") from exc
    if not out:
        raise InvalidInputError("payloads_kg", "is empty")
    return out


def _names(value, argument: str) -> tuple[str, ...]:
    if isinstance(value, str):
        value = [v.strip() for v in value.split(",") if v.strip()]
    if not isinstance(value, (list, tuple)) or not all(isinstance(v, str) for v in value):
        raise InvalidInputError(argument, f"expected a list of names (strings), got {_shown(value)}")
    out = tuple(value)
    if not out:
        raise InvalidInputError(argument, "is empty")
    if len(set(out)) != len(out):
        raise InvalidInputError(argument, f"has duplicates: {list(out)}")
    return out


def _floats(value, argument: str, **kw) -> tuple[float, ...]:
    if isinstance(value, str):
        value = [v for v in value.split(",") if v.strip()]
    if _is_number(value):
        value = [value]
    if not isinstance(value, (list, tuple)) or not all(_is_number(v) or isinstance(v, str) for v in value):
        raise InvalidInputError(argument, f"expected a number or a list of numbers, got {_shown(value)}")
    out = tuple(finite_scalar(v, argument, **kw) for v in value)
    if not out:
        raise InvalidInputError(argument, "is empty")
    return out


MAX_RUNS = 1_000_000
"""A sweep larger than this is refused (a typo such as draws = 1e12 would otherwise hang)."""


def _positive_int(value, argument: str) -> int:
    try:
        ok = not isinstance(value, bool) and int(value) == value and 1 <= int(value) <= MAX_RUNS
    except (TypeError, ValueError, OverflowError):
        ok = False
    if not ok:
        raise InvalidInputError(argument, f"expected a positive integer (at most {MAX_RUNS}), got {value!r}")
    return int(value)


NAME_PATTERN = re.compile(r"[A-Za-z0-9._-]{1,%d}" % MAX_NAME_LEN)
"""What a sweep name may be (it becomes a directory name): no '/', no spaces; '.' and '..' are refused too."""


def check_duration(value, argument: str, upper: float) -> float:
    """A duration in (0, upper] seconds: a real number (not a bool or a string), else InvalidInputError naming ``argument``."""
    if not _is_number(value):
        raise InvalidInputError(argument, f"expected a number of seconds in (0, {upper:g}], got {_shown(value)}")
    v = float(value)
    if not (math.isfinite(v) and 0.0 < v <= upper):
        raise InvalidInputError(argument, f"must be in (0, {upper:g}] s, got {value!r}")
    return v


def check_name(name) -> str:
    """A safe sweep name (``NAME_PATTERN``), or raise InvalidInputError naming ``name``."""
    if not isinstance(name, str) or not NAME_PATTERN.fullmatch(name) or name in (".", ".."):
        raise InvalidInputError("name", f"expected 1-{MAX_NAME_LEN} letters, digits, '.', '_' or '-' (not '.' or '..'; "
                                f"it becomes a directory name), got {_shown(name)}")
    return name


def _check_type(key: str, value) -> None:
    """Reject a value of the wrong type (TOML gives bools, dates and tables where numbers are expected)."""
    kind = _KEY_KINDS[key]
    is_list = isinstance(value, (list, tuple))
    if kind == "bool":
        ok, what = isinstance(value, bool), "true or false"
    elif kind == "number":
        ok, what = _is_number(value), "a number"
    elif kind == "int":
        ok, what = _is_number(value), "an integer"
    elif kind == "str":
        ok, what = isinstance(value, str), "a string"
    elif kind == "names":
        ok = isinstance(value, str) or (is_list and all(isinstance(v, str) for v in value))
        what = "a list of strings (or one comma-separated string)"
    elif kind == "numbers":
        ok = _is_number(value) or isinstance(value, str) or (is_list and all(_is_number(v) for v in value))
        what = "'start:stop:step', a number or a list of numbers" if key == "payloads_kg" else \
            "a number or a list of numbers"
    elif kind == "objectives":
        ok = isinstance(value, str) or (is_list and all(isinstance(v, str) for v in value))
        what = 'a list of objective names ("length", "duration")'
    elif kind in ("scenes", "families", "place"):
        return                      # checked by torso_planner.sweep.scenes, whose errors name the entry and key
    else:  # "pair"
        ok = is_list and len(value) == 2 and all(_is_number(v) for v in value)
        what = "a [lo, hi] pair of numbers"
    if not ok:
        raise InvalidInputError(key, f"expected {what}, got {_shown(value)}")


_KEY_KINDS = {"name": "str", "payloads_kg": "numbers", "planners": "names", "margins": "names",
              "tau_limits_nm": "numbers", "positions": "str", "draws": "int", "distance_range_m": "pair",
              "azimuth_range_deg": "pair", "distances_m": "numbers", "azimuths_deg": "numbers", "paired": "bool",
              "repetitions": "int", "seed": "int", "time_limit_s": "number", "gridpoints": "int",
              "allow_direct": "bool", "run_timeout_s": "number", "robust": "bool", "payload_tolerance": "number",
              "execute": "bool", "execute_payload_error": "pair", "execute_delay_ms": "number",
              "execute_noise_q_rad": "number", "execute_noise_dq_rad_s": "number", "scenes": "scenes",
              "families": "families", "place": "place", "objectives": "objectives"}
"""The type of every spec key (checked before its value)."""


@dataclass(frozen=True)
class Run:
    """One fully determined run of a sweep.

    Attributes:
        run_id: 16 hex digits, a hash of ``task`` (stable across processes and machines).
        index: position in the sweep's run list (the order of tables and logs).
        draw: position index (random draw or grid point).
        repetition: OMPL seed index at this position.
        task: ``LiftTask.to_dict()`` of the run (plain JSON types; workers rebuild the task).
        execution: ``ExecutionDraw.to_dict()`` when the planned lift is also executed in MuJoCo, else None.
        scene: for a run in a scene, ``SceneCase.meta()`` (label, name, source, family, seed, params,
            place, sha, file; ``torso_planner.sweep.scenes``), else None. The task then carries the
            scene as a table (``task["scene"]``) and the place target (``task["place"]``).
    """

    run_id: str
    index: int
    draw: int
    repetition: int
    task: dict
    execution: dict | None = None
    scene: dict | None = None

    def lift_task(self) -> LiftTask:
        return LiftTask.from_dict(self.task)

    def execution_draw(self) -> "ExecutionDraw | None":
        return None if self.execution is None else ExecutionDraw.from_dict(self.execution)

    def to_dict(self) -> dict:
        d = {"run_id": self.run_id, "index": self.index, "draw": self.draw, "repetition": self.repetition,
             "task": self.task}
        if self.execution is not None:
            d["execution"] = self.execution
        if self.scene is not None:
            d["scene"] = self.scene
        return d

    @classmethod
    def from_dict(cls, d: dict) -> "Run":
        ex, sc = d.get("execution"), d.get("scene")
        return cls(str(d["run_id"]), int(d["index"]), int(d["draw"]), int(d["repetition"]), dict(d["task"]),
                   None if ex is None else dict(ex), None if sc is None else dict(sc))


@dataclass(frozen=True)
class ExecutionDraw:
    """How one run's planned lift is executed in MuJoCo (``torso_planner.sweep.execute``).

    Attributes:
        payload_error: relative error e of the actual payload (actual = planned * (1 + e)).
        payload_planned_kg: the planned payload [kg]; payload_actual_kg: the mass attached at the grasp [kg].
        payload_tolerance: the relative tolerance of the sweep; ``inside`` is |e| <= it (always for a
            planned payload of 0: the actual one is 0 too).
        delay_s: measurement-to-torque delay [s]; noise_q_rad [rad], noise_dq_rad_s [rad/s]: sensor noise (std).
        seed: seed of the noise.
    """

    payload_error: float
    payload_planned_kg: float
    payload_actual_kg: float
    payload_tolerance: float
    delay_s: float
    noise_q_rad: float
    noise_dq_rad_s: float
    seed: int

    @property
    def inside(self) -> bool:
        """The actual payload is inside the tolerance interval (a relative 1e-12 of slack for the interval's ends)."""
        return self.payload_planned_kg == 0.0 or abs(self.payload_error) <= self.payload_tolerance * (1.0 + 1e-12)

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, d: dict) -> "ExecutionDraw":
        return cls(**{f.name: d[f.name] for f in fields(cls)})


def run_id_of(task: dict) -> str:
    """Stable id of a task dict: the first 16 hex digits of SHA-1 of its canonical JSON."""
    blob = json.dumps(task, sort_keys=True, separators=(",", ":"), allow_nan=False)
    return hashlib.sha1(blob.encode()).hexdigest()[:16]


@dataclass(frozen=True)
class SweepSpec:
    """What a sweep varies (see the module docstring for the meaning and the file format)."""

    name: str = "sweep"
    payloads_kg: tuple[float, ...] = parse_payloads("0:40:2.5")
    planners: tuple[str, ...] = ("RRTConnect", "KPIECE1")
    margins: tuple[str, ...] = ("default",)
    tau_limits_nm: tuple[float, ...] = (230.0,)
    positions: str = "random"
    draws: int = 100
    distance_range_m: tuple[float, float] = (0.2, 0.8)
    azimuth_range_deg: tuple[float, float] = (-45.0, 45.0)
    distances_m: tuple[float, ...] = (0.3, 0.5, 0.7)
    azimuths_deg: tuple[float, ...] = (0.0,)
    paired: bool = True
    repetitions: int = 1
    seed: int = 0
    time_limit_s: float = 1.0
    gridpoints: int = 200
    allow_direct: bool = True
    run_timeout_s: float = 30.0
    robust: bool = True
    payload_tolerance: float = 0.1
    execute: bool = False
    execute_payload_error: tuple[float, float] = (-0.2, 0.2)
    execute_delay_ms: float = 2.0
    execute_noise_q_rad: float = 2e-5
    execute_noise_dq_rad_s: float = 2e-3
    scenes: tuple[str, ...] = ()
    families: tuple = ()
    place: str | tuple[str, ...] = "all"
    objectives: tuple[str, ...] = ()

    def __post_init__(self):
        set_ = lambda k, v: object.__setattr__(self, k, v)  # noqa: E731
        for f in fields(self):
            _check_type(f.name, getattr(self, f.name))
        check_name(self.name)
        set_("payloads_kg", parse_payloads(self.payloads_kg))
        set_("planners", _names(self.planners, "planners"))
        for p in self.planners:
            check_planner_name(p)
        set_("margins", _names(self.margins, "margins"))
        for m in self.margins:
            if m not in ("default", "none"):
                raise InvalidInputError("margins", f"expected 'default' or 'none', got {m!r}")
        set_("tau_limits_nm", _floats(self.tau_limits_nm, "tau_limits_nm", positive=True))
        if self.positions not in POSITION_MODES:
            raise InvalidInputError("positions", f"expected one of {', '.join(POSITION_MODES)}, got {self.positions!r}")
        set_("draws", _positive_int(self.draws, "draws"))
        set_("distance_range_m", interval(self.distance_range_m, "distance_range_m"))
        set_("azimuth_range_deg", interval(self.azimuth_range_deg, "azimuth_range_deg"))
        set_("distances_m", _floats(self.distances_m, "distances_m"))
        set_("azimuths_deg", _floats(self.azimuths_deg, "azimuths_deg"))
        if not isinstance(self.paired, bool):
            raise InvalidInputError("paired", f"expected true or false, got {self.paired!r}")
        set_("repetitions", _positive_int(self.repetitions, "repetitions"))
        try:
            seed_ok = not isinstance(self.seed, bool) and int(self.seed) == self.seed and self.seed >= 0
        except (TypeError, ValueError, OverflowError):
            seed_ok = False
        if not seed_ok:
            raise InvalidInputError("seed", f"expected an integer >= 0, got {self.seed!r}")
        set_("seed", int(self.seed))
        set_("time_limit_s", check_duration(self.time_limit_s, "time_limit_s", MAX_TIME_LIMIT_S))
        set_("gridpoints", _positive_int(self.gridpoints, "gridpoints"))
        if not isinstance(self.allow_direct, bool):
            raise InvalidInputError("allow_direct", f"expected true or false, got {self.allow_direct!r}")
        set_("run_timeout_s", check_duration(self.run_timeout_s, "run_timeout_s", MAX_RUN_TIMEOUT_S))
        if not isinstance(self.robust, bool):
            raise InvalidInputError("robust", f"expected true or false, got {self.robust!r}")
        tol = float(self.payload_tolerance)
        if not (0.0 <= tol <= 1.0):
            raise InvalidInputError("payload_tolerance", f"must be a fraction in [0, 1], got {self.payload_tolerance!r}")
        set_("payload_tolerance", tol)
        if not isinstance(self.execute, bool):
            raise InvalidInputError("execute", f"expected true or false, got {self.execute!r}")
        lo, hi = interval(self.execute_payload_error, "execute_payload_error")
        if lo < -1.0 or hi > 10.0:
            raise InvalidInputError("execute_payload_error", f"must lie in [-1, 10] (a relative payload error; -1 "
                                    f"is no payload), got [{lo:g}, {hi:g}]")
        set_("execute_payload_error", (lo, hi))
        delay = finite_scalar(self.execute_delay_ms, "execute_delay_ms", nonnegative=True)
        if delay > 100.0:
            raise InvalidInputError("execute_delay_ms", f"must be in [0, 100] ms, got {delay:g}")
        set_("execute_delay_ms", delay)
        for key, top, unit in (("execute_noise_q_rad", MAX_NOISE_RAD, "rad"),
                               ("execute_noise_dq_rad_s", MAX_NOISE_RAD_S, "rad/s")):
            v = finite_scalar(getattr(self, key), key, nonnegative=True)
            if v > top:
                raise InvalidInputError(key, f"must be in [0, {top:g}] {unit}, got {v:g}")
            set_(key, v)
        set_("scenes", parse_scene_names(self.scenes) if self.scenes not in ((), []) else ())
        set_("families", parse_families(self.families) if self.families not in ((), []) else ())
        set_("place", parse_place(self.place, "place"))
        # the scene cases are built (and so fully validated) once, here; ``runs`` uses them
        set_("_scene_cases", tuple(scene_cases(self.scenes, self.families, self.place)))
        set_("objectives", _objectives(self.objectives, self.planners, bool(self._scene_cases)))

    # ------------------------------------------------------------ construction
    @classmethod
    def from_dict(cls, d: dict) -> "SweepSpec":
        """From the ``[sweep]`` table (or a flat dict); unknown keys raise with the known ones."""
        known = {f.name for f in fields(cls)}
        extra = set(d) - known
        if extra:
            raise InvalidInputError("sweep", f"unknown key(s) {', '.join(sorted(extra))}; known: {', '.join(sorted(known))}")
        return cls(**d)

    @classmethod
    def from_toml(cls, path, **overrides) -> "SweepSpec":
        """Read a sweep file (keys in a ``[sweep]`` table, or at the top level), overrides applied on top.

        The name defaults to the file's stem. ``path`` is a path or an ``importlib.resources`` file.
        """
        table = read_spec_table(path)
        table.update({k: v for k, v in overrides.items() if v is not None})
        if "name" not in table:
            stem = Path(getattr(path, "name", str(path))).stem
            if not (NAME_PATTERN.fullmatch(stem) and stem not in (".", "..")):
                raise InvalidInputError("name", f"the file name {stem!r} is not a valid sweep name (letters, digits, "
                                        "'.', '_', '-'); set name = \"...\" in [sweep] or pass --name")
            table["name"] = stem
        return cls.from_dict(table)

    def with_overrides(self, **kw) -> "SweepSpec":
        """A copy with some keys replaced (None values are ignored)."""
        return replace(self, **{k: v for k, v in kw.items() if v is not None})

    def to_dict(self) -> dict:
        d = {f.name: getattr(self, f.name) for f in fields(self) if f.name != "families"}
        d = {k: list(v) if isinstance(v, tuple) else v for k, v in d.items()}
        d["families"] = [f.to_dict() for f in self.families]
        return d

    @property
    def has_scenes(self) -> bool:
        """The runs are scene runs (``scenes`` or ``families`` given)."""
        return bool(self._scene_cases)

    def scene_cases(self) -> tuple:
        """The ``torso_planner.sweep.scenes.SceneCase`` list of the spec (empty without scenes)."""
        return self._scene_cases

    def spec_hash(self) -> str:
        """Hash of everything that determines the runs (not the name or the timeout).

        A spec that does not execute hashes as it did before the execution keys existed, and one
        without scenes as it did before the scene keys existed. A spec with scenes hashes the
        content hash of every scene case (not the names or paths the scenes came from)."""
        d = self.to_dict()
        d.pop("name"), d.pop("run_timeout_s")
        if not self.execute:
            for k in _EXECUTE_KEYS:
                d.pop(k)
        for k in _SCENE_KEYS:
            d.pop(k)
        if not self.objectives:               # a spec without objectives hashes as before the key existed
            d.pop("objectives")
        if self.has_scenes:
            for k in _POSITION_KEYS:          # not used by scene runs
                d.pop(k)
            d["scene_cases"] = [[c.sha, c.place] for c in self._scene_cases]
        return run_id_of(d)

    def execution_draw(self, draw: int, repetition: int, payload_index: int, payload_kg: float,
                       planner_seed: int) -> ExecutionDraw:
        """The ``ExecutionDraw`` of (draw, repetition) at one payload (see the module docstring)."""
        lo, hi = self.execute_payload_error
        e = float(np.random.default_rng([self.seed, draw, repetition, payload_index, 3]).uniform(lo, hi))
        e = round(e, 6)
        return ExecutionDraw(payload_error=e, payload_planned_kg=float(payload_kg),
                             payload_actual_kg=round(payload_kg * (1.0 + e), 9),
                             payload_tolerance=self.payload_tolerance, delay_s=self.execute_delay_ms * 1e-3,
                             noise_q_rad=self.execute_noise_q_rad, noise_dq_rad_s=self.execute_noise_dq_rad_s,
                             seed=int(planner_seed))

    # ------------------------------------------------------------ runs
    def positions_for(self, payload_index: int) -> list[tuple[int, float, float]]:
        """(draw, object_distance_m, object_azimuth_deg) of the positions at one payload."""
        if self.positions == "grid":
            pts = list(dict.fromkeys((d, a) for d in self.distances_m for a in self.azimuths_deg))  # unique, in order
            return [(k, d, a) for k, (d, a) in enumerate(pts)]
        out = []
        dlo, dhi = self.distance_range_m
        alo, ahi = self.azimuth_range_deg
        for k in range(self.draws):
            key = [self.seed, k] if self.paired else [self.seed, k, payload_index]
            rng = np.random.default_rng(key)
            d, a = rng.uniform(0.0, 1.0, size=2)
            out.append((k, round(float(dlo + (dhi - dlo) * d), 4), round(float(alo + (ahi - alo) * a), 2)))
        return out

    def planner_seed(self, draw: int, repetition: int) -> int:
        """OMPL seed of (draw, repetition): in [0, 2^31)."""
        return int(np.random.SeedSequence([self.seed, draw, repetition, 1]).generate_state(1)[0]) & 0x7FFFFFFF

    def runs(self) -> list[Run]:
        """All runs, ordered payload, margins, tau limit, planner, draw, repetition (draw = scene case
        for a sweep with scenes)."""
        if self.has_scenes:
            return self._scene_runs()
        n = (len(self.payloads_kg) * len(self.margins) * len(self.tau_limits_nm) * len(self.planners)
             * self.repetitions * (self.draws if self.positions == "random" else len(self.distances_m) * len(self.azimuths_deg)))
        if n > MAX_RUNS:
            raise InvalidInputError("sweep", f"{n} runs; at most {MAX_RUNS} (fewer payloads, draws or planners)")
        out: list[Run] = []
        seen: set[str] = set()
        for ip, payload in enumerate(self.payloads_kg):
            positions = self.positions_for(ip)
            for margins in self.margins:
                for tau in self.tau_limits_nm:
                    for planner in self.planners:
                        for draw, dist, az in positions:
                            for rep in range(self.repetitions):
                                task = LiftTask(object_distance_m=dist, payload_kg=payload, object_azimuth_deg=az,
                                                tau_limit_nm=tau, margins=margins, planner=planner,
                                                seed=self.planner_seed(draw, rep), time_limit_s=self.time_limit_s,
                                                gridpoints=self.gridpoints, allow_direct=self.allow_direct,
                                                robust=self.robust,
                                                payload_tolerance_kg=self.payload_tolerance * payload
                                                if self.robust else None).to_dict()
                                _drop_empty_scene(task)
                                ex = None
                                if self.execute:
                                    ex = self.execution_draw(draw, rep, ip, payload, task["seed"]).to_dict()
                                rid = run_id_of(task if ex is None else {"task": task, "execution": ex})
                                if rid in seen:        # identical task (e.g. repeated grid point): run once
                                    continue
                                seen.add(rid)
                                out.append(Run(rid, len(out), draw, rep, task, ex))
        return out

    def planner_objectives(self) -> tuple[tuple[str, str | None], ...]:
        """(planner, objective or None) of the runs, in order: every optimizing planner once per objective
        (the listed order), every feasibility planner (and every planner without ``objectives``) once with None."""
        out = []
        for p in self.planners:
            objs = self.objectives if (self.objectives and p in OPTIMIZING) else (None,)
            out.extend((p, o) for o in objs)
        return tuple(out)

    def _scene_runs(self) -> list[Run]:
        """The runs of a sweep with scenes (see the module docstring: ids from the scene's content hash)."""
        cases = self._scene_cases
        pairs = self.planner_objectives()
        n = (len(self.payloads_kg) * len(self.margins) * len(self.tau_limits_nm) * len(pairs)
             * self.repetitions * len(cases))
        if n > MAX_RUNS:
            raise InvalidInputError("sweep", f"{n} runs; at most {MAX_RUNS} (fewer payloads, scenes or planners)")
        out: list[Run] = []
        seen: set[str] = set()
        for ip, payload in enumerate(self.payloads_kg):
            for margins in self.margins:
                for tau in self.tau_limits_nm:
                    for planner, objective in pairs:
                        for k, case in enumerate(cases):
                            x, y, _ = case.table["object"]["centre_m"]
                            for rep in range(self.repetitions):
                                base = LiftTask(object_distance_m=round(math.hypot(x, y), 9), payload_kg=payload,
                                                object_azimuth_deg=round(math.degrees(math.atan2(y, x)), 9),
                                                tau_limit_nm=tau, margins=margins, planner=planner,
                                                seed=self.planner_seed(k, rep), time_limit_s=self.time_limit_s,
                                                gridpoints=self.gridpoints, allow_direct=self.allow_direct,
                                                robust=self.robust,
                                                payload_tolerance_kg=self.payload_tolerance * payload
                                                if self.robust else None, objective=objective,
                                                # the task checks an objective against its scene
                                                scene=case.table if objective else None).to_dict()
                                base.pop("scene", None), base.pop("place", None)
                                ident = {"task": base, "scene": {"sha": case.sha, "place": case.place}}
                                ex = None
                                if self.execute:
                                    ex = self.execution_draw(k, rep, ip, payload, base["seed"]).to_dict()
                                    ident["execution"] = ex
                                rid = run_id_of(ident)
                                if rid in seen:        # the same scene listed twice: run once
                                    continue
                                seen.add(rid)
                                task = dict(base, scene=case.table, place=case.place or None)
                                out.append(Run(rid, len(out), k, rep, task, ex, case.meta()))
        return out


def _objectives(value, planners, has_scenes: bool) -> tuple[str, ...]:
    """The ``objectives`` key, checked against the planners (module docstring, "Objectives")."""
    if value in ((), [], ""):
        return ()
    names = _names(value, "objectives")
    bad = [o for o in names if o not in OBJECTIVES]
    if bad:
        raise InvalidInputError("objectives", f"unknown objective {bad[0]!r}; choose from {', '.join(OBJECTIVES)}")
    if not has_scenes:
        raise InvalidInputError("objectives", "an optimization objective is used when planning in a scene; give "
                                "scenes or [[families]] (the empty world's phases are straight segments or "
                                "feasibility plans)")
    opt = [p for p in planners if p in OPTIMIZING]
    if not opt:
        raise InvalidInputError("objectives", f"planners {', '.join(planners)} are feasibility planners, which "
                                f"ignore an objective (first solution); add an optimizing planner: "
                                f"{', '.join(sorted(OPTIMIZING))}")
    if "duration" in names:
        for p in opt:
            if p in PYTHON_OBJECTIVE_UNSUPPORTED:
                raise InvalidInputError("objectives", f"\"duration\" with planner {p}: "
                                        f"{PYTHON_OBJECTIVE_UNSUPPORTED[p]}; drop {p} or the objective")
    return names


def _drop_empty_scene(task: dict) -> dict:
    """Remove the empty-world ``scene`` / ``place`` (None) from a task dict, in place: a task without a
    scene hashes (and so numbers its run) as it did before ``LiftTask`` had these fields."""
    for k in ("scene", "place"):
        if k in task and task[k] is None:
            del task[k]
    return task


_SCENE_KEYS = ("scenes", "families", "place")
"""The spec keys of the scenes (replaced by the scene cases' content hashes in ``spec_hash``)."""
_POSITION_KEYS = ("positions", "draws", "distance_range_m", "azimuth_range_deg", "distances_m", "azimuths_deg",
                  "paired")
"""The spec keys of the empty-world object positions (not used, and not hashed, by a sweep with scenes)."""

_EXECUTE_KEYS = ("execute", "execute_payload_error", "execute_delay_ms", "execute_noise_q_rad",
                 "execute_noise_dq_rad_s")
"""The spec keys of the execution (left out of the hash of a spec that does not execute)."""

SPEC_DIR = Path(__file__).with_name("sweeps")
"""Where the shipped specs live in a source checkout (``shipped_specs`` also finds them when installed)."""
MAX_SPEC_BYTES = 1 << 20
"""A spec file larger than this (1 MiB) is refused (it is not a sweep spec)."""


def shipped_specs() -> dict:
    """{name: importlib.resources file} of the specs shipped in ``torso_planner/sweep/sweeps`` (package data)."""
    try:
        root = importlib.resources.files("torso_planner.sweep").joinpath("sweeps")
        return {e.name[:-5]: e for e in root.iterdir() if e.name.endswith(".toml") and e.is_file()}
    except (FileNotFoundError, NotADirectoryError, ModuleNotFoundError):
        return {}


def read_spec_table(path) -> dict:
    """The ``[sweep]`` table (or the top-level keys) of a spec file; InvalidInputError for anything else."""
    if isinstance(path, (str, Path)):
        p = Path(path)
        if not p.exists():
            raise InvalidInputError("spec", f"no such file: {p}")
        if not p.is_file():
            raise InvalidInputError("spec", f"{p} is not a regular file (a directory or a device?)")
        if p.stat().st_size > MAX_SPEC_BYTES:
            raise InvalidInputError("spec", f"{p} has {p.stat().st_size} bytes; a sweep spec has at most "
                                    f"{MAX_SPEC_BYTES} (is it the right file?)")
    else:
        p = path                                    # an importlib.resources Traversable
    data = p.read_bytes()[:MAX_SPEC_BYTES + 1]
    if len(data) > MAX_SPEC_BYTES:
        raise InvalidInputError("spec", f"{p} has more than {MAX_SPEC_BYTES} bytes; is it the right file?")
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise InvalidInputError("spec", f"{p} is not a TOML text file (not UTF-8 at byte {exc.start})") from None
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise InvalidInputError("spec", f"{p}: not valid TOML: {exc}") from None
    table = doc.get("sweep", doc)
    if not isinstance(table, dict):
        raise InvalidInputError("spec", f"{p}: [sweep] must be a table of keys, got {type(table).__name__}")
    if "sweep" in doc and "families" in doc:       # [[families]] at the top level, beside [sweep]
        if "families" in table:
            raise InvalidInputError("spec", f"{p}: families are given twice ([[families]] and [[sweep.families]]); "
                                    "keep one")
        table = dict(table, families=doc["families"])
    if "sweep" in doc and len(set(doc) - {"families"}) > 1:
        extra = sorted(set(doc) - {"sweep", "families"})
        raise InvalidInputError("spec", f"{p}: unknown top-level key(s) {', '.join(extra)} next to [sweep] "
                                "(put every key in the [sweep] table)")
    return dict(table)


def load_spec(name_or_path, **overrides) -> SweepSpec:
    """A spec from a TOML path or a shipped name (``default``, ``small``), with overrides applied.

    A path that is an existing file wins over a shipped name; overrides (None values are ignored)
    replace the file's keys before validation, so a valid override fixes a bad file value.
    """
    text = str(name_or_path)
    p = Path(text)
    if not p.is_file():
        shipped = shipped_specs()
        if text in shipped:
            return SweepSpec.from_toml(shipped[text], **overrides)
        if not p.exists():
            names = ", ".join(sorted(shipped)) or "none found (installed without torso_planner/sweep/sweeps/*.toml?)"
            raise InvalidInputError("spec", f"no such file: {text}; shipped specs: {names}")
    return SweepSpec.from_toml(p, **overrides)


@dataclass(frozen=True)
class ExperimentKey:
    """What one OMPL experiment groups: payload x margin setting x torque limit (x scene label x
    place target in a sweep with scenes; both "" otherwise, and the name is as before they existed)."""

    payload_kg: float
    margins: str
    tau_limit_nm: float
    scene: str = ""
    place: str = ""

    @property
    def name(self) -> str:
        base = f"lift_{self.payload_kg:g}kg_{self.margins}_{self.tau_limit_nm:g}Nm"
        if self.scene:
            base += f"_{self.scene}" + (f"_place-{self.place}" if self.place else "")
        return re.sub(r"\s+", "_", base)        # the name is the last token of its log line: no spaces


def _text_field(record: dict, key: str) -> str:
    v = record.get(key, "")
    return v if isinstance(v, str) else ""


def experiment_key(record: dict) -> ExperimentKey:
    return ExperimentKey(float(record["payload_kg"]), str(record["margins"]), float(record["tau_limit_nm"]),
                         _text_field(record, "scene"), _text_field(record, "place"))


__all__ = ["SweepSpec", "Run", "ExecutionDraw", "run_id_of", "parse_payloads", "load_spec", "read_spec_table", "shipped_specs",
           "check_name", "check_duration", "ExperimentKey", "experiment_key", "SPEC_DIR", "MAX_TIME_LIMIT_S", "MAX_RUN_TIMEOUT_S"]
