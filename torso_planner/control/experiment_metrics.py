"""The metrics of an experiment run: torque excursions, boundary penetrations, joint-limit excess, summary.

``torso_planner.control.experiments`` writes them as JSON (see its docstring, "Metrics").
"""
from __future__ import annotations

import numpy as np

from torso_planner.model.load import Load
from torso_planner.model.margins import Margins
from torso_planner.model.torso import Torso

from torso_planner.control.experiment_setup import TAU_LIMITS_NM
from torso_planner.control.repulsion import RepulsionField
from torso_planner.control.simulator import SimResult

MERGE_GAP_S = 0.05
"""Excursions of the same limit separated by less than this are merged into one [s]."""


def torque_excursions(result: SimResult, limits_nm=None, merge_gap_s: float = MERGE_GAP_S) -> list[dict]:
    """Every excursion of commanded tau2 or tau3 beyond its limit, as a list of dicts sorted by start.

    Runs of samples outside the same limit that are separated by less than ``merge_gap_s`` are one
    excursion (a chattering contact is one event, not hundreds). Each dict: ``torque``, ``limit``,
    ``limit_nm``, ``t_start_s``, ``t_end_s`` (first / last sample outside), ``span_s`` (t_end - t_start
    + dt), ``time_outside_s`` (samples outside x dt), ``peak_excess_nm`` [N m] and ``t_peak_s``.
    ``limits_nm``: ((tau2_lo, tau2_hi), (tau3_lo, tau3_hi)) [N m] (None: ``TAU_LIMITS_NM``).
    """
    limits_nm = TAU_LIMITS_NM if limits_nm is None else limits_nm
    out = []
    gap = max(1, int(round(merge_gap_s / result.dt_s)))
    for j, name in ((1, "tau2"), (2, "tau3")):
        lo, hi = limits_nm[j - 1]
        tau = result.tau_nm[:, j]
        for side, excess in (("min", lo - tau), ("max", tau - hi)):
            bad = excess > 0.0
            if not bad.any():
                continue
            edges = np.flatnonzero(np.diff(np.concatenate([[0], bad.astype(int), [0]])))
            runs = [[a, b] for a, b in zip(edges[::2], edges[1::2])]      # [first, one past last)
            merged = [runs[0]]
            for a, b in runs[1:]:
                if a - merged[-1][1] < gap:
                    merged[-1][1] = b
                else:
                    merged.append([a, b])
            for a, b in merged:
                k = a + int(np.argmax(excess[a:b]))
                out.append({"torque": name, "limit": f"{name}_{side}", "limit_nm": lo if side == "min" else hi,
                            "t_start_s": round(float(result.t_s[a]), 4), "t_end_s": round(float(result.t_s[b - 1]), 4),
                            "span_s": round(float((b - a) * result.dt_s), 4),
                            "time_outside_s": round(float(np.count_nonzero(bad[a:b]) * result.dt_s), 4),
                            "peak_excess_nm": round(float(excess[k]), 3), "t_peak_s": round(float(result.t_s[k]), 4)})
    return sorted(out, key=lambda e: e["t_start_s"])


def penetrations(result: SimResult, torso: Torso, load: Load, stride: int = 10) -> dict:
    """Max penetration [m] of each paper boundary (static load, Margins.none()) over the run (every ``stride`` step)."""
    ref = RepulsionField(torso, load, tau_limits_nm=torso.tau_limits_nm, margins=Margins.none(), implicit_load_fix=False)
    worst: dict[str, float] = {}
    for q in result.q[::stride, 1:]:
        for term in ref.evaluate(q).terms:
            worst[term.name] = max(worst.get(term.name, 0.0), -term.distance_f_m)
    return {k: round(max(v, 0.0), 5) for k, v in worst.items()}


def joint_limit_excess_deg(result: SimResult, torso: Torso) -> dict:
    """Largest excursion past each Table I bound (the simulated torso has no mechanical end stops) [deg]."""
    q2, q3 = result.q[:, 1], result.q[:, 2]
    (a0, a1), (b0, b1), (s0, s1) = torso.q2_range_rad, torso.q3_range_rad, torso.q23_range_rad
    ex = {"q2_min": a0 - q2, "q2_max": q2 - a1, "q3_min": b0 - q3, "q3_max": q3 - b1,
          "q2+q3_min": s0 - (q2 + q3), "q2+q3_max": (q2 + q3) - s1}
    return {k: round(float(np.degrees(v.max())), 3) for k, v in ex.items() if v.max() > 0}


def summarize(result: SimResult, torso: Torso, load: Load) -> dict:
    exc = torque_excursions(result, torso.tau_limits_nm)
    past = joint_limit_excess_deg(result, torso)
    status = result.status
    if status == "ok" and past:   # the simulation ran, but a real torso would have hit its end stops
        status = "ok, but past Table I: " + ", ".join(f"{k} by {v:g} deg" for k, v in past.items())
    return {"status": status, "duration_s": float(result.t_s[-1]), "dt_s": result.dt_s,
            "joint_limit_excess_deg": past,
            "max_penetration_m": penetrations(result, torso, load),
            "torque_excursions": exc,
            "max_torque_excess_nm": {n: max([e["peak_excess_nm"] for e in exc if e["torque"] == n], default=0.0)
                                     for n in ("tau2", "tau3")},
            "time_outside_torque_limits_s": round(sum(e["time_outside_s"] for e in exc), 4),
            "max_abs_tau_nm": [round(float(v), 2) for v in np.abs(result.tau_nm[:, 1:]).max(axis=0)],
            "max_repulsive_force_n": round(float(np.hypot(*result.f_rep_n.T).max()), 2),
            "max_user_force_n": round(float(np.hypot(*result.f_ext_n.T).max()), 2),
            "dissipated_j": round(result.dissipated_j, 4),
            "base_dissipated_j": round(result.base_dissipated_j, 4),
            "active_fraction": round(float(result.active.mean()), 4)}
