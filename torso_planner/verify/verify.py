"""Dense, independent re-check of a sampled joint trajectory of the coupled torso.

Checks per sample (nothing is taken from the retimer; torques are recomputed):

* Table I joint ranges: q1 in ``torso.q1_range_rad``; q2, q3 and q2 + q3 exactly as
  ``Torso.within_joint_limits`` (q3 range and the coupled bound on q2 + q3);
* joint speed limits ``torso.speed_limits_rad_s`` (+ ``speed_tol_rad_s``);
* motor torques tau2, tau3 from ``dynamics.inverse_dynamics(q, qd, qdd)`` inside ``tau_limits_nm``
  (+ ``tau_tol_nm``);
* optionally the tendon coupling q4 = -(q2 + q3) (tolerance 1e-9 rad) for a given q4 column.

Constraint names used in violations: ``q1``, ``q2``, ``q3``, ``q2+q3`` (joint ranges, rad),
``qd1``, ``qd2``, ``qd3`` (speeds, rad/s), ``tau2``, ``tau3`` (N m), ``q4_coupling`` (rad).
The results (``Violation``, ``VerifyReport``) are in ``torso_planner.verify.report``; the bounds
between the samples in ``torso_planner.verify.between``.
"""
from __future__ import annotations

import math
import time

import numpy as np

from torso_planner.errors import InvalidInputError
from torso_planner.model.torso import Torso
from torso_planner.validate import torque_limits
from torso_planner.verify.report import VerifyReport, Violation

COUPLING_TOL_RAD = 1e-9
"""Tolerance of the q4 = -(q2 + q3) coupling check [rad]."""

_FAMILY = {"q1": "joint_limits", "q2": "joint_limits", "q3": "joint_limits", "q2+q3": "joint_limits",
           "qd1": "speed_limits", "qd2": "speed_limits", "qd3": "speed_limits", "qdd1": "acceleration_limits",
           "qdd2": "acceleration_limits", "qdd3": "acceleration_limits", "tau2": "torque_recomputed",
           "tau3": "torque_recomputed", "q4_coupling": "coupling"}

_UNITS = {"q1": "rad", "q2": "rad", "q3": "rad", "q2+q3": "rad", "qd1": "rad/s", "qd2": "rad/s",
          "qd3": "rad/s", "qdd1": "rad/s^2", "qdd2": "rad/s^2", "qdd3": "rad/s^2", "tau2": "N m", "tau3": "N m",
          "q4_coupling": "rad"}


def _stack3(value, name: str, k: int) -> np.ndarray:
    try:
        a = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InvalidInputError(name, f"expected numbers of shape ({k}, 3), got {type(value).__name__}") from exc
    if a.shape != (k, 3):
        raise InvalidInputError(name, f"expected shape ({k}, 3) to match t_s, got shape {a.shape}")
    if not np.isfinite(a).all():
        bad = int(np.flatnonzero(~np.isfinite(a).all(axis=1))[0])
        raise InvalidInputError(name, f"contains NaN or inf (first at sample {bad}: {a[bad].tolist()})")
    return a


def _limits2(tau_limits_nm) -> np.ndarray:
    return np.asarray(torque_limits(tau_limits_nm), dtype=float)


def _side_ratio(tau: np.ndarray, lo: float, hi: float) -> float:
    """Peak |tau| / |limit on the side of tau's sign|; inf if that side's limit does not bound it."""
    pos, neg = tau[tau > 0.0], tau[tau < 0.0]
    r = 0.0
    if pos.size:
        r = max(r, pos.max() / hi if hi > 0.0 else math.inf)
    if neg.size:
        r = max(r, neg.min() / lo if lo < 0.0 else math.inf)
    return float(r)


