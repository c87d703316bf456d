"""Motion-validator segments per second, three ways, on the same random segments.

Segments from a random valid point (uniform in [-reach, reach]^2, ``default_rng([seed, 2])``) to a
point within ``SEGMENT_REACH_M`` of it (the RRTConnect range is about 0.34 m here), lift load case
(Justin, 10 kg, default margins): ``SegmentChecker.valid_xz_segment`` (pure Python),
``si.checkMotion`` through OMPL with ``ExactMotionValidator`` (``torso_planner.plan.ompl_adapter.space_information``), and batch ``SegmentChecker.valid_batch``.
"""
from __future__ import annotations

import math

import numpy as np

from torso_planner.model.load import Load
from torso_planner.model.margins import Margins
from torso_planner.model.torso import Torso
from torso_planner.workspace.workspace import Workspace
from torso_planner.plan.tcp_plan import segment_checker

from benchmarks.clock import timed

SEGMENT_REACH_M = 0.35
"""Longest segment [m]; lengths are ``SEGMENT_REACH_M * sqrt(u)``, u uniform (uniform in the disc)."""
PAYLOAD_KG = 10.0


def measure_segments(n_segments: int, seed: int) -> dict:
    """Segments/s and us/segment of each path, CPU/wall, the valid fraction and the mismatches vs the batch.

    Raises RuntimeError if fewer than ``n_segments`` valid start points are found.
    """
    from torso_planner.plan.ompl_adapter import space_information

    torso = Torso.justin()
    ws = Workspace(torso, Load.lift(PAYLOAD_KG), torso.tau_limits_nm, Margins())
    sc = segment_checker(ws)
    rng = np.random.default_rng([seed, 2])
    reach = torso.l2_m + torso.l3_m
    cand = rng.uniform(-reach, reach, size=(20 * n_segments + 1000, 2))
    starts = cand[np.asarray(ws.valid(cand), dtype=bool)][:n_segments]
    if starts.shape[0] < n_segments:
        raise RuntimeError(f"only {starts.shape[0]} valid start points for {n_segments} segments")
    ang = rng.uniform(-math.pi, math.pi, n_segments)
    ln = SEGMENT_REACH_M * np.sqrt(rng.random(n_segments))
    ends = starts + ln[:, None] * np.column_stack([np.sin(ang), np.cos(ang)])
    si, _, mv = space_information(ws, segments=sc)   # the planner's own OMPL set-up, exact motion validator
    s1, s2 = [], []
    for a, b in zip(starts.tolist(), ends.tolist()):
        x, y = si.allocState(), si.allocState()
        x[0:2] = a
        y[0:2] = b
        s1.append(x)
        s2.append(y)
    seg = [(a[0], a[1], b[0], b[1]) for a, b in zip(starts.tolist(), ends.tolist())]
    f = sc.valid_xz_segment
    check = si.checkMotion
    sc.valid_batch(starts[:4], ends[:4])                                # warm-up
    r_py, w_py, c_py = timed(lambda: [f(*s) for s in seg])
    r_om, w_om, c_om = timed(lambda: [check(a, b) for a, b in zip(s1, s2)])
    r_b, w_b, c_b = timed(lambda: sc.valid_batch(starts, ends))
    batch = np.asarray(r_b, dtype=bool)
    out = {"n_segments": n_segments, "max_length_m": SEGMENT_REACH_M, "valid_fraction": float(batch.mean()),
           "mismatches_py_vs_batch": int(np.count_nonzero(np.asarray(r_py) != batch)),
           "mismatches_ompl_vs_batch": int(np.count_nonzero(np.asarray(r_om) != batch)),
           "motion_validator_calls_counted": mv.n_checks}
    for name, w, c in (("valid_xz_segment", w_py, c_py), ("ompl_checkMotion", w_om, c_om), ("valid_batch", w_b, c_b)):
        out[name] = {"per_s": n_segments / w, "us_per_segment": w / n_segments * 1e6, "wall_s": w, "cpu_s": c}
    return out
