"""Torque and torque-rate bounds that hold between the samples of a retimed trajectory.

``verify`` (``torso_planner.verify.verify``) sees the samples only; ``verify_between_samples``
proves the limits on every instant between them (docs/implementation-notes.md) and returns a
``BetweenReport`` (``torso_planner.verify.report``; ``with_between`` joins it to the samples' report).

With numba (``torso_planner.verify.kernels``) the evaluation points, the trajectory's derivatives
there and the bounds run compiled (``torso_planner.verify.between_jit`` and
``torso_planner.retime.sampling_jit``, for a trajectory whose ``kernel_args()`` the kernels know),
with the same values bit for bit; else in numpy
(``_evaluation_points``, ``traj.sample_derivatives``, ``_bounds_numpy``: the reference).
"""
from __future__ import annotations

import math
import time

import numpy as np

from torso_planner.model.torque_shift import torque_shift_nm, torque_shift_rate_nm_s
from torso_planner.model.torso import Torso
from torso_planner.validate import torque_limits
from torso_planner.retime.lumped import LumpedTorques
from torso_planner.verify import kernels
from torso_planner.verify.report import BetweenReport, Violation

BREAKPOINT_EPS_S = 1e-9
"""Half-width of the gap left around each breakpoint of a trajectory [s] (values on both sides)."""
KNOT_GAP_S = 1e-6
"""Half-width of the gap around the time a path knot is crossed (one Newton step from the samples
locates it to well below this; the gap is widened until s(t) provably brackets the knot) [s]."""
THIRD_DERIVATIVE_SAFETY = 10.0
"""Factor on the largest measured |change of d2tau/dt2| / gap used as the bound on |d3tau/dt3|."""


def _knot_gaps(traj, samples: np.ndarray):
    """(times, half-widths) of the gaps around the instants s(t) crosses a knot of the path spline.

    Newton from the bracketing samples; the gap around it is widened until it provably brackets it."""
    n = samples.size
    knots = traj.path_knots_s()
    s_all = traj._position(samples)
    knots = knots[(knots > s_all[0]) & (knots < s_all[-1])]
    i_hi = np.clip(np.searchsorted(s_all, knots), 1, n - 1)
    t_lo, t_hi = samples[i_hi - 1], samples[i_hi]
    ds = np.maximum(s_all[i_hi] - s_all[i_hi - 1], 1e-300)
    tk = t_lo + (knots - s_all[i_hi - 1]) / ds * (t_hi - t_lo)
    sk, vk = traj._params(tk)[:2]
    tk = np.clip(tk - np.where(vk > 0.0, (sk - knots) / np.maximum(vk, 1e-300), 0.0), t_lo, t_hi)
    half_k = np.full(tk.shape, KNOT_GAP_S)
    for _ in range(3):
        s_ab = traj._position(np.concatenate([tk - half_k, tk + half_k]))
        s_a, s_b = s_ab[:tk.size], s_ab[tk.size:]
        bad = ~((s_a <= knots) & (knots <= s_b))
        if not bad.any():
            break
        half_k = np.where(bad, half_k * 10.0, half_k)
    else:   # not bracketed after all: the whole sample interval, which brackets it, is the gap
        tk, half_k = np.where(bad, 0.5 * (t_lo + t_hi), tk), np.where(bad, 0.5 * (t_hi - t_lo), half_k)
    return tk, half_k


def _evaluation_points(traj, samples: np.ndarray, duration: float):
    """(points, gap centres, gap half-widths): the samples and both sides of every breakpoint gap.

    Breakpoints: the time law's (exact times), and where s(t) crosses a knot of the path spline."""
    tk, half_k = _knot_gaps(traj, samples)
    law = traj.breakpoints_s()
    centers = np.concatenate([law, tk])
    halves = np.concatenate([np.full(law.shape, BREAKPOINT_EPS_S), half_k])
    keep = (centers - halves > 0.0) & (centers + halves < duration)
    centers, halves = centers[keep], halves[keep]
    pts = np.unique(np.concatenate([samples, centers - halves, centers + halves]))
    return pts, centers, halves


def _gap_mask(pts: np.ndarray, centers: np.ndarray, halves: np.ndarray) -> np.ndarray:
    """Which pieces [pts[i], pts[i + 1]] lie in a breakpoint gap (its two ends are the one-sided values).

    Every piece inside [c - h, c + h] (a sample may fall inside a gap and split it); elsewhere a smooth piece."""
    mark = np.zeros(pts.size, dtype=int)
    np.add.at(mark, np.searchsorted(pts, centers - halves), 1)
    np.add.at(mark, np.searchsorted(pts, centers + halves), -1)
    return np.cumsum(mark)[:-1] > 0


def _kernel_args(traj):
    """``traj.kernel_args()`` when the compiled kernels are used and know ``traj``, else None."""
    if kernels.between() is None or kernels.sampling() is None:
        return None
    args = getattr(traj, "kernel_args", None)
    return None if args is None else args()


