"""Files of an execution: the executed trajectory (CSV), its metrics (JSON) and the model (MJCF).

The executed CSV has the trajectory-file format of ``torso_planner.verify.table`` (so
``TrajectoryTable.read_csv`` reads it: t_s, phase, payload_kg = the *attached* payload, x_m, z_m =
the executed TCP, q/dq/ddq = the executed joints, tau2_nm, tau3_nm = the *applied* motor torques),
followed by the columns ``EXTRA_COLUMNS``: the applied tau1, the unclipped commands, the
feedforward, the desired q1..q3 and TCP, and one 0/1 saturation flag per motor; with the safety
layer (``--repulsion``) also ``SAFETY_COLUMNS``: the torque it added per motor and the distance to
the nearest workspace boundary. ``read_executed_csv`` reads every part back. Every file is
written atomically.

``recorded_robot`` reads the robot a trajectory file was planned with from its sidecar
(``trajectory.json`` next to it, written by ``torso lift``; only its robot is read here, the rest is
``torso check``'s, ``torso_planner.verify.sidecar``), which ``torso execute`` runs it on
when no ``--torso`` is given; ``recorded_contact_scene`` reads the scene it records (with
``torso_planner.verify.sidecar.read_sidecar``) as the execution's contact check.
"""
from __future__ import annotations

import csv
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from torso_planner.files import atomic_output, write_text_atomic
from torso_planner.errors import TorsoError, TrajectoryFileError
from torso_planner.model.robot_file import torso_from_dict
from torso_planner.model.torso import Torso
from torso_planner.verify.table import COLUMNS, TrajectoryTable

from torso_planner.execute.scene_geoms import ContactScene
from torso_planner.execute.simulate import ExecutionResult
from torso_planner.verify.sidecar import load_sidecar_json, read_sidecar

EXTRA_COLUMNS = ("tau1_nm", "tau1_cmd_nm", "tau2_cmd_nm", "tau3_cmd_nm", "tau1_ff_nm", "tau2_ff_nm", "tau3_ff_nm",
                 "q1_plan_rad", "q2_plan_rad", "q3_plan_rad", "x_plan_m", "z_plan_m",
                 "sat_tau1", "sat_tau2", "sat_tau3")
"""Columns after the trajectory-file columns (units in the names; sat_*: 1 where that motor's command was clipped)."""
SAFETY_COLUMNS = ("tau1_safety_nm", "tau2_safety_nm", "tau3_safety_nm", "boundary_distance_m")
"""Columns after ``EXTRA_COLUMNS`` of an execution with the safety layer (the torque it added [N m], d_min [m])."""


@dataclass(frozen=True)
class ExecutedFile:
    """An executed-trajectory CSV read back.

    Attributes:
        table: the trajectory-file part (``TrajectoryTable.read_csv``).
        extra: {column: (K,) array} of ``EXTRA_COLUMNS`` (and ``SAFETY_COLUMNS`` when the file has them).
    """

    table: TrajectoryTable
    extra: dict


