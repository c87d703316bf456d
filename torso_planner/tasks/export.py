"""Write a lift result: trajectory CSV, JSON sidecar (robot description, limits, margins, planner, timings), figures.

The sidecar's ``robot`` is the full description of the robot the lift was planned with (the table
of a robot file, the task's torque limit applied), so ``torso check`` re-verifies against it. The
sidecar records every resolved number, never a word like "default": its ``task`` holds the
torque-rate limit that was applied (a number or null), and ``robustness`` the payload tolerance
[kg] (and the interval), the force margin [N], the headroom [N m] and the torque-rate limit
[N m/s] that the retiming of the payload-carrying phases applied (``sidecar_task``,
``robustness_record``). In a
scene it also records the full scene table (``scene``), the phases, the payload hold of each held
motion phase (``holds``) and the collision re-check (``collision``); ``scene_side.png`` is the
scene's side view with the planned TCP paths.

Every file is written atomically. The sidecar is written last and removed first, so a directory
never pairs a new CSV with an old sidecar; outputs of an earlier run that this run does not
produce (e.g. the CSV and figures of a success, after a failure) are removed.
"""
from __future__ import annotations

import json
import platform
from dataclasses import asdict
from pathlib import Path

from torso_planner.files import write_text_atomic

from torso_planner.tasks import figures
from torso_planner.model.robot_file import torso_to_dict
from torso_planner.tasks.scene_lift import collision_model
from torso_planner.verify.holds import hold_to_dict
from torso_planner.verify.sidecar import phases_of
from torso_planner.tasks.load_transfer import RAMP_PEAK_SLOPE


OUTPUT_FILES = ("trajectory.csv", "trajectory.json", "workspace.png", "torques.png", "joints.png", "scene_side.png",
                "paper_fig3.png", "paper_fig4.png", "capability.png", "capability_top.png", "capability.csv",
                "execution.gif", "view.html")
"""Every file ``torso lift`` / ``torso demo`` may write into its output directory."""


def task_scene(result):
    """The result's scene (``torso_planner.world.Scene``) or None for the empty world."""
    return result.task.scene_obj()


def sidecar_task(task) -> dict:
    """The task as the sidecar records it: ``LiftTask.to_dict`` with the torque-rate limit resolved
    (``LiftTask.torque_rate_nm_s``: the number applied, or None for none) instead of "default"."""
    d = task.to_dict()
    d["torque_rate_limit_nm_s"] = task.torque_rate_nm_s
    return d


def robustness_record(task) -> dict:
    """The robustness the retiming applied to the payload-carrying phases, every number resolved
    (``LiftTask.robustness``; a nominal task: tolerance, force margin and headroom 0)."""
    r = task.robustness()
    return {"robust": task.robust, "payload_kg": task.payload_kg,
            "payload_tolerance_kg": task.payload_tolerance_applied_kg(),
            "payload_lo_kg": r.payload_lo_kg, "payload_hi_kg": r.payload_hi_kg,
            "force_margin_n": r.force_margin_n, "headroom_nm": r.headroom_nm,
            "torque_rate_limit_nm_s": task.torque_rate_nm_s,
            "load_transfer": {"dwell_s": task.grasp_dwell_s, "ramp_s": task.grasp_dwell_s,
                              "ramp": "smoothstep 3u^2 - 2u^3 over the whole dwell (tasks.load_transfer)",
                              "peak_rate_factor": RAMP_PEAK_SLOPE}}


def clear_outputs(out: Path, written) -> None:
    """Remove the sidecar first, then every file of ``OUTPUT_FILES`` this run does not write (``written``)."""
    (out / "trajectory.json").unlink(missing_ok=True)
    for name in OUTPUT_FILES:
        if name not in written:
            (out / name).unlink(missing_ok=True)


