"""Validity checks per second, three ways, on the same random states.

``n_states`` states uniform in the reach box (``numpy.random.default_rng([seed, 1])``), lift load
case (Justin, 10 kg, default margins): ``si.isValid(state)`` through OMPL's ``SpaceInformation``
with the project's ``WorkspaceValidityChecker`` (the planner's set-up,
``torso_planner.plan.ompl_adapter.space_information``); ``Workspace.valid_xz`` in a plain loop; batch
``Workspace.valid`` on the (N, 2) array. The answers must agree (mismatch counts are reported).
"""
from __future__ import annotations

import numpy as np

from torso_planner.model.load import Load
from torso_planner.model.margins import Margins
from torso_planner.model.torso import Torso
from torso_planner.workspace.workspace import Workspace

from benchmarks.clock import timed

PAYLOAD_KG = 10.0


def measure_validity(n_states: int, seed: int) -> dict:
    """Checks/s and us/check of each path, CPU/wall, the valid fraction and the mismatches vs the batch."""
    from torso_planner.plan.ompl_adapter import reach_bounds, space_information

    torso = Torso.justin()
    ws = Workspace(torso, Load.lift(PAYLOAD_KG), torso.tau_limits_nm, Margins())
    lo, hi = reach_bounds(ws)
    rng = np.random.default_rng([seed, 1])
    pts = rng.uniform(lo, hi, size=(n_states, 2))
    si, checker, _ = space_information(ws)          # the planner's own OMPL set-up
    states = []
    for x, z in pts.tolist():
        st = si.allocState()
        st[0:2] = [x, z]
        states.append(st)
    is_valid = si.isValid
    xs, zs = pts[:, 0].tolist(), pts[:, 1].tolist()
    vxz = ws.valid_xz
    ws.valid(pts[:10])                                                  # warm-up
    r_ompl, w_ompl, c_ompl = timed(lambda: [is_valid(st) for st in states])
    r_xz, w_xz, c_xz = timed(lambda: [vxz(x, z) for x, z in zip(xs, zs)])
    ws.valid(pts)                                                       # warm (cell table for big batches)
    r_b, w_b, c_b = timed(lambda: ws.valid(pts))
    batch = np.asarray(r_b, dtype=bool)
    out = {
        "n_states": n_states, "load": ws.load.describe(), "margins": "default",
        "valid_fraction": float(batch.mean()),
        "mismatches_ompl_vs_batch": int(np.count_nonzero(np.asarray(r_ompl) != batch)),
        "mismatches_xz_vs_batch": int(np.count_nonzero(np.asarray(r_xz) != batch)),
        "checker_calls_counted": checker.n_checks,
    }
    for name, w, c in (("ompl_isValid", w_ompl, c_ompl), ("valid_xz_loop", w_xz, c_xz), ("batch_valid", w_b, c_b)):
        out[name] = {"per_s": n_states / w, "us_per_state": w / n_states * 1e6, "wall_s": w, "cpu_s": c}
    return out
