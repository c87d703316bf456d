"""The sweep spec: a TOML file (plus command-line overrides) -> a list of fully determined runs.

A sweep varies the payload, the object position (a grid, or N seeded random draws), the planner,
the margin setting and the torque limit of the lift-from-floor task (``planner.lift.LiftTask``).
Every run is fully determined by its ``LiftTask`` (which holds the OMPL seed), and its run id is a
hash of that task, so the same spec always gives the same runs with the same ids, whatever order
they are executed in, and a resumed sweep can skip the ids it already has.

File format (all keys optional; defaults below)::

    [sweep]
    name = "default"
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
    time_limit_s = 1.0                   # planner time limit per phase
    gridpoints = 200                     # TOPP-RA gridpoints per phase
    allow_direct = true                  # take a valid straight TCP segment without OMPL (false: always plan)
    run_timeout_s = 30.0                 # a run still going after this is killed and recorded "run_timeout"

Seeds: position draw k uses ``numpy.random.default_rng([seed, k])`` (``[seed, k, payload index]``
when not paired); the OMPL seed of (draw k, repetition r) is drawn from ``SeedSequence([seed, k, r, 1])``
and is shared by all planners, payloads, margins and torque limits (common random numbers).
"""
from __future__ import annotations

import hashlib
import json
import math
import tomllib
from dataclasses import asdict, dataclass, fields, replace
from pathlib import Path

import numpy as np

from feasibility._validate import finite_scalar, interval
from feasibility.errors import InvalidInputError
from planner.lift import LiftTask
from planner.registry import check_planner_name

POSITION_MODES = ("random", "grid")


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
    if isinstance(value, (int, float)):
        value = [value]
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
    out = tuple(str(v) for v in value)
    if not out:
        raise InvalidInputError(argument, "is empty")
    if len(set(out)) != len(out):
        raise InvalidInputError(argument, f"has duplicates: {list(out)}")
    return out


def _floats(value, argument: str, **kw) -> tuple[float, ...]:
    if isinstance(value, str):
        value = [v for v in value.split(",") if v.strip()]
    if isinstance(value, (int, float)):
        value = [value]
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


@dataclass(frozen=True)
class Run:
    """One fully determined run of a sweep.

    Attributes:
        run_id: 16 hex digits, a hash of ``task`` (stable across processes and machines).
        index: position in the sweep's run list (the order of tables and logs).
        draw: position index (random draw or grid point).
        repetition: OMPL seed index at this position.
        task: ``LiftTask.to_dict()`` of the run (plain JSON types; workers rebuild the task).
    """

    run_id: str
    index: int
    draw: int
    repetition: int
    task: dict

    def lift_task(self) -> LiftTask:
        return LiftTask.from_dict(self.task)

    def to_dict(self) -> dict:
        return {"run_id": self.run_id, "index": self.index, "draw": self.draw, "repetition": self.repetition,
                "task": self.task}

    @classmethod
    def from_dict(cls, d: dict) -> "Run":
        return cls(str(d["run_id"]), int(d["index"]), int(d["draw"]), int(d["repetition"]), dict(d["task"]))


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

    def __post_init__(self):
        set_ = lambda k, v: object.__setattr__(self, k, v)  # noqa: E731
        if not isinstance(self.name, str) or not self.name or any(c.isspace() for c in self.name):
            raise InvalidInputError("name", f"expected a non-empty name without spaces, got {self.name!r}")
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
        set_("time_limit_s", finite_scalar(self.time_limit_s, "time_limit_s", positive=True))
        set_("gridpoints", _positive_int(self.gridpoints, "gridpoints"))
        if not isinstance(self.allow_direct, bool):
            raise InvalidInputError("allow_direct", f"expected true or false, got {self.allow_direct!r}")
        set_("run_timeout_s", finite_scalar(self.run_timeout_s, "run_timeout_s", positive=True))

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
    def from_toml(cls, path) -> "SweepSpec":
        """Read a sweep file (keys in a ``[sweep]`` table, or at the top level)."""
        p = Path(path)
        try:
            data = tomllib.loads(p.read_text())
        except FileNotFoundError as exc:
            raise InvalidInputError("spec", f"no such file: {p}") from exc
        except tomllib.TOMLDecodeError as exc:
            raise InvalidInputError("spec", f"{p}: not valid TOML: {exc}") from exc
        table = data.get("sweep", data)
        if not isinstance(table, dict):
            raise InvalidInputError("spec", f"{p}: [sweep] must be a table of keys, got {type(table).__name__}")
        if "name" not in table:
            table = dict(table, name=p.stem)
        return cls.from_dict(table)

    def with_overrides(self, **kw) -> "SweepSpec":
        """A copy with some keys replaced (None values are ignored)."""
        return replace(self, **{k: v for k, v in kw.items() if v is not None})

    def to_dict(self) -> dict:
        d = asdict(self)
        return {k: list(v) if isinstance(v, tuple) else v for k, v in d.items()}

    def spec_hash(self) -> str:
        """Hash of everything that determines the runs (not the name or the timeout)."""
        d = self.to_dict()
        d.pop("name"), d.pop("run_timeout_s")
        return run_id_of(d)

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
        """All runs, ordered payload, margins, tau limit, planner, draw, repetition."""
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
                                                gridpoints=self.gridpoints, allow_direct=self.allow_direct).to_dict()
                                rid = run_id_of(task)
                                if rid in seen:        # identical task (e.g. repeated grid point): run once
                                    continue
                                seen.add(rid)
                                out.append(Run(rid, len(out), draw, rep, task))
        return out


SPEC_DIR = Path(__file__).with_name("sweeps")


def load_spec(name_or_path, **overrides) -> SweepSpec:
    """A spec from a TOML path or a shipped name (``default``, ``small``), with overrides applied."""
    p = Path(str(name_or_path))
    if not p.exists() and (SPEC_DIR / f"{name_or_path}.toml").exists():
        p = SPEC_DIR / f"{name_or_path}.toml"
    return SweepSpec.from_toml(p).with_overrides(**overrides)


@dataclass(frozen=True)
class ExperimentKey:
    """What one OMPL experiment groups: payload x margin setting x torque limit."""

    payload_kg: float
    margins: str
    tau_limit_nm: float

    @property
    def name(self) -> str:
        return f"lift_{self.payload_kg:g}kg_{self.margins}_{self.tau_limit_nm:g}Nm"


def experiment_key(record: dict) -> ExperimentKey:
    return ExperimentKey(float(record["payload_kg"]), str(record["margins"]), float(record["tau_limit_nm"]))


__all__ = ["SweepSpec", "Run", "run_id_of", "parse_payloads", "load_spec", "ExperimentKey", "experiment_key",
           "SPEC_DIR"]
