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

Every key is checked (``torso_planner.sweep.spec_keys``): an error names the key.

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

from dataclasses import dataclass, fields, replace
from itertools import product
from pathlib import Path

import numpy as np

from torso_planner.errors import InvalidInputError
from torso_planner.tasks.lift import LiftTask
from torso_planner.tasks.lift_task import object_position
from torso_planner.plan.registry import OPTIMIZING

from torso_planner.sweep.run_spec import ExecutionDraw, Run, run_id_of
from torso_planner.sweep.spec_file import read_spec_table, shipped_specs
from torso_planner.sweep.spec_keys import MAX_RUNS, NAME_PATTERN, normalize_fields, parse_payloads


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
        normalize_fields(self)          # torso_planner.sweep.spec_keys: type, range, normal form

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
        """All runs, ordered payload, margins, tau limit, planner (and objective), draw, repetition (draw =
        scene case for a sweep with scenes; ids as in the module docstring)."""
        cases, pairs = self._scene_cases, self.planner_objectives()
        per_payload = len(cases) or (self.draws if self.positions == "random"
                                     else len(self.distances_m) * len(self.azimuths_deg))
        n = (len(self.payloads_kg) * len(self.margins) * len(self.tau_limits_nm) * len(pairs)
             * self.repetitions * per_payload)
        if n > MAX_RUNS:
            raise InvalidInputError("sweep", f"{n} runs; at most {MAX_RUNS} (fewer payloads, "
                                    f"{'scenes' if cases else 'draws'} or planners)")
        out: list[Run] = []
        seen: set[str] = set()
        for ip, payload in enumerate(self.payloads_kg):
            places = ([(k, *object_position(*c.table["object"]["centre_m"][:2]), c) for k, c in enumerate(cases)]
                      or [(k, d, a, None) for k, d, a in self.positions_for(ip)])
            for margins, tau, (planner, objective) in product(self.margins, self.tau_limits_nm, pairs):
                for (draw, dist, az, case), rep in product(places, range(self.repetitions)):
                    task = LiftTask(object_distance_m=dist, payload_kg=payload, object_azimuth_deg=az,
                                    tau_limit_nm=tau, margins=margins, planner=planner,
                                    seed=self.planner_seed(draw, rep), time_limit_s=self.time_limit_s,
                                    gridpoints=self.gridpoints, allow_direct=self.allow_direct, robust=self.robust,
                                    payload_tolerance_kg=self.payload_tolerance * payload if self.robust else None,
                                    objective=objective,          # the task checks an objective against its scene
                                    scene=case.table if objective else None).to_dict()
                    task.pop("scene", None), task.pop("place", None)    # hashed without the scene's table
                    ident = {"task": task}
                    if case is not None:
                        ident["scene"] = {"sha": case.sha, "place": case.place}
                    ex = self.execution_draw(draw, rep, ip, payload, task["seed"]).to_dict() if self.execute else None
                    if ex is not None:
                        ident["execution"] = ex
                    rid = run_id_of(ident if len(ident) > 1 else task)
                    if rid in seen:        # an identical task (a repeated grid point or scene): run once
                        continue
                    seen.add(rid)
                    if case is not None:
                        task = dict(task, scene=case.table, place=case.place or None)
                    out.append(Run(rid, len(out), draw, rep, task, ex, None if case is None else case.meta()))
        return out

    def planner_objectives(self) -> tuple[tuple[str, str | None], ...]:
        """(planner, objective or None) of the runs, in order: every optimizing planner once per objective
        (the listed order), every feasibility planner (and every planner without ``objectives``) once with None."""
        out = []
        for p in self.planners:
            objs = self.objectives if (self.objectives and p in OPTIMIZING) else (None,)
            out.extend((p, o) for o in objs)
        return tuple(out)


_SCENE_KEYS = ("scenes", "families", "place")
"""The spec keys of the scenes (replaced by the scene cases' content hashes in ``spec_hash``)."""
_POSITION_KEYS = ("positions", "draws", "distance_range_m", "azimuth_range_deg", "distances_m", "azimuths_deg",
                  "paired")
"""The spec keys of the empty-world object positions (not used, and not hashed, by a sweep with scenes)."""

_EXECUTE_KEYS = ("execute", "execute_payload_error", "execute_delay_ms", "execute_noise_q_rad",
                 "execute_noise_dq_rad_s")
"""The spec keys of the execution (left out of the hash of a spec that does not execute)."""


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


__all__ = ["SweepSpec", "load_spec"]