def write_executed_csv(result: ExecutionResult, path) -> Path:
    """Write ``result`` as the executed CSV (see the module docstring); returns the path."""
    path = Path(path)
    t = result.to_table()
    sat = result.saturated.astype(int)
    safety = result.repulsion is not None and result.tau_safety is not None
    with atomic_output(path) as tmp, open(tmp, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(COLUMNS + EXTRA_COLUMNS + (SAFETY_COLUMNS if safety else ()))
        for k in range(len(t)):
            w.writerow([f"{t.t_s[k]:.9f}", t.phase[k], f"{t.payload_kg[k]:.12g}",
                        *(f"{v:.9g}" for v in t.tcp[k]), *(f"{v:.12g}" for v in t.q[k]),
                        *(f"{v:.12g}" for v in t.dq[k]), *(f"{v:.12g}" for v in t.ddq[k]),
                        *(f"{v:.6f}" for v in t.tau[k]),
                        f"{result.tau_applied[k, 0]:.6f}", *(f"{v:.6f}" for v in result.tau_cmd[k]),
                        *(f"{v:.6f}" for v in result.tau_ff[k]), *(f"{v:.12g}" for v in result.q_plan[k]),
                        *(f"{v:.9g}" for v in result.tcp_plan[k]), *(str(v) for v in sat[k]),
                        *((*(f"{v:.6f}" for v in result.tau_safety[k]), f"{result.boundary_distance_m[k]:.9g}")
                          if safety else ())])
    return path


def read_executed_csv(path) -> ExecutedFile:
    """Read an executed CSV: the trajectory part with ``TrajectoryTable.read_csv``, the extra columns here.

    Raises ``TrajectoryFileError`` naming the file, line and column of a bad cell.
    """
    path = Path(path)
    table = TrajectoryTable.read_csv(path)
    try:
        with path.open(newline="", encoding="utf-8-sig") as fh:
            rows = csv.reader(fh)
            header = [h.strip() for h in next(rows)]
            missing = [c for c in EXTRA_COLUMNS if c not in header]
            if missing:
                raise TrajectoryFileError(path, f"not an executed trajectory: missing column(s) {', '.join(missing)}")
            cols = EXTRA_COLUMNS + (SAFETY_COLUMNS if all(c in header for c in SAFETY_COLUMNS) else ())
            idx = [header.index(c) for c in cols]
            vals = []
            for r in rows:
                if not any(c.strip() for c in r):
                    continue
                try:
                    vals.append([float(r[i]) for i in idx])
                except ValueError as exc:
                    raise TrajectoryFileError(path, f"line {rows.line_num}: not a number: {exc}") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise TrajectoryFileError(path, f"cannot read: {exc}") from exc
    data = np.asarray(vals, dtype=float).reshape(-1, len(cols))
    if data.shape[0] != len(table):
        raise TrajectoryFileError(path, f"{data.shape[0]} rows of extra columns for {len(table)} samples")
    if not np.isfinite(data).all():
        raise TrajectoryFileError(path, "NaN or inf in the extra columns")
    return ExecutedFile(table=table, extra={c: data[:, j] for j, c in enumerate(cols)})


def recorded_robot(csv_path) -> tuple[Torso | None, Path]:
    """(robot, sidecar path): the robot the sidecar next to ``csv_path`` records, None without a sidecar
    (or one that records no robot).

    The sidecar's ``robot`` table (the full description the run planned with, ``torso_from_dict``),
    else its task's ``torso`` (a robot table, or a shipped name or robot file, which must still
    resolve). Raises ``TrajectoryFileError`` naming the sidecar when it is not readable JSON or its
    robot is not a valid robot.
    """
    doc, path = load_sidecar_json(csv_path)
    if doc is None:
        return None, path
    robot, key = doc.get("robot"), "robot"
    if robot is None:
        task = doc.get("task")
        robot, key = (task.get("torso") if isinstance(task, dict) else None), "task.torso"
    if robot is None:
        return None, path
    try:
        if isinstance(robot, dict):
            return torso_from_dict(robot, key), path
        if isinstance(robot, str) and robot.strip():
            return Torso.load(robot), path
    except (TorsoError, OSError) as exc:
        raise TrajectoryFileError(path, f"the recorded robot is not valid: {exc} (choose one with --torso)") from None
    raise TrajectoryFileError(path, f"{key} must be a robot table, a robot name or a robot file, got "
                                    f"{json.dumps(robot)[:60]}")


def recorded_contact_scene(csv_path, torso: Torso) -> ContactScene | None:
    """The contact check of the task the sidecar next to ``csv_path`` records, executed on ``torso``:
    its scene, the robot's collision solids and the holds (``ContactScene.of_sidecar``); None without a
    sidecar or when it records no scene (the empty world). Raises ``TrajectoryFileError`` naming the
    sidecar when it is not valid or its scene, phases and holds do not fit together."""
    doc, path = load_sidecar_json(csv_path)
    task = None if doc is None else doc.get("task")
    if doc is None or (doc.get("scene") is None and not (isinstance(task, dict) and task.get("scene"))):
        return None
    side = read_sidecar(csv_path)
    try:
        return ContactScene.of_sidecar(side, torso)
    except TorsoError as exc:
        raise TrajectoryFileError(path, f"the recorded scene task cannot be checked for contacts: {exc}") from None


def write_metrics_json(result: ExecutionResult, path, **extra) -> Path:
    """Write ``result.summary()`` (plus ``extra`` keys) as JSON; returns the path."""
    doc = dict(result.summary(), **extra)
    return write_text_atomic(path, json.dumps(doc, indent=2, allow_nan=False) + "\n")


def write_mjcf(result: ExecutionResult, path) -> Path:
    """Write the MJCF the execution ran on (the plant, with its friction; payload 0 before the grasp)."""
    return write_text_atomic(path, result.mjcf)


__all__ = ["write_executed_csv", "read_executed_csv", "write_metrics_json", "write_mjcf", "recorded_robot",
           "recorded_contact_scene", "ExecutedFile",
           "EXTRA_COLUMNS", "SAFETY_COLUMNS"]
