"""Near time-optimal torque-rate limited time law: linear programs in TOPP-RA's variables, then a short average.

TOPP-RA's law (``torso_planner.retime.solve``) is time-optimal under torque and speed limits but
bang-bang: the path acceleration u = sdd is constant on each grid interval and jumps at the
gridpoints, and with it the motor torques tau = a(s) u + b(s) x + c(s) (x = sd^2). A torque-rate
bound R [N m/s] asks for a continuous torque that changes by at most R per second. This module
finds, on the same grid and path, the squared path speeds x_0..x_N (x_0 = x_N = 0: rest to rest)
of the fastest law whose moving average over a short window w (``SmoothedTrajectory``: sdd
continuous, zero at both ends) keeps the rate bound, by a short sequence of linear programs:

* variables x_1..x_{N-1}; u_i = (x_{i+1} - x_i) / (2 ds_i) on interval i (TOPP-RA's relation);
* torque limits at both ends of every interval (TOPP-RA's Interpolation scheme), shrunk by the
  robust shift d(q) (headroom + |J_i| f_ext) and the backoff; speed limits as bounds on x;
* the rate of the averaged law: its torque is (to first order in w) the mean of the base law's
  torque over [t - w, t], whose rate is (tau(t) - tau(t - w)) / w. So at every gridpoint time t_i
  (both one-sided values) |tau(t_i) - tau(t_i -+ w)| <= rho R w, the value at t_i -+ w
  interpolated inside its interval (before the start / after the end: the static torque at rest),
  and inside each interval |tau(t_{i+1}^-) - tau(t_i^+)| <= rho R dt_i;
* where it bulges (``MID_BULGE_NM``), the torque at the middle of an interval (s_i + ds_i / 2, where
  x = (x_i + x_{i+1}) / 2): within
  the limits, and its change from the interval's start and to its end within rho R times the
  half-interval times (a(s), b(s), c(s) vary inside an interval, so on a curved path the torque
  there bulges away from the chord of its end values);
* objective: the total time sum_i 2 ds_i / (sd_i + sd_{i+1}), convex in x, linearised.

The gridpoint times t_i and interval times dt_i depend on x: they are taken from the previous
solution (sequential linear programming, starting from TOPP-RA's law, with a trust region from
the second program on; HiGHS through ``highspy``; a program whose trust region excludes the new
rows' feasible set is solved again without it), until the duration changes by less than ``LP_TOLERANCE``, or by less than
``LP_SETTLED`` from the second program on when the sequence started from TOPP-RA's law. The rows of
each program are assembled, and their slack at a solution computed, by compiled kernels
(``torso_planner.retime.rate_rows``), bit for bit what the numpy assembly of this module
(``_Problem.reference_rows``) gives; HiGHS's runs are most of a program's time. The result is
an approximation of the continuous problem, so it proves nothing by itself: the caller
(``torso_planner.tasks.rate_limited``) judges the averaged law with the closed-form torques,
verifies it densely with the proven bounds between samples, and tightens rho or the torque limits
when it falls short. The averaged law lasts w longer than the base law (``SmoothedTrajectory``).

Units: s path parameter, x [1/s^2], u [1/s^2], t [s], torques [N m], R [N m/s].
"""
from __future__ import annotations

import logging
import time
from dataclasses import dataclass

import numpy as np

from torso_planner.retime import rate_rows
from torso_planner.retime.constraints import BatchedTorqueConstraint
from torso_planner.retime.rate_program import solve_active
from torso_planner.retime.rate_terms import (RowMatrix, Rows, Values, at_speeds, interpolated, interval_values,
                                              node_values, subset, twice)
from torso_planner.retime.smooth import SmoothedTrajectory
from torso_planner.retime.trajectory import Trajectory

log = logging.getLogger(__name__)

