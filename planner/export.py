"""Write a lift result: trajectory CSV, JSON sidecar (model, limits, margins, planner, timings), figures."""
from __future__ import annotations

import json
import platform
from dataclasses import asdict
from pathlib import Path

from . import figures


def export_result(result, out_dir, *, figures_too: bool = True) -> dict:
    """Write ``trajectory.csv``, ``trajectory.json`` and (if ok) the figures; return {kind: path}."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    task = result.task
    torso = task.torso_model()
    files = {}
    if result.table is not None:
        files["csv"] = str(result.table.write_csv(out / "trajectory.csv"))
    sidecar = {
        "summary": result.summary(),
        "task": task.to_dict(),
        "model": {k: (list(v) if isinstance(v, tuple) else v) for k, v in asdict(torso).items()},
        "margins": task.margins_obj().as_dict(),
        "tau_limits_nm": [list(t) for t in torso.tau_limits_nm],
        "planner": {"name": task.planner, "seed": task.seed, "time_limit_s": task.time_limit_s},
        "retime": {"gridpoints": task.gridpoints, "scheme": "Interpolation", "parametrizer": "ParametrizeConstAccel"},
        "verification": [{"phase": p.name, "ok": None if p.verify is None else p.verify.ok,
                          "n_samples": None if p.verify is None else p.verify.n_samples,
                          "max_tau_ratio": None if p.verify is None else list(p.verify.tau_ratios)}
                         for p in result.phases],
        "environment": {"python": platform.python_version(), "machine": platform.machine()},
    }
    if result.table is not None:
        sidecar["csv"] = {"file": "trajectory.csv", "rows": len(result.table),
                          "rate_hz": round((len(result.table) - 1) / max(result.table.duration_s, 1e-9), 3)}
    if figures_too:
        files["workspace_png"] = str(figures.workspace_figure(result, out / "workspace.png"))
        if result.table is not None:
            files["torques_png"] = str(figures.torque_figure(result.table, torso.tau_limits_nm, out / "torques.png"))
            files["joints_png"] = str(figures.joints_figure(result.table, torso.speed_limits_rad_s, out / "joints.png"))
    sidecar["files"] = {k: Path(v).name for k, v in files.items()}
    jpath = out / "trajectory.json"
    jpath.write_text(json.dumps(sidecar, indent=2, default=str))
    files["json"] = str(jpath)
    return files
