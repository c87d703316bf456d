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
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace

import numpy as np

from torso_planner.errors import InvalidInputError
from torso_planner.model.torso import Torso
from torso_planner.validate import torque_limits
from torso_planner.retime.lumped import LumpedTorques

COUPLING_TOL_RAD = 1e-9
"""Tolerance of the q4 = -(q2 + q3) coupling check [rad]."""

FAMILIES = ("joint_limits", "coupling", "speed_limits", "torque_recomputed", "torque_columns",
            "kinematic_consistency", "payload", "task_match", "acceleration_limits", "torque_rate")
"""The check families of ``verify`` and ``torso check`` (one JUnit test case each)."""
_FAMILY = {"q1": "joint_limits", "q2": "joint_limits", "q3": "joint_limits", "q2+q3": "joint_limits",
           "qd1": "speed_limits", "qd2": "speed_limits", "qd3": "speed_limits", "qdd1": "acceleration_limits",
           "qdd2": "acceleration_limits", "qdd3": "acceleration_limits", "tau2": "torque_recomputed",
           "tau3": "torque_recomputed", "q4_coupling": "coupling"}

_UNITS = {"q1": "rad", "q2": "rad", "q3": "rad", "q2+q3": "rad", "qd1": "rad/s", "qd2": "rad/s",
          "qd3": "rad/s", "qdd1": "rad/s^2", "qdd2": "rad/s^2", "qdd3": "rad/s^2", "tau2": "N m", "tau3": "N m",
          "q4_coupling": "rad"}


@dataclass(frozen=True)
class Violation:
    """One sample that breaks one constraint.

    Attributes:
        time_s: sample time [s].
        constraint: constraint name (see the module docstring).
        amount: how far past the limit (always > 0), in the constraint's unit.
        message: e.g. ``"tau2 = -231.20 N m below the limit -230.00 N m by 1.2 N m at t = 0.5120 s"``.
        family: the check family it belongs to (``FAMILIES``), e.g. ``"torque_recomputed"``.
    """

    time_s: float
    constraint: str
    amount: float
    message: str
    family: str = ""


