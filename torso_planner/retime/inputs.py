"""Validation of ``retime``'s arguments (shapes, finiteness, ranges), with messages that carry the data."""
from __future__ import annotations

import numpy as np

from torso_planner.errors import InvalidInputError
from torso_planner.validate import torque_limits


def as_waypoints(waypoints) -> np.ndarray:
    try:
        w = np.asarray(waypoints, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InvalidInputError("waypoints", f"expected numbers of shape (M, 3), got {type(waypoints).__name__}") from exc
    if w.ndim != 2 or w.shape[1] != 3 or w.shape[0] < 2:
        raise InvalidInputError("waypoints", f"expected shape (M, 3) with M >= 2 (q1, q2, q3) [rad], got shape {w.shape}")
    if not np.isfinite(w).all():
        bad = int(np.flatnonzero(~np.isfinite(w).all(axis=1))[0])
        raise InvalidInputError("waypoints", f"contains NaN or inf (first at row {bad}: {w[bad].tolist()})")
    return w


def path_parameter(w: np.ndarray, s) -> np.ndarray:
    if s is None:
        seg = np.linalg.norm(np.diff(w, axis=0), axis=1)
        if (seg <= 0.0).any():
            i = int(np.flatnonzero(seg <= 0.0)[0])
            raise InvalidInputError("waypoints", f"rows {i} and {i + 1} are identical ({w[i].tolist()}); "
                                                 "model a dwell as separate rest-to-rest segments")
        return np.concatenate([[0.0], np.cumsum(seg)]) / seg.sum()
    sv = np.asarray(s, dtype=float)
    if sv.shape != (w.shape[0],):
        raise InvalidInputError("s", f"expected shape ({w.shape[0]},) to match the waypoints, got {sv.shape}")
    if not np.isfinite(sv).all():
        raise InvalidInputError("s", "contains NaN or inf")
    if (np.diff(sv) <= 0.0).any():
        i = int(np.flatnonzero(np.diff(sv) <= 0.0)[0])
        raise InvalidInputError("s", f"must increase strictly, got s[{i}] = {sv[i]:g}, s[{i + 1}] = {sv[i + 1]:g}")
    return sv


def tau_limits(tau_limits_nm, backoff: float) -> np.ndarray:
    """(2, 2) limits (``torso_planner.validate.torque_limits``) shrunk by ``backoff`` on both sides [N m]."""
    lim = np.asarray(torque_limits(tau_limits_nm), dtype=float)
    shrunk = lim + np.array([backoff, -backoff])
    for j in range(2):
        if not shrunk[j, 0] < shrunk[j, 1]:
            raise InvalidInputError("tau_limits_nm", f"tau{j + 2} limits {lim[j].tolist()} N m leave no room after "
                                                     f"the {backoff:g} N m backoff")
    return shrunk


def positive3(value, name: str) -> np.ndarray:
    try:
        v = np.asarray(value, dtype=float).reshape(-1)
    except (TypeError, ValueError) as exc:
        raise InvalidInputError(name, f"expected 3 positive numbers, got {value!r}") from exc
    if v.shape != (3,) or not np.isfinite(v).all() or (v <= 0.0).any():
        raise InvalidInputError(name, f"expected 3 finite positive numbers (q1, q2, q3), got {np.asarray(value).tolist()}")
    return v


def fmt_s(x: float) -> str:
    return f"{x:.3g}" if abs(x) < 1e3 else f"{x:.4g}"