def finish_outputs(out: Path, table, sidecar: dict, files: dict, figures_of: dict) -> dict:
    """Write ``table`` as ``trajectory.csv`` (None: nothing), the figures (``figures_of``: {kind:
    callable(path) -> path} by file name) and, last, the sidecar with the csv record; return {kind: path}."""
    if table is not None:
        files["csv"] = str(table.write_csv(out / "trajectory.csv"))
        sidecar["csv"] = {"file": "trajectory.csv", "rows": len(table),
                          "rate_hz": round((len(table) - 1) / max(table.duration_s, 1e-9), 3)}
    for name, (kind, draw) in figures_of.items():
        files[kind] = str(draw(out / name))
    sidecar["files"] = {k: Path(v).name for k, v in files.items()}
    jpath = out / "trajectory.json"
    write_text_atomic(jpath, json.dumps(sidecar, indent=2, default=str))
    files["json"] = str(jpath)
    return files


def table_figures(table, torso) -> dict:
    """The figures of a trajectory table: torques against the limits, joint speeds against theirs."""
    return {"torques.png": ("torques_png", lambda p: figures.torque_figure(table, torso.tau_limits_nm, p)),
            "joints.png": ("joints_png", lambda p: figures.joints_figure(table, torso.speed_limits_rad_s, p))}


def export_result(result, out_dir, *, figures_too: bool = True, also_written=()) -> dict:
    """Write ``trajectory.csv``, ``trajectory.json`` and (if ok) the figures; return {kind: path}.

    ``also_written``: names of further files of ``OUTPUT_FILES`` the caller writes next (kept).
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    written = {"trajectory.json", *also_written}
    if result.table is not None:
        written.add("trajectory.csv")
    if figures_too:
        written.add("workspace.png")
        if task_scene(result) is not None:
            written.add("scene_side.png")
        if result.table is not None:
            written |= {"torques.png", "joints.png"}
    clear_outputs(out, written)
    task = result.task
    torso = task.torso_model()
    files = {}
    sidecar = {
        "summary": result.summary(),
        "task": sidecar_task(task),
        "robot": torso_to_dict(torso),
        "model": {k: (list(v) if isinstance(v, tuple) else v) for k, v in asdict(torso).items()},
        "margins": task.margins_obj().as_dict(),
        "robustness": robustness_record(task),
        "tau_limits_nm": [list(t) for t in torso.tau_limits_nm],
        "planner": {"name": task.planner, "seed": task.seed, "time_limit_s": task.time_limit_s},
        "retime": {"gridpoints": task.gridpoints, "scheme": "Interpolation", "parametrizer": "ParametrizeConstAccel"},
        "verification": [{"phase": p.name, "ok": None if p.verify is None else p.verify.ok,
                          "n_samples": None if p.verify is None else p.verify.n_samples,
                          "max_tau_ratio": None if p.verify is None else list(p.verify.tau_ratios)}
                         for p in result.phases],
        "environment": {"python": platform.python_version(), "machine": platform.machine()},
    }
    sc = task_scene(result)
    if sc is not None:
        sidecar["scene"] = sc.as_dict()
        sidecar["phases"] = list(phases_of(task.scene, task.place))
        sidecar["holds"] = {k: hold_to_dict(h) for k, h in (result.holds or {}).items()}
        sidecar["held_box"] = collision_model(task).held_box_dict()
        sidecar["collision"] = None if result.collision is None else {
            "ok": result.collision.ok, "min_clearance_m": result.collision.min_clearance_m,
            "min_evaluated_m": result.collision.min_evaluated_m,
            "required_m": result.collision.required_m, "per_phase_min_m": result.collision.per_phase}
    draw = {}
    if figures_too:
        draw["workspace.png"] = ("workspace_png", lambda p: figures.workspace_figure(result, p))
        if sc is not None:
            draw["scene_side.png"] = ("scene_side_png", lambda p: figures.scene_figure(result, p))
        if result.table is not None:
            draw.update(table_figures(result.table, torso))
    return finish_outputs(out, result.table, sidecar, files, draw)
