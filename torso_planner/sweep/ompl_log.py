"""OMPL benchmark log files of a sweep, in the grammar OMPL's ``ompl_benchmark_statistics`` reads.

One log per experiment = payload x margin setting x torque limit (x scene label x place target in
a sweep with scenes: ``ExperimentKey``); the planners are the log's planners, each run of the
sweep is one run line, the run metrics are run properties, and the sweep parameters are experiment
properties. In a sweep with scenes the payload, the scene label (family or listed scene), its
family, the place target and the number of scene cases are experiment properties, and every run
also carries the payload, the scene's family, seed, each family parameter, content hash and file
as run properties (``SCENE_RUN_PROPERTIES``), so the database splits by any of them. In a sweep with
``objectives`` a log's planner is the planner and objective ("BITstar/duration",
``sweep_records.planner_label``; a feasibility planner keeps its name), the experiment properties
list the objectives and every run carries its ``objective`` (``OBJECTIVE_RUN_PROPERTIES``). Convert them into Planner
Arena's SQLite database with the script that ships with the ompl wheel::

    python -m ompl.ompl_benchmark_statistics out/sweep/ompl/*.log -d out/sweep/sweep.db

Grammar (read from ompl 2.0.1's ``_benchmark_statistics.readBenchmarkLog``): a version line,
``Experiment <name>`` (the name is the last token: no spaces), ``<k> experiment properties`` and
k lines ``<name> <TYPE> = <value>``, ``Running on <host>``, ``Starting at <date time>``, the setup
text between ``<<<|`` and ``|>>>`` lines, an optional cpu-info block, ``<seed> is the random seed``,
``<t> seconds per run``, ``<m> MB per run``, ``<n> runs per planner`` (optional),
``<s> seconds spent to collect the data``, ``<e> enum type`` + e lines ``name|value0|value1...``,
``<P> planners``, then per planner: its name, ``<c> common properties`` + c lines, ``<m>
properties for each run`` + m lines ``<name words> <TYPE>``, ``<r> runs`` + r lines of values each
followed by ``"; "``, and a line ``.``. Empty, ``nan`` and ``inf`` values become NULL.

Conventions: ``time`` is the end-to-end lift time (``total_s``: grasp search, both plans,
retiming, verification) and ``solved`` the lift's success, so Planner Arena's views rank planners
by lift success and time; ``lift status`` is an ENUM over ``LIFT_STATUSES``. A log is rewritten
from the store (the run count is in its header, so it cannot be appended), which is cheap and
done at the end of every sweep session, partial or not.
"""
from __future__ import annotations

import datetime as _dt
import logging
import math
import os
import platform
import re
import socket
import subprocess
import sys
from collections import defaultdict
from dataclasses import dataclass
from importlib.metadata import version
from pathlib import Path

from torso_planner.errors import BackendError
from torso_planner.files import write_text_atomic
from torso_planner.status import Status

from torso_planner.sweep.engine import _POSITION_KEYS, _SCENE_KEYS, SweepSpec
from torso_planner.sweep.records import RUN_STATUSES, planner_label
from torso_planner.sweep.scenes import FAMILY_PARAMETERS

log = logging.getLogger(__name__)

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


def experiment_key(record: dict) -> ExperimentKey:
    """The experiment a sweep record belongs to (its scene and place: "" when not strings)."""
    text = [v if isinstance(v := record.get(k, ""), str) else "" for k in ("scene", "place")]
    return ExperimentKey(float(record["payload_kg"]), str(record["margins"]), float(record["tau_limit_nm"]), *text)


LIFT_STATUSES = tuple(s.value for s in Status) + RUN_STATUSES
"""Values of the ``lift status`` ENUM, in enum order (planner statuses, then run statuses)."""

ENUM_NAME = "lift_status"

