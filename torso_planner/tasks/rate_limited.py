"""The torque-rate limited time law of one phase, by one of two methods, tightened until it passes.

``RETIME_METHODS``: "optimal" (default; ``optimal_rate_steps``): the near time-optimal law of
``torso_planner.retime.rate_lp`` (linear programs on TOPP-RA's grid, averaged over 10 ms);
"smooth" (``rate_limited_steps``): TOPP-RA's law averaged over the window its largest torque step
needs (about 0.12 s on a lift phase: cheaper to compute, 6-8 % longer). Both are generators driven by
``torso_planner.tasks.phase.PendingPhase`` (``begin_retime_phase`` makes them): each try is judged
with the closed-form torques (``torso_planner.retime.quick_check``), only the accepted one is handed
out for the dense verification.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from torso_planner.retime import RetimeResult
from torso_planner.retime.lumped import LumpedTorques
from torso_planner.retime.quick_check import QuickLimits, peak_rate, quick_check
from torso_planner.retime.rate_lp import LP_RHO
from torso_planner.retime.robust import Robustness
from torso_planner.retime.smooth import SmoothedTrajectory
from torso_planner.status import Status

RETIME_METHODS = ("optimal", "smooth")
"""The torque-rate limited retiming methods (``retime_method`` of a task; the first is the default)."""
RATE_ATTEMPTS = 8
"""Retime / average attempts to meet a torque-rate limit (each widens the window or tightens the limits)."""
RATE_TOL = 1e-3
"""Relative tolerance of the torque-rate limit (that of ``verify_between_samples``)."""
RATE_FIRST_TAU_BACKOFF_NM = 0.22
RATE_FIRST_SPEED_BACKOFF = 0.995 * 0.97
"""First TOPP-RA settings of a rate-limited phase. Averaging the time law overshoots the speed bound
where it is active (the mean of sd over the window exceeds the bound at the mean position by 2-3 %
on lift phases): starting 3 % under the speed limits is what the tightening loop converged to on
every measured lift, so one TOPP-RA run usually suffices (docs/implementation-notes.md)."""


def _masses(dyn) -> tuple[float, ...]:
    """Lumped masses M [kg] of the model(s): the closed-form torques are per kg of M."""
    models_ = dyn if isinstance(dyn, (list, tuple)) else (dyn,)
    return tuple(float(m.total_mass_kg) for m in models_)


def quick_limits(dyn, torso, tau_limits, amax, robust: Robustness) -> QuickLimits:
    """What a try of ``rate_limited_steps`` must meet: the torso's closed-form torques for the lumped
    masses of ``dyn`` (a model or the payload interval's ends), ``tau_limits`` shrunk by ``robust``,
    the speed limits and ``amax`` ((3,) [rad/s^2] or None)."""
    return QuickLimits(LumpedTorques.of(torso), _masses(dyn), np.asarray(tau_limits, dtype=float),
                       robust.shift_fn(torso), np.asarray(torso.speed_limits_rad_s, dtype=float),
                       None if amax is None else np.asarray(amax, dtype=float))


@dataclass
class _Law:
    """The search so far: TOPP-RA settings, averaging window, the last try and its report (None
    until one passed its dense verification), counts and times [s]. Not a result, hence not frozen."""

    pause_s: float | None = None
    backoff: float = RATE_FIRST_TAU_BACKOFF_NM
    speed_backoff: float = RATE_FIRST_SPEED_BACKOFF
    window: float | None = None
    retimes: int = 0
    tries: int = 0
    traj: object | None = None
    sample: tuple = ()
    rep: object | None = None
    peak: float = 0.0
    retime_s: float = 0.0
    verify_s: float = 0.0


def rate_limited_steps(retime_fn, lim: QuickLimits, rate: float, max_window_s: float | None = None,
                       pause_window_s: float | None = None):
    """The torque-rate limited time law of one phase, as a generator (driven by ``PendingPhase``).

    TOPP-RA's time-optimal law (``retime_fn(tau_backoff_nm, speed_backoff)``), averaged over a window
    (``SmoothedTrajectory``) that brings the torque rate under ``rate``; if the averaged law leaves a
    torque or speed limit, TOPP-RA runs again with tighter limits. Each try is judged with the
    closed-form torques (``torso_planner.retime.quick_check`` against ``lim``, ``quick_limits``: numpy,
    every payload of the interval at once); only the accepted one is verified (Pinocchio at the
    samples, then the bounds between them: the generator yields ("verify", trajectory, t, q, qd, qdd)
    and is sent back (report, verification wall time [s])), which decides: a rate bound above the
    limit widens the window, a torque bound outside tightens the TOPP-RA limits. The first time the
    window exceeds ``pause_window_s`` [s] it yields ("paused", lower bound of the duration [s],
    window [s]) and goes on when resumed (sent None).

    Returns (as the generator's value) a failed ``RetimeResult`` (also when the window exceeds ``max_window_s`` [s]), or
    (trajectory, verify report, peak torque rate [N m/s], info).
    """
    law = _Law(pause_s=pause_window_s)
    rt = None
    while law.retimes < RATE_ATTEMPTS:
        rt = retime_fn(law.backoff, law.speed_backoff)
        law.retimes += 1
        law.retime_s += rt.timings["total_s"]
        if rt.status is not Status.OK:
            return rt
        if law.window is None:
            t, q, qd, qdd = rt.trajectory.sample_uniform(1000.0)
            step = peak_rate(t, q, qd, qdd, lim.lumped, lim.masses_kg) * float(np.diff(t).max())
            law.window = max(step / rate, 1e-3)
        out = yield from _smoothing_tries(law, rt, lim, rate, max_window_s)
        if isinstance(out, RetimeResult):
            return out
        if (law.rep is not None and law.rep.ok) or law.peak > rate:     # done, or the window cannot meet the rate
            break
        # the averaged law left a limit: retime with tighter ones
        over, speed_bad = out
        law.backoff += over + 0.02
        if speed_bad:
            law.speed_backoff *= 0.97
    if law.rep is None:                        # no try passed: verify the last one for the report
        law.rep, _ = yield ("verify", law.traj, *law.sample)
    rep = law.rep
    if rep.between is not None:
        law.peak = max(law.peak, max(rep.between.peak_rate_bound_nm_s))
    info = dict(rt.timings, retime_s=law.retime_s, verify_s=law.verify_s, attempts=law.retimes,
                tries=law.tries, window_s=law.window, tau_backoff_nm=law.backoff, speed_backoff=law.speed_backoff,
                method="smooth")
    return law.traj, rep, law.peak, info


def _smoothing_tries(law: _Law, rt, lim: QuickLimits, rate: float, max_window_s: float | None):
    """The averaging windows tried on TOPP-RA's law ``rt`` (a sub-generator of ``rate_limited_steps``,
    yielding as it does). The window widens while the closed-form torque rate, or the proven bound
    between the samples, is above ``rate``; ``law.rep`` is the report of the try verified last (None
    when none was, or its only failure was the rate bound).

    Returns (torque excess [N m], speed limit left) of the try that left a limit (0.0, False when
    none did), or the failed ``RetimeResult`` once the window exceeds ``max_window_s`` [s].
    """
    over, speed_bad = 0.0, False
    law.rep = None
    for _ in range(RATE_ATTEMPTS):
        if max_window_s is not None and law.window > max_window_s:
            return RetimeResult(Status.RETIME_INFEASIBLE, f"the torque-rate smoothing window {law.window:.3f} s "
                                f"exceeds the cap {max_window_s:.3f} s", None, rt.gridpoints,
                                dict(rt.timings, retime_s=law.retime_s, window_s=law.window,
                                     min_duration_s=rt.trajectory.duration_s + law.window))
        if law.pause_s is not None and law.window > law.pause_s:
            law.pause_s = None                   # once: the caller may come back for the rest
            yield "paused", rt.trajectory.duration_s + law.window, law.window
        law.tries += 1
        law.traj = SmoothedTrajectory(rt.trajectory, law.window)
        law.sample = law.traj.sample_uniform(1000.0)
        qc = quick_check(*law.sample, lim)
        law.peak = qc.peak_rate_nm_s
        if law.peak > rate:
            law.window *= 1.05 * law.peak / rate     # widen the averaging window (no new retiming needed)
            continue
        if not qc.limits_ok(lim):
            return max(qc.tau_over_nm, 0.0), qc.speed_over_rad_s > lim.speed_tol_rad_s
        rep, dt = yield ("verify", law.traj, *law.sample)
        law.verify_s += dt
        law.rep = rep
        if rep.ok:
            break
        rate_bad = [v for v in rep.violations if v.constraint.startswith("rate")]
        if rate_bad and len(rate_bad) == len(rep.violations):   # only the bound between samples: wider
            bound = max(rep.between.peak_rate_bound_nm_s)
            law.peak = max(law.peak, bound)
            law.window *= 1.01 * bound / rate
            law.rep = None
            continue
        over = max((v.amount for v in rep.violations if v.constraint.startswith("tau")), default=0.0)
        speed_bad = any(v.constraint.startswith("qd") for v in rep.violations)
        break
    return over, speed_bad


OPTIMAL_SPEED_BACKOFF = 0.999
"""TOPP-RA's speed back-off for the near-optimal law (its 10 ms average barely overshoots the speed bound)."""
OPTIMAL_KINK_KNOTS = 0.1
"""TOPP-RA's law that starts the near-optimal programs is computed on a grid with the path spline's
kinked knots added (``retime(kink_knots=...)``). The programs bound the torque and its rate at the
gridpoints and the intervals' middles only; at a knot the spline's third derivative jumps, so the
torque has a kink there, and on the curved pieces of a scene's carry it rose and fell by 100 N m
inside one 13 ms interval: without the knots the averaged law broke the rate bound 2-5-fold there
and rho had to fall to 0.2-0.5. The empty-world lifts' smooth paths gain no knot."""
OPTIMAL_RHO_STEP = 0.98
"""Factor on the ratio limit / found rate by which a try over the rate bound lowers rho."""
OPTIMAL_RHO_BETWEEN_STEP = 0.95
"""The least factor on rho when only the proven bound between the samples is over the rate limit."""


def optimal_rate_steps(retime_fn, law_fn, lim: QuickLimits, rate: float, max_window_s: float | None = None,
                       fallback=None):
    """The near time-optimal torque-rate limited law of one phase, as a generator (driven by ``PendingPhase``).

    TOPP-RA's law (``retime_fn(tau_backoff_nm, speed_backoff, kink_knots=OPTIMAL_KINK_KNOTS)``)
    starts the linear programs of
    ``law_fn(trajectory, tau_backoff_nm, speed_backoff, rho, start) -> RateLaw``, each after the first
    started from the last law's base (``start``)
    (``torso_planner.retime.rate_lp``). Each law is judged with the closed-form torques, then
    verified densely (yields ("verify", trajectory, t, q, qd, qdd), sent back (report, wall time
    [s])), as ``rate_limited_steps``: a rate above the bound (sampled, or the proven bound between the
    samples) lowers rho, a torque outside raises the torque back-off, a speed outside the speed
    back-off. When no try passes (or a program fails), ``fallback()`` (a ``rate_limited_steps``
    generator) decides: the near-optimal method never fails a phase the smoothed one would pass.
    Returns what ``rate_limited_steps`` returns; the info has ``method`` "optimal" (or "smooth" when
    it fell back), ``lp_s``, ``programs`` and ``rho``.
    """
    backoff, speed_backoff, rho = RATE_FIRST_TAU_BACKOFF_NM, OPTIMAL_SPEED_BACKOFF, LP_RHO
    retime_s = verify_s = lp_s = 0.0
    programs = tries = 0
    last = rt = settings = None
    for attempt in range(RATE_ATTEMPTS):
        if (backoff, speed_backoff) != settings:     # only rho changed: TOPP-RA's law is the same
            settings = (backoff, speed_backoff)
            rt = retime_fn(backoff, speed_backoff, kink_knots=OPTIMAL_KINK_KNOTS)
            retime_s += rt.timings["total_s"]
            if rt.status is not Status.OK:
                return rt
        law = law_fn(rt.trajectory, backoff, speed_backoff, rho, last)
        lp_s += law.lp_s
        programs += law.programs
        if not law.ok:
            break
        last = law.base
        if max_window_s is not None and law.window_s > max_window_s:
            return RetimeResult(Status.RETIME_INFEASIBLE, f"the averaging window {law.window_s:.3f} s exceeds the cap "
                                f"{max_window_s:.3f} s", None, rt.gridpoints,
                                dict(rt.timings, retime_s=retime_s, window_s=law.window_s,
                                     min_duration_s=law.trajectory.duration_s))
        tries += 1
        sample = law.trajectory.sample_uniform(1000.0)
        qc = quick_check(*sample, lim)
        if qc.peak_rate_nm_s > rate * (1.0 + RATE_TOL):
            rho *= OPTIMAL_RHO_STEP * rate / qc.peak_rate_nm_s
            continue
        if not qc.limits_ok(lim):
            backoff += max(qc.tau_over_nm, 0.0) + 0.02
            if qc.speed_over_rad_s > lim.speed_tol_rad_s:
                speed_backoff *= 0.99
            continue
        rep, dt = yield ("verify", law.trajectory, *sample)
        verify_s += dt
        peak = qc.peak_rate_nm_s
        if rep.between is not None:
            peak = max(peak, max(rep.between.peak_rate_bound_nm_s))
        if rep.ok and peak <= rate * (1.0 + RATE_TOL):
            info = dict(rt.timings, retime_s=retime_s, verify_s=verify_s, attempts=attempt + 1, tries=tries,
                        window_s=law.window_s, tau_backoff_nm=backoff, speed_backoff=speed_backoff,
                        method="optimal", lp_s=lp_s, programs=programs, rho=rho)
            return law.trajectory, rep, peak, info
        if rep.ok or all(v.constraint.startswith("rate") for v in rep.violations):
            # the samples kept the rate (the quick check passed) but the proven bound between them
            # did not: a small step (the bound is conservative where the law's pieces meet)
            rho *= max(OPTIMAL_RHO_STEP * rate / max(peak, rate), OPTIMAL_RHO_BETWEEN_STEP)
            continue
        backoff += max((v.amount for v in rep.violations if v.constraint.startswith("tau")), default=0.0) + 0.02
        if any(v.constraint.startswith("qd") for v in rep.violations):
            speed_backoff *= 0.99
    if fallback is None:
        return RetimeResult(Status.RETIME_INFEASIBLE, f"no near-optimal rate-limited law after {RATE_ATTEMPTS} "
                            "attempts", None, 0, {"retime_s": retime_s, "lp_s": lp_s})
    out = yield from fallback()
    if not isinstance(out, RetimeResult):
        traj, rep, peak, info = out
        out = traj, rep, peak, dict(info, lp_s=lp_s, programs=programs, retime_s=info["retime_s"] + retime_s)
    return out