def _points_and_gaps(traj, args, samples: np.ndarray, duration: float):
    """(points (P,) [s], gap (P - 1,) bool): ``_evaluation_points`` and ``_gap_mask`` of ``traj`` at the
    (n,) ``samples`` [s], compiled with ``args`` (``_kernel_args``) unless that is None."""
    if args is not None:
        law, spline = args
        ok, pts, gap = kernels.between().evaluation_points(*law, spline[0], samples, float(duration),
                                                           BREAKPOINT_EPS_S, KNOT_GAP_S)
        if ok:
            return pts, gap
    pts, centers, halves = _evaluation_points(traj, samples, duration)
    return pts, _gap_mask(pts, centers, halves)


def _derivatives(traj, args, pts: np.ndarray):
    """(q, qd, qdd, qddd, qdddd), (P, 3) each: ``traj.sample_derivatives(pts)``, compiled with ``args``."""
    if args is None:
        return traj.sample_derivatives(pts)
    t = np.clip(np.ascontiguousarray(pts, dtype=np.float64), 0.0, traj.duration_s)
    out = tuple(np.empty((t.size, 3)) for _ in range(5))
    kernels.sampling().sample_derivatives(*args[0], *args[1], t, *out)
    return out


def _rate_bounds(tau, d1, d2, g, gap, m_hi: float):
    """(bound on |d tau/dt| per piece (pieces, 2) [N m/s], slope per kg on each piece, L3).

    Across a gap: the difference quotient (finite for a continuous torque, huge for a step), and at
    least the one-sided rates; the slope there is the one on each side (a step is not a slope)."""
    smooth = ~gap
    dd2 = np.abs(np.diff(d2, axis=0)) / g[:, None]
    l3 = THIRD_DERIVATIVE_SAFETY * float(dd2[smooth].max()) if smooth.any() else 0.0
    a1, b1 = np.abs(d1[:-1]), np.abs(d1[1:])
    half = 0.5 * g[:, None]
    r_piece = np.maximum(a1 + np.abs(d2[:-1]) * half, b1 + np.abs(d2[1:]) * half) + l3 * (g * g / 8.0)[:, None]
    dq = np.abs(np.diff(tau, axis=0)) / g[:, None]
    one_sided = (np.maximum(a1 + np.abs(d2[:-1]) * g[:, None], b1 + np.abs(d2[1:]) * g[:, None])
                 + l3 * (g * g)[:, None])
    rate_bound = m_hi * np.where(gap[:, None], np.maximum(one_sided, dq), r_piece)    # (pieces, 2) [N m/s]
    r_piece = np.where(gap[:, None], one_sided, r_piece)
    return rate_bound, r_piece, l3


def _limit_shift(torso: Torso, q, force_margin_n: float, headroom_nm: float):
    """(shrink (P, 2) [N m] of the limits at the (P, 3) joint positions ``q``, bound (2,) on its rate [N m/s]).

    The limit shrink d = h + f |J_i| and its rate (``torso_planner.model.torque_shift``), with the
    closed forms |J_2| = |p|, |J_3| = l3."""
    p = torso.fk(q[:, 1:3])
    norms = np.column_stack([np.linalg.norm(p, axis=1), np.full(len(p), torso.l3_m)])     # (P, 2) [m]
    return torque_shift_nm(norms, force_margin_n, headroom_nm), torque_shift_rate_nm_s(torso, force_margin_n)


def _worst_excess(tau_j, lo_j, hi_j, masses, r_piece_j, shift_rate_j, g, gap) -> np.ndarray:
    """(pieces,) bound on how far one motor's torque gets past its shrunk limits [N m], over ``masses``."""
    worst = -np.inf * np.ones(g.size)
    for m in masses:
        up = m * tau_j - hi_j                    # tau + d - hi at the evaluation points
        dn = lo_j - m * tau_j
        slack = (m * r_piece_j + shift_rate_j) * g * 0.5
        up_b = 0.5 * (up[:-1] + up[1:]) + slack
        dn_b = 0.5 * (dn[:-1] + dn[1:]) + slack
        # across a gap the torque may step: the larger end value bounds it
        up_b = np.where(gap, np.maximum(up[:-1], up[1:]) + slack, up_b)
        dn_b = np.where(gap, np.maximum(dn[:-1], dn[1:]) + slack, dn_b)
        worst = np.maximum(worst, np.maximum(up_b, dn_b))
    return worst