# (log property "<name words> <TYPE>", record key, kind)
RUN_PROPERTIES: tuple[tuple[str, str, str], ...] = (
    ("time REAL", "total_s", "real"),
    ("solved BOOLEAN", "success", "bool"),
    ("lift status ENUM", "status", "enum"),
    ("status reason STRING", "reason", "text"),
    ("failed phase STRING", "failed_phase", "text"),
    ("plan time REAL", "plan_s", "real"),
    ("retime time REAL", "retime_s", "real"),
    ("verify time REAL", "verify_s", "real"),
    ("grasp time REAL", "grasp_s", "real"),
    ("wall time REAL", "wall_s", "real"),
    ("solution length REAL", "tcp_path_length_m", "real"),
    ("solution clearance REAL", "min_clearance_m", "real"),
    ("path clearance REAL", "path_min_clearance_m", "real"),
    ("grasp clearance REAL", "grasp_clearance_m", "real"),
    ("trajectory duration REAL", "duration_s", "real"),
    ("peak tau2 ratio REAL", "peak_tau2_ratio", "real"),
    ("peak tau3 ratio REAL", "peak_tau3_ratio", "real"),
    ("validity checks INTEGER", "n_validity_checks", "int"),
    ("direct phases INTEGER", "n_direct_phases", "int"),
    ("object distance REAL", "object_distance_m", "real"),
    ("object azimuth REAL", "object_azimuth_deg", "real"),
    ("grasp x REAL", "grasp_x_m", "real"),
    ("grasp z REAL", "grasp_z_m", "real"),
    ("seed INTEGER", "seed", "int"),
    ("draw INTEGER", "draw", "int"),
    ("repetition INTEGER", "repetition", "int"),
    ("run id STRING", "run_id", "text"),
)
"""Run properties of every planner, in column order; the database column is the name with
spaces turned into ``_`` (``plan_time``, ``peak_tau2_ratio``, ...)."""


SCENE_RUN_PROPERTIES = (("payload REAL", "payload_kg", "real"),
                        ("scene STRING", "scene", "text"),
                        ("scene name STRING", "scene_name", "text"),
                        ("scene family STRING", "scene_family", "text"),
                        ("scene seed INTEGER", "scene_seed", "int"),
                        ("place STRING", "place", "text"),
                        *((f"scene {p} REAL", f"scene_{p}", "real") for p in FAMILY_PARAMETERS),
                        ("scene sha STRING", "scene_sha", "text"),
                        ("scene file STRING", "scene_file", "text"),
                        ("motion phases INTEGER", "n_motion_phases", "int"),
                        ("straight invalid phases INTEGER", "n_straight_invalid", "int"))
"""Run properties added in a sweep with scenes (after ``RUN_PROPERTIES``): the payload, the scene
(label, name, family, seed, place target, every family parameter ``scene_<parameter>``, content
hash, file inside the output directory) and the motion phases with an invalid straight edge, so
that the database splits runs by any of them (``runs.scene_bin_size_m``, ...)."""


OBJECTIVE_RUN_PROPERTIES = (("objective STRING", "objective", "text"),)
"""Run property added in a sweep with ``objectives``: the run's OMPL objective ("-" for none)."""


def run_properties(spec: SweepSpec) -> tuple[tuple[str, str, str], ...]:
    """The run properties of a sweep's logs (``RUN_PROPERTIES``, plus ``SCENE_RUN_PROPERTIES`` with scenes
    and ``OBJECTIVE_RUN_PROPERTIES`` with objectives)."""
    return (RUN_PROPERTIES + (SCENE_RUN_PROPERTIES if spec.has_scenes else ())
            + (OBJECTIVE_RUN_PROPERTIES if spec.objectives else ()))


def _text(value) -> str:
    """A text value that cannot break the run line (no ';', no line breaks; empty -> '-')."""
    s = re.sub(r"[\r\n]+", " ", str(value)).replace(";", ",").strip()
    return s or "-"


