"""Write the result of a task of moves: ``trajectory.csv``, its ``trajectory.json`` sidecar, figures.

The sidecar is the one ``torso check`` reads (``torso_planner.verify.sidecar``) with ``task.kind =
"moves"``: the task (its moves, every resolved number: the torque-rate limit applied, the
tolerance per phase), the robot description, the margins, the torque limits, the scene table the
task was planned in (the empty world's too: the floor is an obstacle there as well) and
``phase_loads``, the payload of every phase (a move's, a transfer's ramp) with its tolerance.
Files are written atomically, the sidecar last; outputs of an earlier run that this run does not
write are removed first (``torso_planner.tasks.export``'s rule).
"""
from __future__ import annotations

import platform
from pathlib import Path

from torso_planner.model.robot_file import torso_to_dict
from torso_planner.tasks.export import clear_outputs, finish_outputs, table_figures
from torso_planner.tasks.load_transfer import RAMP_PEAK_SLOPE
from torso_planner.verify.sidecar import MOVES_KIND


def sidecar_task(task) -> dict:
    """The task as its sidecar records it: ``Task.to_dict`` with ``kind``, the torque-rate limit
    resolved (a number or None) and the scene as a table."""
    d = task.to_dict()
    d["kind"] = MOVES_KIND
    d["torque_rate_limit_nm_s"] = task.torque_rate_nm_s
    if task.scene is None:
        d["scene"] = task.scene_obj().as_dict()
    return d


def export_task_result(result, out_dir, *, figures_too: bool = True) -> dict:
    """Write the files of a ``TaskResult`` into ``out_dir``; return {kind: path}."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    written = {"trajectory.json"}
    if result.table is not None:
        written.add("trajectory.csv")
        if figures_too:
            written |= {"torques.png", "joints.png"}
    clear_outputs(out, written)
    task = result.task
    torso = task.torso_model()
    m = task.margins_obj()
    files = {}
    sidecar = {
        "summary": result.summary(),
        "task": sidecar_task(task),
        "robot": torso_to_dict(torso),
        "margins": m.as_dict(),
        "robustness": {"robust": task.robust, "force_margin_n": m.force_margin_n if task.robust else 0.0,
                       "headroom_nm": m.tau_margin_nm if task.robust else 0.0,
                       "torque_rate_limit_nm_s": task.torque_rate_nm_s,
                       "load_transfer": {"dwell_s": task.transfer_dwell_s, "ramp_s": task.transfer_dwell_s,
                                         "ramp": "smoothstep 3u^2 - 2u^3 over the whole dwell (tasks.load_transfer)",
                                         "peak_rate_factor": RAMP_PEAK_SLOPE}},
        "phase_loads": [p.as_dict() for p in result.phase_loads],
        "tau_limits_nm": [list(t) for t in torso.tau_limits_nm],
        "scene": task.scene_obj().as_dict(),
        "planner": {"name": task.planner, "seed": task.seed, "time_limit_s": task.time_limit_s},
        "verification": [{"phase": p.name, "ok": None if p.verify is None else p.verify.ok,
                          "max_tau_ratio": None if p.verify is None else list(p.verify.tau_ratios)}
                         for p in result.phases],
        "environment": {"python": platform.python_version(), "machine": platform.machine()},
    }
    draw = table_figures(result.table, torso) if figures_too and result.table is not None else {}
    return finish_outputs(out, result.table, sidecar, files, draw)