def _bounds_numpy(pts, derivs, gap, torso: Torso, lim, masses, force_margin_n: float, headroom_nm: float):
    """(worst (2, pieces) [N m], rate bound (2, pieces) [N m/s], L3 [N m/(kg s^3)]) over the (P,) evaluation
    points ``pts`` [s] with the (P, 3) joint derivatives ``derivs`` (q .. qdddd) there, in numpy.

    ``worst``: bound on how far tau2, tau3 get past their shrunk limits ``lim`` (2, 2) [N m] on each
    piece, over the (m_lo, m_hi) ``masses`` [kg]; the rate bound is at the largest mass."""
    m_lo, m_hi = masses
    tau, d1, d2 = LumpedTorques.of(torso).derivatives_per_kg(*derivs)    # (P, 2) per kg
    g = np.diff(pts)
    rate_bound, r_piece, l3 = _rate_bounds(tau, d1, d2, g, gap, m_hi)
    shift, shift_rate = _limit_shift(torso, derivs[0], force_margin_n, headroom_nm)
    worst = np.empty((2, g.size))
    for j in range(2):
        hi_j, lo_j = lim[j, 1] - shift[:, j], lim[j, 0] + shift[:, j]
        worst[j] = _worst_excess(tau[:, j], lo_j, hi_j, (m_lo, m_hi), r_piece[:, j], shift_rate[j], g, gap)
    return worst, np.ascontiguousarray(rate_bound.T), l3


def _bounds_compiled(pts, derivs, gap, torso: Torso, lim, masses, force_margin_n: float, headroom_nm: float):
    """``_bounds_numpy`` in the compiled kernel (``torso_planner.verify.between_jit``)."""
    k = kernels.between()
    lumped = LumpedTorques.of(torso)
    worst = np.empty((2, pts.size - 1))
    rate_bound = np.empty((2, pts.size - 1))
    c = np.ascontiguousarray
    l3 = k.bounds(c(pts, dtype=np.float64), *(c(d, dtype=np.float64) for d in derivs), c(gap, dtype=np.bool_),
                  lumped.l2_m, lumped.l3_m, float(lumped.gravity_m_s2), float(masses[0]), float(masses[1]),
                  c(lim, dtype=np.float64), float(force_margin_n), float(headroom_nm),
                  c(torque_shift_rate_nm_s(torso, force_margin_n), dtype=np.float64), float(THIRD_DERIVATIVE_SAFETY),
                  worst, rate_bound)
    return worst, rate_bound, float(l3)


def _torque_violations(j: int, pts, worst, tau_tol_nm: float, max_per_constraint: int) -> list[Violation]:
    out = []
    for i in np.flatnonzero(worst > tau_tol_nm)[:max_per_constraint]:
        out.append(Violation(float(pts[i]), f"tau{j + 2}_between", float(worst[i]),
                             f"tau{j + 2} may leave its limit by {worst[i]:.4g} N m between "
                             f"t = {pts[i]:.6f} and {pts[i + 1]:.6f} s", "torque_recomputed"))
    return out


def _rate_violations(j: int, pts, rate_j, rl: float, rate_tol: float, max_per_constraint: int) -> list[Violation]:
    out = []
    bad = np.flatnonzero(rate_j > rl * (1.0 + rate_tol))
    for i in bad[:max_per_constraint]:
        out.append(Violation(float(pts[i]), f"rate{j + 2}", float(rate_j[i] - rl),
                             f"|d tau{j + 2}/dt| may reach {rate_j[i]:.6g} N m/s above the "
                             f"limit {rl:g} N m/s between t = {pts[i]:.6f} and {pts[i + 1]:.6f} s",
                             "torque_rate"))
    return out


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
    lim = np.asarray(torque_limits(tau_limits_nm), dtype=float)
    models = tuple(dynamics) if isinstance(dynamics, (list, tuple)) else (dynamics,)
    masses = np.array([float(m.total_mass_kg) for m in models])
    m_lo, m_hi = float(masses.min()), float(masses.max())
    duration = float(traj.duration_s)
    n = max(2, int(math.ceil(duration * float(rate_hz) - 1e-9)) + 1)
    args = _kernel_args(traj)
    pts, gap = _points_and_gaps(traj, args, np.linspace(0.0, duration, n), duration)
    derivs = _derivatives(traj, args, pts)        # q, qd, qdd, qddd, qdddd: (P, 3) each
    bounds = _bounds_numpy if kernels.between() is None else _bounds_compiled
    worst_all, rate_bound, l3 = bounds(pts, derivs, gap, torso, lim, (m_lo, m_hi), force_margin_n, headroom_nm)
    violations, over_all = [], []
    for j in range(2):
        worst = worst_all[j]
        over_all.append(float(worst.max()))
        violations += _torque_violations(j, pts, worst, tau_tol_nm, max_per_constraint)
        if torque_rate_limit_nm_s is not None:
            violations += _rate_violations(j, pts, rate_bound[j], float(torque_rate_limit_nm_s), rate_tol,
                                           max_per_constraint)
    violations.sort(key=lambda v: (v.time_s, v.constraint))
    return BetweenReport(ok=not violations, n_pieces=int(pts.size - 1), violations=tuple(violations),
                         tau_over_nm=tuple(over_all), peak_rate_bound_nm_s=tuple(float(r.max()) for r in rate_bound),
                         third_derivative_nm_s3=l3, elapsed_s=time.perf_counter() - t0)


__all__ = ["verify_between_samples", "BREAKPOINT_EPS_S", "KNOT_GAP_S", "THIRD_DERIVATIVE_SAFETY"]