def _times(t_s) -> np.ndarray:
    """The sample times (K,) [s]: finite and strictly increasing (InvalidInputError otherwise)."""
    try:
        t = np.asarray(t_s, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InvalidInputError("t_s", f"expected numbers of shape (K,), got {type(t_s).__name__}") from exc
    if t.ndim != 1 or t.size < 1:
        raise InvalidInputError("t_s", f"expected shape (K,) with K >= 1, got shape {t.shape}")
    if not np.isfinite(t).all():
        raise InvalidInputError("t_s", f"contains NaN or inf (first at sample {int(np.flatnonzero(~np.isfinite(t))[0])})")
    if t.size > 1 and (np.diff(t) <= 0.0).any():
        i = int(np.flatnonzero(np.diff(t) <= 0.0)[0])
        raise InvalidInputError("t_s", f"must increase strictly, got t[{i}] = {t[i]:.9g} s, t[{i + 1}] = {t[i + 1]:.9g} s")
    return t


def _tolerances(tau_tol_nm, speed_tol_rad_s, q_tol_rad) -> None:
    for nm, v in (("tau_tol_nm", tau_tol_nm), ("speed_tol_rad_s", speed_tol_rad_s), ("q_tol_rad", q_tol_rad)):
        if not (math.isfinite(float(v)) and float(v) >= 0.0):
            raise InvalidInputError(nm, f"must be finite and >= 0, got {v!r}")


def _coupling_column(coupling_q4, k: int):
    """The passive joint q4 (K,) [rad] to check the coupling of, or None."""
    if coupling_q4 is None:
        return None
    q4 = np.asarray(coupling_q4, dtype=float)
    if q4.shape != (k,):
        raise InvalidInputError("coupling_q4", f"expected shape ({k},) to match t_s, got shape {q4.shape}")
    if not np.isfinite(q4).all():
        raise InvalidInputError("coupling_q4", "contains NaN or inf")
    return q4


def _range(checks: list, name: str, value, lo, hi, tol) -> None:
    """Append the check of ``lo <= value <= hi`` (+ ``tol``) to ``checks``."""
    below, above = lo - value, value - hi
    amount = np.maximum(below, above)
    amount = np.where(np.isnan(amount), np.inf, amount)   # an overflow (NaN) is a violation, never a pass
    checks.append((name, value, amount, tol, lo, hi))


def _joint_checks(checks: list, torso: Torso, q, qd, q_tol_rad, speed_tol_rad_s) -> np.ndarray:
    """The joint ranges and speed limits; returns the speed limits (3,) [rad/s]."""
    (a0, a1), (b0, b1), (s0, s1) = torso.q2_range_rad, torso.q3_range_rad, torso.q23_range_rad
    _range(checks, "q1", q[:, 0], *torso.q1_range_rad, q_tol_rad)
    _range(checks, "q2", q[:, 1], a0, a1, q_tol_rad)
    _range(checks, "q3", q[:, 2], b0, b1, q_tol_rad)
    _range(checks, "q2+q3", q[:, 1] + q[:, 2], s0, s1, q_tol_rad)
    vmax = np.asarray(torso.speed_limits_rad_s, dtype=float)
    for j in range(3):
        _range(checks, f"qd{j + 1}", qd[:, j], -vmax[j], vmax[j], speed_tol_rad_s)
    return vmax


def _accel_checks(checks: list, qdd, accel_limits_rad_s2, accel_tol_rad_s2) -> None:
    if accel_limits_rad_s2 is not None:
        amax = np.broadcast_to(np.asarray(accel_limits_rad_s2, dtype=float), (3,))
        if not (np.isfinite(amax).all() and (amax > 0).all()):
            raise InvalidInputError("accel_limits_rad_s2", f"expected 3 positive limits, got {accel_limits_rad_s2!r}")
        for j in range(3):
            _range(checks, f"qdd{j + 1}", qdd[:, j], -amax[j], amax[j], accel_tol_rad_s2)


def _torques(dynamics, q, qd, qdd, tau_nm):
    """(smallest, largest, largest in magnitude) torques (K, 3) [N m] over the model(s) ``dynamics``."""
    k = len(q)
    models = tuple(dynamics) if isinstance(dynamics, (list, tuple)) else (dynamics,)
    if not models:
        raise InvalidInputError("dynamics", "expected a model or a non-empty sequence of models")
    taus = []
    for i, model in enumerate(models):
        tau = np.asarray(model.inverse_dynamics(q, qd, qdd) if (tau_nm is None or i > 0) else tau_nm, dtype=float)
        if tau.shape != (k, 3):
            raise InvalidInputError("dynamics", f"inverse_dynamics returned shape {tau.shape}, expected ({k}, 3)")
        taus.append(tau)
    tau_min = np.minimum.reduce(taus) if len(taus) > 1 else taus[0]
    tau_max = np.maximum.reduce(taus) if len(taus) > 1 else taus[0]
    tau = tau_max if len(taus) == 1 else np.where(np.abs(tau_max) >= np.abs(tau_min), tau_max, tau_min)
    return tau_min, tau_max, tau


def _limit_shift(tau_shift_nm, k: int) -> np.ndarray:
    """The shrink (K, 2) [N m] of each motor's limits at each sample (zeros when None)."""
    shift = np.zeros((k, 2))
    if tau_shift_nm is not None:
        shift = np.asarray(tau_shift_nm, dtype=float)
        if shift.shape != (k, 2) or not np.isfinite(shift).all() or (shift < 0).any():
            raise InvalidInputError("tau_shift_nm", f"expected finite, non-negative values of shape ({k}, 2), "
                                                    f"got shape {shift.shape}")
    return shift


def _torque_checks(checks: list, lim, shift, tau_min, tau_max, tau_tol_nm) -> None:
    for j in range(2):
        lo_j, hi_j = lim[j, 0] + shift[:, j], lim[j, 1] - shift[:, j]
        below, above = lo_j - tau_min[:, j + 1], tau_max[:, j + 1] - hi_j
        amount = np.maximum(below, above)
        amount = np.where(np.isnan(amount), np.inf, amount)
        value = np.where(below >= above, tau_min[:, j + 1], tau_max[:, j + 1])
        checks.append((f"tau{j + 2}", value, amount, tau_tol_nm, lo_j, hi_j))


def _violations(checks: list, t, q, q4, max_per_constraint):
    """(violations sorted by time, {name: (count, worst)}, total count) of ``checks``."""
    violations, by_constraint, total = [], {}, 0
    for name, value, amount, tol, lo, hi in checks:
        bad = np.flatnonzero(amount > tol)
        if not bad.size:
            continue
        total += int(bad.size)
        by_constraint[name] = (int(bad.size), float(amount[bad].max()))
        unit = _UNITS[name]
        for i in bad[:max(0, int(max_per_constraint))]:
            v = float(value[i])
            if name == "q4_coupling":
                msg = (f"q4 = {q4[i]:.9g} rad differs from -(q2 + q3) = {-(q[i, 1] + q[i, 2]):.9g} rad "
                       f"by {amount[i]:.3g} rad at t = {t[i]:.4f} s")
            else:
                lo_i = float(lo[i]) if np.ndim(lo) else lo
                hi_i = float(hi[i]) if np.ndim(hi) else hi
                side, limv = ("below", lo_i) if v < lo_i else ("above", hi_i)
                msg = (f"{name} = {v:.6g} {unit} {side} the limit {limv:.6g} {unit} by {amount[i]:.4g} {unit} "
                       f"at t = {t[i]:.4f} s")
            violations.append(Violation(float(t[i]), name, float(amount[i]), msg, _FAMILY[name]))
    violations.sort(key=lambda v: (v.time_s, v.constraint))
    return violations, by_constraint, total


def verify(t_s, q, qd, qdd, torso: Torso, dynamics, tau_limits_nm, *, tau_tol_nm: float = 0.01,
           speed_tol_rad_s: float = 1e-3, coupling_q4=None, q_tol_rad: float = 0.0,
           max_per_constraint: int = 5, accel_limits_rad_s2=None, accel_tol_rad_s2: float = 1e-2,
           tau_nm=None, tau_shift_nm=None) -> VerifyReport:
    """Check a sampled trajectory against Table I, the speed limits, the torque limits (and the coupling).

    Args:
        t_s: (K,) strictly increasing sample times [s].
        q, qd, qdd: (K, 3) reduced joint positions/velocities/accelerations (q1, q2, q3) [rad, rad/s, rad/s^2].
        torso: joint ranges and speed limits.
        dynamics: object with batch ``inverse_dynamics(q, qd, qdd) -> (K, 3)`` [N m] (``TorsoDynamics``).
        tau_limits_nm: ((tau2_lo, tau2_hi), (tau3_lo, tau3_hi)) [N m].
        tau_tol_nm: a torque counts as a violation when it is more than this past its limit [N m].
        speed_tol_rad_s: likewise for speeds [rad/s].
        coupling_q4: optional (K,) passive joint q4 [rad], checked against -(q2 + q3) to 1e-9 rad.
        q_tol_rad: likewise for joint ranges [rad]; 0 is exactly ``Torso.within_joint_limits``.
        max_per_constraint: how many violations of each constraint to list.
        accel_limits_rad_s2: optional (3,) symmetric joint acceleration limits [rad/s^2], checked with
            ``accel_tol_rad_s2``.
        tau_nm: optional (K, 3) torques already computed with ``dynamics.inverse_dynamics(q, qd, qdd)``
            by the caller (saves a second evaluation); None: computed here. With several models, the
            torques of the first.
        tau_shift_nm: optional (K, 2) amount [N m] by which each motor's limits are shrunk at each
            sample (robustness: headroom + |J_i| f_ext, ``torso_planner.retime.robust``); None: 0.

    ``dynamics`` may also be a sequence of models (e.g. the two ends of a payload interval): every
    model's torques must then be inside the (shrunk) limits. Torques are affine in the payload, so
    the two ends of an interval cover every payload between them.
    Returns:
        VerifyReport.
    """
    t0 = time.perf_counter()
    if not isinstance(torso, Torso):
        raise InvalidInputError("torso", f"expected a torso_planner.Torso, got {type(torso).__name__}")
    t = _times(t_s)
    k = t.size
    q, qd, qdd = _stack3(q, "q", k), _stack3(qd, "qd", k), _stack3(qdd, "qdd", k)
    lim = _limits2(tau_limits_nm)
    _tolerances(tau_tol_nm, speed_tol_rad_s, q_tol_rad)
    q4 = _coupling_column(coupling_q4, k)

    # (name, value (K,), amount past the limit (K,), tolerance, lower limit, upper limit)
    checks = []
    vmax = _joint_checks(checks, torso, q, qd, q_tol_rad, speed_tol_rad_s)
    _accel_checks(checks, qdd, accel_limits_rad_s2, accel_tol_rad_s2)
    tau_min, tau_max, tau = _torques(dynamics, q, qd, qdd, tau_nm)
    _torque_checks(checks, lim, _limit_shift(tau_shift_nm, k), tau_min, tau_max, tau_tol_nm)
    if q4 is not None:
        _range(checks, "q4_coupling", q4 + q[:, 1] + q[:, 2], 0.0, 0.0, COUPLING_TOL_RAD)
    violations, by_constraint, total = _violations(checks, t, q, q4, max_per_constraint)

    ratios = tuple(_side_ratio(tau[:, j + 1], lim[j, 0], lim[j, 1]) for j in range(2))
    speed_ratio = float((np.abs(qd) / vmax).max())
    return VerifyReport(ok=total == 0, n_samples=k, violations=tuple(violations), total_violations=total,
                        by_constraint=by_constraint, max_tau_ratio=max(ratios), tau_ratios=ratios,
                        max_speed_ratio=speed_ratio, elapsed_s=time.perf_counter() - t0)


def verify_trajectory(traj, torso: Torso, dynamics, tau_limits_nm, rate_hz: float = 1000.0, **kwargs) -> VerifyReport:
    """``verify`` a ``torso_planner.retime.Trajectory`` sampled uniformly at >= ``rate_hz`` incl. both endpoints.

    Extra keyword arguments go to ``verify`` (tolerances, ``max_per_constraint``).
    """
    t, q, qd, qdd = traj.sample_uniform(rate_hz)
    return verify(t, q, qd, qdd, torso, dynamics, tau_limits_nm, **kwargs)


__all__ = ["verify", "verify_trajectory", "COUPLING_TOL_RAD"]