def _value(value, kind: str) -> str:
    if kind == "text":
        return _text(value)
    if kind == "enum":
        return str(LIFT_STATUSES.index(value)) if value in LIFT_STATUSES else ""
    if kind == "bool":
        return "1" if value is True or value in (1, "1", "True", "true") else "0"
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return "nan"
    if kind == "int":
        return str(int(value))
    return repr(float(value))


def experiment_properties(spec: SweepSpec, key: ExperimentKey) -> list[tuple[str, str, str]]:
    """(name, TYPE, value) of one experiment: its own setting and the sweep's parameters."""
    dlo, dhi = spec.distance_range_m
    alo, ahi = spec.azimuth_range_deg
    own = [("payload_kg", "REAL", repr(float(key.payload_kg))),
           ("margins", "STRING", key.margins),
           ("tau_limit_nm", "REAL", repr(float(key.tau_limit_nm))),
           ("sweep_name", "STRING", spec.name),
           ("sweep_hash", "STRING", spec.spec_hash())]
    common = [("repetitions", "INTEGER", str(spec.repetitions)),
              ("time_limit_s", "REAL", repr(spec.time_limit_s)),
              ("gridpoints", "INTEGER", str(spec.gridpoints)),
              ("master_seed", "INTEGER", str(spec.seed))]
    if spec.has_scenes:                 # the object positions are the scenes': no position keys
        return own + common + scene_experiment_properties(spec, key)
    rnd = spec.positions == "random"
    return own + [
        ("positions", "STRING", spec.positions),
        ("draws", "INTEGER", str(spec.draws if rnd else len(spec.distances_m) * len(spec.azimuths_deg))),
        common[0],
        ("distance_min_m", "REAL", repr(dlo if rnd else min(spec.distances_m))),
        ("distance_max_m", "REAL", repr(dhi if rnd else max(spec.distances_m))),
        ("azimuth_min_deg", "REAL", repr(alo if rnd else min(spec.azimuths_deg))),
        ("azimuth_max_deg", "REAL", repr(ahi if rnd else max(spec.azimuths_deg)))] + common[1:]


def scene_experiment_properties(spec: SweepSpec, key: ExperimentKey) -> list[tuple[str, str, str]]:
    """The scene properties of one experiment of a sweep with scenes: its scene label (a family or a
    listed scene), place target, whether it is a family, and how many scene cases it has."""
    cases = [c for c in spec.scene_cases() if c.label == key.scene and c.place == key.place]
    family = cases[0].family if cases and all(c.family == cases[0].family for c in cases) else ""
    return [("scene", "STRING", key.scene or "-"), ("place", "STRING", key.place or "-"),
            ("scene_family", "STRING", family or "-"), ("scene_cases", "INTEGER", str(len(cases))),
            ("allow_direct", "BOOLEAN", "1" if spec.allow_direct else "0")] + \
        ([("objectives", "STRING", ",".join(spec.objectives))] if spec.objectives else [])


def _shown_params(spec: SweepSpec) -> dict:
    """The spec's keys for the log's setup text (a sweep with scenes without the unused position keys)."""
    d = spec.to_dict()
    for k in _POSITION_KEYS if spec.has_scenes else _SCENE_KEYS:
        d.pop(k)
    return d