LP_WINDOW_S = 0.01
"""Averaging window of the near-optimal law [s]: the averaged law lasts this much longer than the base law;
about one grid interval of a 200-point lift phase (shorter windows need finer grids to ramp at the rate)."""
LP_RHO = 0.97
"""First fraction of the rate bound the programs use (the averaged law's rate is a first-order estimate)."""
LP_ITERATIONS = 6
"""Most linear programs per law."""
LP_TOLERANCE = 2e-3
"""Relative change of the duration below which the sequence stops (the first program of a sequence
started from an earlier law is compared with that law)."""
LP_SETTLED = 0.015
"""Relative change of the duration below which the second or a later program of a sequence started
from TOPP-RA's law ends it. The error of such a sequence falls about quadratically: on the lift
phases of the rate_optimal benchmark the second program moved the duration by 0.5-1.2 % and the
third by at most 0.001 % more; the phases whose second program moved it by 1.8-5 % (0.5 s scene
lift-offs, scene lifts) needed a third (it moved them by 0.3-0.4 %)."""
LP_TRUST_FROM_TOPP = (0.3, 3.0)
"""Trust region from the second program on, in a sequence started from TOPP-RA's law: x_i within these
factors of the previous x_i. Wide: at ``LP_TRUST`` it held the second program back near the ends of
the lift phases, where the speeds ramp up from rest from TOPP-RA's bang-bang start, and cost a
program per law."""
LP_TRUST = (0.7, 1.4)
"""Trust region from the second program on, in a sequence started from an earlier law (``start``:
after rho was lowered): small steps. With the wide region and the settled test there too, the pick
and place (place-table, 7 payloads from 0 to 12 kg) lasted 3.1 % longer in sum; as it is, 0.3 %
(4 of the 7 are shorter: the pieces of its carry whose rho falls far, to 0.2, move by +-3 % with any
change of the programs)."""
MID_BULGE_NM = 0.2
"""An interval gets rows at its middle when the torque there, under TOPP-RA's law, leaves the chord of
its end values by more than this [N m]. Measured: at most 0.04 N m on the empty-world and in-bin
lifts (no middle rows), up to 65 N m on the curved pieces of the pick and place's carry."""
MIN_SPEED2 = 1e-12
"""Smallest interior squared path speed [1/s^2] of an accepted law (a law that stops inside the path is rejected)."""


@dataclass(frozen=True, eq=False)
class RateLaw:
    """Outcome of ``rate_limited_law``.

    Attributes:
        trajectory: the averaged law (``SmoothedTrajectory`` over ``window_s``), None when the programs failed.
        base: the base law (``Trajectory`` on TOPP-RA's grid) it averages, None when failed.
        window_s: the averaging window [s]; rho: the fraction of the rate bound used.
        programs: linear programs solved; lp_s: their wall time [s] (with the assembly).
        reason: why it failed ("" when it did not).
    """

    trajectory: SmoothedTrajectory | None
    base: Trajectory | None
    window_s: float
    rho: float
    programs: int
    lp_s: float
    reason: str = ""

    @property
    def ok(self) -> bool:
        return self.trajectory is not None


