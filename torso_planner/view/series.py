"""The time-series panel and the summary of a view: torques, speeds and torque rate against their limits.

All from the file's own columns: tau2, tau3 (the predicted motor torques it records), the joint
speeds dq1..dq3 and the torque rate d tau/dt by finite differences of those columns between
consecutive samples. The curves keep every extreme of the file: beyond ``MAX_POINTS`` samples a
series is reduced to the minimum and maximum of each of ``MAX_POINTS // 2`` equal runs of samples.
The smallest torque margin is the least distance of a recorded torque to its limit,
min over samples and motors of min(hi - tau, tau - lo) [N m] (negative: beyond the limit).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from torso_planner.view.source import ViewSource

MAX_POINTS = 2000
"""Most points of one drawn curve."""


def envelope(values: np.ndarray, max_points: int = MAX_POINTS) -> np.ndarray:
    """Sorted row indices of ``values`` (K,) that keep the minimum and maximum of each of
    max_points // 2 runs of equal length (all K rows when K <= max_points), with the first and last row."""
    k = len(values)
    if k <= max_points:
        return np.arange(k)
    runs = max(1, max_points // 2)
    size = -(-k // runs)
    v = np.concatenate([values, np.full(runs * size - k, values[-1])]).reshape(runs, size)
    base = np.arange(runs) * size
    keep = np.concatenate([[0, k - 1], base + v.argmin(axis=1), base + v.argmax(axis=1)])
    return np.unique(np.minimum(keep, k - 1))


@dataclass(frozen=True)
class TorqueMargin:
    """The smallest distance of a recorded torque to its limit.

    Attributes:
        margin_nm: the distance [N m] (negative beyond the limit).
        row: the sample; t_s: its time [s]; motor: "tau2" or "tau3"; phase: its phase;
        tau_nm: the torque there [N m]; limit_nm: the limit it is nearest [N m].
    """

    margin_nm: float
    row: int
    t_s: float
    motor: str
    phase: str
    tau_nm: float
    limit_nm: float


def smallest_torque_margin(src: ViewSource) -> TorqueMargin:
    """The ``TorqueMargin`` of ``src``'s recorded tau2, tau3 against its torque limits."""
    tab = src.table
    best = None
    for j, name in enumerate(("tau2", "tau3")):
        lo, hi = src.tau_limits_nm[j]
        tau = tab.tau[:, j]
        m = np.minimum(hi - tau, tau - lo)
        r = int(np.argmin(m))
        if best is None or m[r] < best.margin_nm:
            lim = hi if hi - tau[r] <= tau[r] - lo else lo
            best = TorqueMargin(float(m[r]), r, float(tab.t_s[r]), name, str(tab.phase[r]), float(tau[r]), float(lim))
    return best


def torque_rate(t_s: np.ndarray, tau: np.ndarray) -> np.ndarray:
    """(K, 2) d tau/dt [N m/s] of (K, 2) torques at (K,) times [s]: the difference quotient to the
    next sample (the last row repeats the one before; zeros for a single sample)."""
    if len(t_s) < 2:
        return np.zeros_like(tau)
    r = np.diff(tau, axis=0) / np.diff(t_s)[:, None]
    return np.vstack([r, r[-1:]])


def _curve(t_s: np.ndarray, v: np.ndarray, digits: int) -> dict:
    keep = envelope(v)
    return {"t": np.round(t_s[keep], 4).tolist(), "v": np.round(v[keep], digits).tolist()}


def series_data(src: ViewSource) -> dict:
    """The curves and limits of the time-series panel (JSON-ready: lists of numbers).

    Keys: tau2, tau3 ({"t": [s], "v": [N m]}), dq1..dq3 ([deg/s]), rate2, rate3 ([N m/s]),
    tau_limits_nm, speed_limits_deg_s (3,), torque_rate_limit_nm_s (or None)."""
    tab = src.table
    t = tab.t_s
    out = {"tau2": _curve(t, tab.tau[:, 0], 2), "tau3": _curve(t, tab.tau[:, 1], 2)}
    for j in range(3):
        out[f"dq{j + 1}"] = _curve(t, np.degrees(tab.dq[:, j]), 2)
    rate = torque_rate(t, tab.tau)
    out["rate2"], out["rate3"] = _curve(t, rate[:, 0], 1), _curve(t, rate[:, 1], 1)
    out["tau_limits_nm"] = [list(map(float, p)) for p in src.tau_limits_nm]
    out["speed_limits_deg_s"] = [math.degrees(v) for v in src.torso.speed_limits_rad_s]
    out["torque_rate_limit_nm_s"] = src.torque_rate_limit_nm_s
    return out


def phase_spans(src: ViewSource) -> list[dict]:
    """Each run of one phase in the file: {"name", "row" (first sample), "t0_s", "t1_s", "payload_kg"
    (the largest payload of the run)}."""
    tab = src.table
    ph = tab.phase
    starts = np.concatenate([[0], np.flatnonzero(ph[1:] != ph[:-1]) + 1])
    stops = np.concatenate([starts[1:], [len(ph)]])
    return [{"name": str(ph[a]), "row": int(a), "t0_s": float(tab.t_s[a]), "t1_s": float(tab.t_s[b - 1]),
             "payload_kg": float(tab.payload_kg[a:b].max())} for a, b in zip(starts, stops)]