@dataclass(frozen=True)
class VerifyReport:
    """Result of ``verify``.

    Attributes:
        ok: no violation at all.
        n_samples: samples checked.
        violations: the first ``max_per_constraint`` violations of each constraint, sorted by time.
        total_violations: number of (sample, constraint) pairs that violate.
        by_constraint: {name: (count, worst amount)} for each violated constraint.
        max_tau_ratio: peak |tau| / |limit| over tau2 and tau3 (limit on the side of the torque's sign).
        tau_ratios: (tau2, tau3) peak ratios separately.
        max_speed_ratio: peak |qd_j| / speed limit_j over the three joints.
        elapsed_s: wall-clock time of the check [s].
    """

    ok: bool
    n_samples: int
    violations: tuple
    total_violations: int
    by_constraint: dict = field(default_factory=dict)
    max_tau_ratio: float = 0.0
    tau_ratios: tuple = (0.0, 0.0)
    max_speed_ratio: float = 0.0
    elapsed_s: float = 0.0
    between: "BetweenReport | None" = None

    def summary(self, limit: int = 5) -> str:
        """A few lines for humans: verdict, peaks and the first violations."""
        head = (f"{'OK' if self.ok else 'FAILED'}: {self.n_samples} samples, {self.total_violations} violations, "
                f"peak tau ratio {self.max_tau_ratio:.3f}, peak speed ratio {self.max_speed_ratio:.3f}")
        lines = [head] + [f"  {v.message}" for v in self.violations[:limit]]
        if len(self.violations) > limit:
            lines.append(f"  ... ({self.total_violations - limit} more)")
        return "\n".join(lines)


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
    k = t.size
    q, qd, qdd = _stack3(q, "q", k), _stack3(qd, "qd", k), _stack3(qdd, "qdd", k)
    lim = _limits2(tau_limits_nm)
    for nm, v in (("tau_tol_nm", tau_tol_nm), ("speed_tol_rad_s", speed_tol_rad_s), ("q_tol_rad", q_tol_rad)):
        if not (math.isfinite(float(v)) and float(v) >= 0.0):
            raise InvalidInputError(nm, f"must be finite and >= 0, got {v!r}")
    q4 = None
    if coupling_q4 is not None:
        q4 = np.asarray(coupling_q4, dtype=float)
        if q4.shape != (k,):
            raise InvalidInputError("coupling_q4", f"expected shape ({k},) to match t_s, got shape {q4.shape}")
        if not np.isfinite(q4).all():
            raise InvalidInputError("coupling_q4", "contains NaN or inf")

    # (name, value (K,), amount past the limit (K,), tolerance, lower limit, upper limit)
    checks = []

    def _range(name, value, lo, hi, tol):
        below, above = lo - value, value - hi
        amount = np.maximum(below, above)
        amount = np.where(np.isnan(amount), np.inf, amount)   # an overflow (NaN) is a violation, never a pass
        checks.append((name, value, amount, tol, lo, hi))

    (a0, a1), (b0, b1), (s0, s1) = torso.q2_range_rad, torso.q3_range_rad, torso.q23_range_rad
    _range("q1", q[:, 0], *torso.q1_range_rad, q_tol_rad)
    _range("q2", q[:, 1], a0, a1, q_tol_rad)
    _range("q3", q[:, 2], b0, b1, q_tol_rad)
    _range("q2+q3", q[:, 1] + q[:, 2], s0, s1, q_tol_rad)
    vmax = np.asarray(torso.speed_limits_rad_s, dtype=float)
    for j in range(3):
        _range(f"qd{j + 1}", qd[:, j], -vmax[j], vmax[j], speed_tol_rad_s)
    if accel_limits_rad_s2 is not None:
        amax = np.broadcast_to(np.asarray(accel_limits_rad_s2, dtype=float), (3,))
        if not (np.isfinite(amax).all() and (amax > 0).all()):
            raise InvalidInputError("accel_limits_rad_s2", f"expected 3 positive limits, got {accel_limits_rad_s2!r}")
        for j in range(3):
            _range(f"qdd{j + 1}", qdd[:, j], -amax[j], amax[j], accel_tol_rad_s2)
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
    shift = np.zeros((k, 2))
    if tau_shift_nm is not None:
        shift = np.asarray(tau_shift_nm, dtype=float)
        if shift.shape != (k, 2) or not np.isfinite(shift).all() or (shift < 0).any():
            raise InvalidInputError("tau_shift_nm", f"expected finite, non-negative values of shape ({k}, 2), "
                                                    f"got shape {shift.shape}")
    for j in range(2):
        lo_j, hi_j = lim[j, 0] + shift[:, j], lim[j, 1] - shift[:, j]
        below, above = lo_j - tau_min[:, j + 1], tau_max[:, j + 1] - hi_j
        amount = np.maximum(below, above)
        amount = np.where(np.isnan(amount), np.inf, amount)
        value = np.where(below >= above, tau_min[:, j + 1], tau_max[:, j + 1])
        checks.append((f"tau{j + 2}", value, amount, tau_tol_nm, lo_j, hi_j))
    tau = tau_max if len(taus) == 1 else np.where(np.abs(tau_max) >= np.abs(tau_min), tau_max, tau_min)
    if q4 is not None:
        _range("q4_coupling", q4 + q[:, 1] + q[:, 2], 0.0, 0.0, COUPLING_TOL_RAD)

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


@dataclass(frozen=True)
class BetweenReport:
    """Result of ``verify_between_samples``: bounds that hold at every instant, not only at samples.

    Attributes:
        ok: every bound inside its limit.
        n_pieces: smooth pieces the trajectory was cut into (between samples and breakpoints).
        violations: ``Violation`` per (piece, constraint) whose bound leaves the limit, first few
            per constraint (constraints ``tau2_between``, ``tau3_between``: family ``torque_recomputed``;
            ``rate2``, ``rate3``: family ``torque_rate``).
        tau_over_nm: (2,) largest amount by which the bound on tau2, tau3 (every payload of the
            interval, every disturbance in the bound) crosses the shrunk limits [N m] (<= 0: inside).
        peak_rate_bound_nm_s: (2,) bound on sup |d tau2/dt|, sup |d tau3/dt| [N m/s].
        third_derivative_nm_s3: the bound used for |d^3 tau/dt^3| per kg of lumped mass [N m/(kg s^3)].
        elapsed_s: wall-clock time [s].
    """

    ok: bool
    n_pieces: int
    violations: tuple
    tau_over_nm: tuple
    peak_rate_bound_nm_s: tuple
    third_derivative_nm_s3: float
    elapsed_s: float