def rate_limited_law(topp: Trajectory, models, tau_limits_nm, rate_nm_s: float, speed_limits_rad_s, *,
                     shift_fn=None, window_s: float = LP_WINDOW_S, rho: float = LP_RHO,
                     iterations: int = LP_ITERATIONS, start: Trajectory | None = None) -> RateLaw:
    """The fastest law on ``topp``'s path and grid whose average over ``window_s`` keeps the rate bound.

    Args:
        topp: TOPP-RA's law (``Trajectory``) under the same limits: start point and grid.
        models: the dynamics model(s) whose torques must keep the limits (the payload interval's ends).
        tau_limits_nm: (2, 2) ((lo2, hi2), (lo3, hi3)) limits already shrunk by the backoff [N m].
        rate_nm_s: the bound on |d tau2/dt|, |d tau3/dt| [N m/s].
        speed_limits_rad_s: (3,) joint speed limits already scaled by the speed backoff [rad/s].
        shift_fn: None or (N, 3) q -> (N, 2) shrink of the limits [N m] (``Robustness.shift_fn``).
        window_s: averaging window w [s]; rho: fraction of ``rate_nm_s`` the programs allow.
        iterations: most linear programs.
        start: a base law of an earlier call on the same grid (e.g. before rho was lowered) to start
            the programs from instead of TOPP-RA's law (fewer programs); ignored on another grid.
    """
    t0 = time.perf_counter()
    prob = _Problem.of(topp, models, np.asarray(tau_limits_nm, dtype=float), shift_fn,
                       np.asarray(speed_limits_rad_s, dtype=float))
    warm = start is not None and np.array_equal(start.grid_s, topp.grid_s)
    x = np.minimum(np.asarray((start if warm else topp).sd, dtype=float) ** 2, prob.xmax)
    x[0] = x[-1] = 0.0
    duration = float(_times(x, prob.ds)[0][-1]) if warm else np.inf
    for k in range(iterations):
        # from TOPP-RA's law: a wide trust region and the settled test; from an earlier law, small steps
        trust = None if k == 0 else (LP_TRUST if warm else LP_TRUST_FROM_TOPP)
        x_new = prob.solve(x, float(rate_nm_s) * float(rho), float(window_s), trust=trust)
        if x_new is None and trust is not None:     # the trust region excludes the new rows' feasible set
            x_new = prob.solve(x, float(rate_nm_s) * float(rho), float(window_s), trust=None)
        if x_new is None:
            reason = f"the rate-limited linear program {k + 1} is infeasible or failed"
            return RateLaw(None, None, window_s, rho, k + 1, time.perf_counter() - t0, reason)
        x = x_new
        d_new = float(_times(x, prob.ds)[0][-1])
        change = abs(duration - d_new) / d_new
        duration = d_new
        if change <= LP_TOLERANCE or (not warm and k > 0 and change <= LP_SETTLED):
            break
    if (x[1:-1] <= MIN_SPEED2).any():
        return RateLaw(None, None, window_s, rho, k + 1, time.perf_counter() - t0,
                       "the rate-limited law stops inside the path")
    base = Trajectory.from_grid(topp.path, topp.grid_s, np.sqrt(x))
    law = SmoothedTrajectory(base, float(window_s))
    log.debug("rate-limited law: %d programs, %.4f s (TOPP-RA %.4f s) in %.1f ms", k + 1, law.duration_s,
              topp.duration_s, 1e3 * (time.perf_counter() - t0))
    return RateLaw(law, base, float(window_s), float(rho), k + 1, time.perf_counter() - t0)


def _times(x: np.ndarray, ds: np.ndarray):
    """((N+1,) gridpoint times [s], (N,) interval times [s]) of the squared path speeds ``x``."""
    sx = np.sqrt(np.maximum(x, 0.0))
    dt = 2.0 * ds / np.maximum(sx[:-1] + sx[1:], 1e-300)
    return np.concatenate([[0.0], np.cumsum(dt)]), dt