def format_log(spec: SweepSpec, key: ExperimentKey, records: list[dict], *, date: str | None = None,
               host: str | None = None) -> str:
    """The text of one experiment's log (``records``: that experiment's runs, any planners)."""
    try:
        ompl_version = version("ompl")
    except Exception:  # noqa: BLE001 -- metadata is cosmetic here
        ompl_version = "0.0.0"
    by_planner: dict[str, list[dict]] = defaultdict(list)
    for r in records:
        by_planner[planner_label(r)].append(r)        # "BITstar/duration": one log planner per objective
    order = [p if o is None else f"{p}/{o}" for p, o in spec.planner_objectives()]
    planners = [p for p in order if p in by_planner] + sorted(set(by_planner) - set(order))
    counts = {len(by_planner[p]) for p in planners}
    props = experiment_properties(spec, key)
    date = date or _dt.datetime.now().strftime("%Y-%m-%d %H:%M:%S")
    out = [f"OMPL version {ompl_version}", f"Experiment {key.name}", f"{len(props)} experiment properties"]
    out += [f"{n} {t} = {v}" for n, t, v in props]
    out += [f"Running on {host or socket.gethostname()}", f"Starting at {date}",
            "<<<|",
            (f"Scene sweep {spec.name!r} (torso-planner torso_planner.sweep): scene {key.scene}"
             + (f", place on {key.place}" if key.place else "") + ", " if key.scene else
             f"Lift-from-floor sweep {spec.name!r} (torso-planner torso_planner.sweep): ")
            + f"payload {key.payload_kg:g} kg, margins {key.margins}, tau limit {key.tau_limit_nm:g} N m.",
            ("Each run: the pick (and place) phases planned in (q1, x, z) among the scene's obstacles with "
             "certified edges, TOPP-RA retiming and dense verification; time = end-to-end seconds, solved = task "
             "verified ok." if key.scene else
             "Each run: grasp-pose search, approach plan (upper body only), grasp, lift plan (with payload), "
             "TOPP-RA retiming and dense verification; time = end-to-end seconds, solved = lift verified ok."),
            f"Sweep parameters: {_shown_params(spec)}",
            "|>>>",
            "<<<|", f"{platform.platform()}; {platform.processor() or platform.machine()}; "
            f"{os.cpu_count()} cores", "|>>>",
            f"{spec.seed} is the random seed",
            f"{spec.run_timeout_s!r} seconds per run",
            "0.0 MB per run"]
    if len(counts) == 1:
        out.append(f"{counts.pop()} runs per planner")
    total = sum(float(r.get("wall_s") or 0.0) for r in records if isinstance(r.get("wall_s"), (int, float))
                and math.isfinite(r.get("wall_s")))
    out += [f"{total!r} seconds spent to collect the data",
            "1 enum type", "|".join((ENUM_NAME,) + LIFT_STATUSES),
            f"{len(planners)} planners"]
    props_run = run_properties(spec)
    for p in planners:
        runs = sorted(by_planner[p], key=lambda r: (int(r.get("index", 0)), r["run_id"]))
        out += [p, "1 common properties", f"time_limit_s = {spec.time_limit_s!r}",
                f"{len(props_run)} properties for each run"]
        out += [name for name, _, _ in props_run]
        out.append(f"{len(runs)} runs")
        for r in runs:
            out.append("".join(_value(r.get(k), kind) + "; " for _, k, kind in props_run))
        out.append(".")
    return "\n".join(out) + "\n"


def write_logs(spec: SweepSpec, records: list[dict], out_dir) -> list[Path]:
    """Write one ``<experiment>.log`` per experiment present in ``records`` to ``out_dir``; return the paths."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    groups: dict[ExperimentKey, list[dict]] = defaultdict(list)
    for r in records:
        groups[experiment_key(r)].append(r)
    order = sorted(groups, key=lambda k: (k.scene, k.place, k.margins, k.tau_limit_nm, k.payload_kg))
    paths = [write_text_atomic(out_dir / f"{key.name}.log", format_log(spec, key, groups[key])) for key in order]
    log.info("wrote %d OMPL logs to %s", len(paths), out_dir)
    return paths


def to_database(log_paths, db_path, *, python: str | None = None) -> Path:
    """Run OMPL's shipped ``ompl_benchmark_statistics`` on the logs (a subprocess) -> the SQLite file."""
    db_path = Path(db_path)
    if db_path.exists():
        db_path.unlink()
    cmd = [python or sys.executable, "-m", "ompl.ompl_benchmark_statistics", *map(str, log_paths), "-d", str(db_path)]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        raise BackendError("ompl_benchmark_statistics", f"exit code {proc.returncode}: {proc.stderr.strip()[-2000:]}")
    return db_path