BREAKPOINT_EPS_S = 1e-9
"""Half-width of the gap left around each breakpoint of a trajectory [s] (values on both sides)."""
KNOT_GAP_S = 1e-6
"""Half-width of the gap around the time a path knot is crossed (one Newton step from the samples
locates it to well below this; the gap is widened until s(t) provably brackets the knot) [s]."""
THIRD_DERIVATIVE_SAFETY = 10.0
"""Factor on the largest measured |change of d2tau/dt2| / gap used as the bound on |d3tau/dt3|."""


def verify_between_samples(traj, torso: Torso, dynamics, tau_limits_nm, *, rate_hz: float = 1000.0,
                           torque_rate_limit_nm_s: float | None = None, force_margin_n: float = 0.0,
                           headroom_nm: float = 0.0, tau_tol_nm: float = 0.01, rate_tol: float = 1e-3,
                           max_per_constraint: int = 5) -> BetweenReport:
    """Prove torque (and torque-rate) limits between the samples of a retimed trajectory.

    ``traj`` is a ``torso_planner.retime.Trajectory`` or ``SmoothedTrajectory``: a cubic path q(s) under a
    piecewise-polynomial time law, so tau(t) is smooth except at known instants (the time law's
    breakpoints and the path's knots). The samples of ``sample_uniform(rate_hz)`` and both sides of
    every such instant cut [0, duration] into smooth pieces [a, b] of length g <= 1/rate_hz. On each:

    * the torque rate: sup |dtau/dt| <= max_(e in a, b) (|tau'(e)| + |tau''(e)| g/2) + L3 g^2/8,
      with tau', tau'' exact (closed form, ``torso_planner.retime.lumped``) and L3 a bound on |d^3 tau/dt^3|;
    * the torque: sup tau <= (tau(a) + tau(b))/2 + R g/2 with R that rate bound (a function whose
      slope is at most R cannot rise above the mean of its end values by more than R g/2), and
      likewise for inf tau; the limit shrink h + |J_i| f_ext moves at most f_ext |p'| and adds
      f_ext V g/2 with V a bound on the TCP speed from the joint speed limits.

    The torques are per kg of lumped mass times the masses of ``dynamics`` (one model or the two
    ends of a payload interval; tau2, tau3 are proportional to the mass). L3 is the only estimated
    quantity: ``THIRD_DERIVATIVE_SAFETY`` times the largest |Delta tau''| / g over the pieces; its
    term is L3 g^2/8, about 1e-4 of the rate limit at 1 kHz (docs/implementation-notes.md). Across a
    breakpoint gap of 2 ``BREAKPOINT_EPS_S`` the difference quotient of the torque is checked, so a
    step in the torque (an unsmoothed TOPP-RA law) counts as an unbounded rate.

    Args:
        traj: the trajectory; torso: geometry and speed limits; dynamics: a ``TorsoDynamics`` or a
            sequence (their ``total_mass_kg``); tau_limits_nm: ((lo2, hi2), (lo3, hi3)) [N m].
        rate_hz: sampling rate of the samples the bound is between [Hz].
        torque_rate_limit_nm_s: bound on |d tau/dt| to prove [N m/s] (None: torque only).
        force_margin_n, headroom_nm: the robustness shrink of the limits (``torso_planner.retime.robust``).
        tau_tol_nm, rate_tol: tolerances [N m] and relative, like ``verify``.
    Returns:
        BetweenReport.
    """

    t0 = time.perf_counter()
    lim = _limits2(tau_limits_nm)
    models = tuple(dynamics) if isinstance(dynamics, (list, tuple)) else (dynamics,)
    masses = np.array([float(m.total_mass_kg) for m in models])
    m_lo, m_hi = float(masses.min()), float(masses.max())
    duration = float(traj.duration_s)
    n = max(2, int(math.ceil(duration * float(rate_hz) - 1e-9)) + 1)
    samples = np.linspace(0.0, duration, n)
    # breakpoints: the time law's (exact times), and where s(t) crosses a knot of the path spline
    # (Newton from the bracketing samples; the gap around it is widened until it provably brackets it)
    eps = BREAKPOINT_EPS_S
    knots = traj.path_knots_s()
    s_all = traj._params(samples)[0]
    knots = knots[(knots > s_all[0]) & (knots < s_all[-1])]
    i_hi = np.clip(np.searchsorted(s_all, knots), 1, n - 1)
    t_lo, t_hi = samples[i_hi - 1], samples[i_hi]
    ds = np.maximum(s_all[i_hi] - s_all[i_hi - 1], 1e-300)
    tk = t_lo + (knots - s_all[i_hi - 1]) / ds * (t_hi - t_lo)
    sk, vk = traj._params(tk)[:2]
    tk = np.clip(tk - np.where(vk > 0.0, (sk - knots) / np.maximum(vk, 1e-300), 0.0), t_lo, t_hi)
    half_k = np.full(tk.shape, KNOT_GAP_S)
    for _ in range(3):
        s_ab = traj._params(np.concatenate([tk - half_k, tk + half_k]))[0]
        s_a, s_b = s_ab[:tk.size], s_ab[tk.size:]
        bad = ~((s_a <= knots) & (knots <= s_b))
        if not bad.any():
            break
        half_k = np.where(bad, half_k * 10.0, half_k)
    else:   # not bracketed after all: the whole sample interval, which brackets it, is the gap
        tk, half_k = np.where(bad, 0.5 * (t_lo + t_hi), tk), np.where(bad, 0.5 * (t_hi - t_lo), half_k)
    law = traj.breakpoints_s()
    centers = np.concatenate([law, tk])
    halves = np.concatenate([np.full(law.shape, eps), half_k])
    keep = (centers - halves > 0.0) & (centers + halves < duration)
    centers, halves = centers[keep], halves[keep]
    pts = np.unique(np.concatenate([samples, centers - halves, centers + halves]))
    q, qd, qdd, qddd, qdddd = traj.sample_derivatives(pts)
    tau, d1, d2 = LumpedTorques.of(torso).derivatives_per_kg(q, qd, qdd, qddd, qdddd)   # (P, 2) per kg
    g = np.diff(pts)
    # a gap across a breakpoint: its two ends are the one-sided values; elsewhere a smooth piece
    # every piece inside [c - h, c + h] (a sample may fall inside a gap and split it)
    mark = np.zeros(g.size + 1, dtype=int)
    np.add.at(mark, np.searchsorted(pts, centers - halves), 1)
    np.add.at(mark, np.searchsorted(pts, centers + halves), -1)
    gap = np.cumsum(mark)[:-1] > 0
    smooth = ~gap
    dd2 = np.abs(np.diff(d2, axis=0)) / g[:, None]
    l3 = THIRD_DERIVATIVE_SAFETY * float(dd2[smooth].max()) if smooth.any() else 0.0
    a1, b1 = np.abs(d1[:-1]), np.abs(d1[1:])
    half = 0.5 * g[:, None]
    r_piece = np.maximum(a1 + np.abs(d2[:-1]) * half, b1 + np.abs(d2[1:]) * half) + l3 * (g * g / 8.0)[:, None]
    # across a gap: the difference quotient (finite for a continuous torque, huge for a step),
    # and at least the one-sided rates
    dq = np.abs(np.diff(tau, axis=0)) / g[:, None]
    one_sided = (np.maximum(a1 + np.abs(d2[:-1]) * g[:, None], b1 + np.abs(d2[1:]) * g[:, None])
                 + l3 * (g * g)[:, None])
    rate_bound = m_hi * np.where(gap[:, None], np.maximum(one_sided, dq), r_piece)    # (pieces, 2) [N m/s]
    r_piece = np.where(gap[:, None], one_sided, r_piece)     # the slope on each side of a gap (a step is not a slope)
    # the limit shrink d = h + f |J_i|: |J_2| = |p| changes at most at the TCP speed, |J_3| = l3 is constant
    vmax = np.asarray(torso.speed_limits_rad_s, dtype=float)
    v_tcp = (torso.l2_m + torso.l3_m) * vmax[1] + torso.l3_m * vmax[2]
    p = torso.fk(q[:, 1:3])
    shift = headroom_nm + force_margin_n * np.column_stack([np.linalg.norm(p, axis=1), np.full(len(p), torso.l3_m)])
    shift_rate = np.array([force_margin_n * v_tcp, 0.0])
    violations, over_all = [], []
    for j in range(2):
        hi_j, lo_j = lim[j, 1] - shift[:, j], lim[j, 0] + shift[:, j]
        worst = -np.inf * np.ones(g.size)
        for m in (m_lo, m_hi):
            up = m * tau[:, j] - hi_j                    # tau + d - hi at the evaluation points
            dn = lo_j - m * tau[:, j]
            slack = (m * r_piece[:, j] + shift_rate[j]) * g * 0.5
            up_b = 0.5 * (up[:-1] + up[1:]) + slack
            dn_b = 0.5 * (dn[:-1] + dn[1:]) + slack
            # across a gap the torque may step: the larger end value bounds it
            up_b = np.where(gap, np.maximum(up[:-1], up[1:]) + slack, up_b)
            dn_b = np.where(gap, np.maximum(dn[:-1], dn[1:]) + slack, dn_b)
            worst = np.maximum(worst, np.maximum(up_b, dn_b))
        over_all.append(float(worst.max()))
        for i in np.flatnonzero(worst > tau_tol_nm)[:max_per_constraint]:
            violations.append(Violation(float(pts[i]), f"tau{j + 2}_between", float(worst[i]),
                                        f"tau{j + 2} may leave its limit by {worst[i]:.4g} N m between "
                                        f"t = {pts[i]:.6f} and {pts[i + 1]:.6f} s", "torque_recomputed"))
        if torque_rate_limit_nm_s is not None:
            rl = float(torque_rate_limit_nm_s)
            bad = np.flatnonzero(rate_bound[:, j] > rl * (1.0 + rate_tol))
            for i in bad[:max_per_constraint]:
                violations.append(Violation(float(pts[i]), f"rate{j + 2}", float(rate_bound[i, j] - rl),
                                            f"|d tau{j + 2}/dt| may reach {rate_bound[i, j]:.6g} N m/s above the "
                                            f"limit {rl:g} N m/s between t = {pts[i]:.6f} and {pts[i + 1]:.6f} s",
                                            "torque_rate"))
    violations.sort(key=lambda v: (v.time_s, v.constraint))
    return BetweenReport(ok=not violations, n_pieces=int(g.size), violations=tuple(violations),
                         tau_over_nm=tuple(over_all), peak_rate_bound_nm_s=tuple(float(x) for x in rate_bound.max(axis=0)),
                         third_derivative_nm_s3=l3, elapsed_s=time.perf_counter() - t0)


def with_between(report: VerifyReport, between: BetweenReport) -> VerifyReport:
    """``report`` (samples) joined with ``between`` (between samples): ok only if both are."""
    by = dict(report.by_constraint)
    for v in between.violations:
        n, worst = by.get(v.constraint, (0, 0.0))
        by[v.constraint] = (n + 1, max(worst, v.amount))
    viol = tuple(sorted(report.violations + between.violations, key=lambda v: (v.time_s, v.constraint)))
    return replace(report, ok=report.ok and between.ok, violations=viol,
                   total_violations=report.total_violations + len(between.violations), by_constraint=by,
                   between=between)


__all__ = ["verify", "verify_trajectory", "verify_between_samples", "with_between", "BetweenReport", "VerifyReport", "Violation", "COUPLING_TOL_RAD", "FAMILIES"]