@dataclass(frozen=True, eq=False)
class _Problem:
    """The data of the programs on one grid: per binding model and joint the torque at the start (R)
    and end (L) of each interval as ``Values``, the static torques at rest, the limits at the gridpoints."""

    ds: np.ndarray
    xmax: np.ndarray
    right: tuple            # per model: per joint Values
    left: tuple
    rest: np.ndarray        # (M, 2, 2): [model, joint, (start, end)] static torque [N m]
    lo: np.ndarray          # (N+1, 2) lower limits at the gridpoints [N m]
    hi: np.ndarray
    lin: np.ndarray         # (B, 2, 2, 3, N) the same Values packed for ``rate_rows`` (its layout)
    mid_at: np.ndarray      # (K,) the intervals whose middle has rows (``MID_BULGE_NM``)
    mid: np.ndarray         # (B, 2, 3, K) (lo, hi, const) of the torque at those intervals' middle s
    mid_lo: np.ndarray      # (K, 2) lower limits at the middles [N m]
    mid_hi: np.ndarray

    @classmethod
    def of(cls, topp: Trajectory, models, lim: np.ndarray, shift_fn, vmax: np.ndarray,
           mid_bulge_nm: float | None = None) -> "_Problem":
        """The programs' data on ``topp``'s grid; ``mid_bulge_nm`` (default ``MID_BULGE_NM``): the
        intervals whose middle torque under ``topp``'s law leaves the chord of its end values by more
        than this [N m] get the middle rows (below 0: every interval)."""
        grid = np.asarray(topp.grid_s, dtype=float)
        path = topp.path
        ds = np.diff(grid)
        models = tuple(models) if isinstance(models, (list, tuple)) else (models,)
        cons = BatchedTorqueConstraint(models, lim, shift_nm=shift_fn)
        n1 = grid.size            # the gridpoints, then the intervals' middles: one evaluation (pointwise)
        both, d_both = cons._terms(path, np.concatenate([grid, grid[:-1] + 0.5 * ds]))
        terms = [tuple(v[:n1] for v in abc) for abc in both]
        mid_terms = [tuple(v[n1:] for v in abc) for abc in both]
        d = np.zeros_like(terms[0][0]) if d_both is None else d_both[:n1]
        d_mid = np.zeros_like(mid_terms[0][0]) if d_both is None else d_both[n1:]
        lo = lim[:, 0][None, :] + d
        hi = lim[:, 1][None, :] - d
        # tau ~ M for the lumped torso: with limits on both sides of 0 the heaviest model binds every
        # row (limits and rates); any other set of models: the rows of each
        binding = list(range(len(models)))
        if cons._lumped() is not None and (lo < 0.0).all() and (hi > 0.0).all():
            binding = [int(np.argmax([float(m.total_mass_kg) for m in models]))]
        vals = [interval_values(*terms[m], ds) for m in binding]
        rest = np.array([[[terms[m][2][0, j], terms[m][2][-1, j]] for j in range(2)] for m in binding])
        qs = path(grid, 1)
        with np.errstate(divide="ignore"):
            xmax = np.where(np.abs(qs) > 0.0, (vmax / np.abs(qs)) ** 2, np.inf).min(axis=1)
        lin = np.array([[[[v.lo, v.hi, v.const] for v in (r[j], lf[j])] for j in range(2)] for r, lf in vals])
        # the torque at the middle of each interval: x there is (x_i + x_{i+1}) / 2 under the interval's u
        k = 0.5 / ds
        mid = np.array([[[0.5 * b[:, j] - a[:, j] * k, 0.5 * b[:, j] + a[:, j] * k, c[:, j]] for j in range(2)]
                        for a, b, c in (mid_terms[m] for m in binding)])
        x = np.minimum(np.asarray(topp.sd, dtype=float) ** 2, xmax)
        x[0] = x[-1] = 0.0
        bulge = np.abs(at_speeds(mid, x) - 0.5 * (at_speeds(lin[:, :, 0], x) + at_speeds(lin[:, :, 1], x))).max(axis=(0, 1))
        at = np.flatnonzero(bulge > (MID_BULGE_NM if mid_bulge_nm is None else float(mid_bulge_nm)))
        return cls(ds, xmax, tuple(v[0] for v in vals), tuple(v[1] for v in vals), rest, lo, hi, lin, at,
                   np.ascontiguousarray(mid[..., at]), lim[:, 0][None, :] + d_mid[at], lim[:, 1][None, :] - d_mid[at])

    def half_times(self, x: np.ndarray) -> np.ndarray:
        """(N, 2) times [s] from the start of each interval to its middle and from there to its end, of
        the squared path speeds ``x`` (N+1,) (x is linear in s inside an interval: constant u)."""
        sx = np.sqrt(np.maximum(x, 0.0))
        sm = np.sqrt(np.maximum(0.5 * (x[:-1] + x[1:]), 0.0))
        return np.stack([self.ds / np.maximum(sx[:-1] + sm, 1e-300), self.ds / np.maximum(sm + sx[1:], 1e-300)], axis=1)

    def rows(self, tg: np.ndarray, dt: np.ndarray, rate: float, w: float, half: np.ndarray) -> "RowMatrix":
        """Every row of the program around the gridpoint times ``tg`` (N+1,), interval times ``dt`` (N,)
        and half-interval times ``half`` (N, 2) (``half_times``) of the previous law [s]
        (``rate_rows.program_rows``, compiled)."""
        return RowMatrix(*rate_rows.program_rows(self.lin, self.rest, self.lo, self.hi, tg, dt, float(rate),
                                                  float(w), self.mid_at, self.mid, self.mid_lo, self.mid_hi,
                                                  np.ascontiguousarray(half, dtype=float)))

    def reference_rows(self, tg: np.ndarray, dt: np.ndarray, rate: float, w: float, half: np.ndarray) -> "RowMatrix":
        """``rows`` assembled with numpy (the reference the compiled rows equal bit for bit)."""
        n = self.ds.size
        rows = Rows(n)
        for right, left in zip(self.right, self.left):
            for j in range(2):
                rows.add_bounds(right[j], self.lo[:-1, j], self.hi[:-1, j])
                rows.add_bounds(left[j], self.lo[1:, j], self.hi[1:, j])
        t_both = np.concatenate([tg - w, tg + w])
        budget = np.full(2 * (n + 1), rate * w)
        for m, (right, left) in enumerate(zip(self.right, self.left)):
            for j in range(2):
                R, L = right[j], left[j]
                rows.add_abs_diff(L, R, rate * dt)
                c0, cn = self.rest[m, j]
                at = interpolated(R, L, tg, dt, t_both, c0, cn)          # at t_i - w, then at t_i + w
                rows.add_abs_diff(twice(node_values(R, c0, cn, plus=True)), at, budget)
                rows.add_abs_diff(twice(node_values(L, c0, cn, plus=False)), at, budget)
        at = self.mid_at
        for m, (right, left) in enumerate(zip(self.right, self.left)):
            for j in range(2):
                M = Values(at, *self.mid[m, j])
                rows.add_bounds(M, self.mid_lo[:, j], self.mid_hi[:, j])
                rows.add_abs_diff(M, subset(right[j], at), rate * half[at, 0])
                rows.add_abs_diff(subset(left[j], at), M, rate * half[at, 1])
        return rows.matrix()

    def solve(self, x: np.ndarray, rate: float, w: float, trust):
        """One program around ``x`` ((N+1,) squared path speeds) within the trust region ``trust``
        ((low, high) factors on x, or None): the new (N+1,) x or None."""
        n = self.ds.size
        tg, dt = rate_rows.times(x, self.ds)
        A = self.rows(tg, dt, rate, w, self.half_times(x))
        sx = np.sqrt(np.maximum(x, MIN_SPEED2))
        den = sx[:-1] + sx[1:]
        g = np.zeros(n + 1)
        np.add.at(g, np.arange(n), -self.ds / den ** 2 / sx[:-1])
        np.add.at(g, np.arange(1, n + 1), -self.ds / den ** 2 / sx[1:])
        lo_b = np.zeros(n - 1)
        hi_b = np.minimum(self.xmax[1:-1], 1e12)
        if trust is not None:
            lo_b = np.minimum(trust[0] * x[1:-1], hi_b)
            hi_b = np.minimum(hi_b, trust[1] * x[1:-1] + 1e-4)
        return solve_active(g[1:-1], A, lo_b, hi_b, x[1:-1])
