"""One rest-to-rest motion phase of a task along its planned joint path: re-check, retime, verify.

``retime_phase`` re-checks the joint spline against the phase's workspace, retimes it with TOPP-RA
under the (robust) torque limits and verifies it densely: Pinocchio at 1 kHz, then proven torque (and torque-rate) bounds between
the samples (``torso_planner.verify.between.verify_between_samples``). With a torque-rate limit (N m/s)
the law is, by the task's ``retime_method`` (``torso_planner.tasks.rate_limited``): "optimal", the near
time-optimal law of ``torso_planner.retime.rate_lp`` (linear programs on TOPP-RA's grid, averaged over
10 ms), or "smooth", TOPP-RA's law averaged over the window (``torso_planner.retime.smooth``) that
keeps |d tau2/dt|, |d tau3/dt| below the limit; in both the limits are tightened when a try leaves
one. The tries are judged with closed-form torques (``torso_planner.retime.quick_check``), only the
accepted one by the full verification.
A phase that fails verification is never returned as ok. ``PhaseResult`` is the outcome of every
phase of a task (``torso_planner.tasks.phase_list``), its dwells included.
"""
from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass, field

import numpy as np

from torso_planner.plan.joint_path import JointPath, recheck
from torso_planner.retime import RetimeResult, retime
from torso_planner.retime.robust import Robustness
from torso_planner.status import Status
from torso_planner.retime.inputs import tau_limits as shrunk_tau_limits
from torso_planner.retime.rate_lp import rate_limited_law
from torso_planner.tasks.rate_limited import (RATE_ATTEMPTS, RATE_TOL, optimal_rate_steps, quick_limits,
                                             rate_limited_steps)
from torso_planner.verify.between import verify_between_samples
from torso_planner.verify.report import VerifyReport, with_between
from torso_planner.verify.verify import verify

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class PhaseResult:
    """One phase of the lift: its plan, joint path, retiming and verification."""

    name: str
    payload_kg: float
    status: Status
    reason: str
    tcp_path: np.ndarray | None = None
    joint_path: JointPath | None = None
    duration_s: float = 0.0
    verify: VerifyReport | None = None
    plan_timings: dict = field(default_factory=dict)
    retime_timings: dict = field(default_factory=dict)
    n_validity_checks: int = 0
    planner_direct: bool = False
    trajectory: object | None = None

    @property
    def retime_s(self) -> float:
        """Wall time spent retiming [s]: for a rate-limited phase every TOPP-RA try, the averaging and
        the closed-form checks of its loop (its final dense verification is ``verify.elapsed_s``)."""
        rt = self.retime_timings
        if "rate_limited_total_s" in rt:
            return max(0.0, rt["rate_limited_total_s"] - (self.verify.elapsed_s if self.verify is not None else 0.0))
        return float(rt.get("total_s", 0.0))


def retime_phase(name, jp: JointPath, dyn, torso, tau_limits, task, payload_kg, robust: Robustness, *, ws=None,
                 tcp_path=None, base: dict | None = None, max_window_s: float | None = None) -> PhaseResult:
    """Re-check, retime and verify one rest-to-rest phase along a given joint path.

    Args:
        name: phase name; jp: the joint path (waypoints (M, 3) [rad] at s in [0, 1]).
        dyn: the dynamics model, or a tuple of models (the payload interval's ends), whose torques
            must stay inside the limits; torso: the ``Torso``; tau_limits: ((lo2, hi2), (lo3, hi3)) [N m].
        task: the retiming settings (``gridpoints``, ``accel_limit_rad_s2``, ``torque_rate_nm_s``).
        payload_kg: the phase's nominal payload [kg] (reported); robust: the payload interval,
            disturbance bound and headroom (``torso_planner.retime.robust``).
        ws: the workspace the joint spline is re-checked against (None: no re-check).
        tcp_path: the planned TCP path to report (None: the joint path's TCP points).
        base: PhaseResult fields already known (plan timings, validity checks, direct).
        max_window_s: with a torque-rate limit, give up (``RETIME_INFEASIBLE``) once the averaging
            window exceeds this [s] (the phase would last longer than that): a caller comparing
            alternatives (``torso_planner.tasks.corner_split``) prunes those that cannot win. None: no cap.
    """
    return begin_retime_phase(name, jp, dyn, torso, tau_limits, task, payload_kg, robust, ws=ws, tcp_path=tcp_path,
                              base=base, max_window_s=max_window_s).finish()


class PendingPhase:
    """A phase retimed up to its first dense verification (``begin_retime_phase``); ``finish()`` completes it.

    A caller comparing alternative retimings of a phase (``torso_planner.tasks.corner_split``) verifies only the
    ones that can still win: until then a rate-limited phase holds its first try that passed the
    closed-form checks (or, paused, its TOPP-RA law and window so far), whose duration is a lower
    bound of the final one (the window only widens, the TOPP-RA limits only tighten; TOPP-RA is
    time-optimal under its limits, so tighter limits do not shorten it). ``finish()`` verifies it densely (Pinocchio at the 1 kHz
    samples, then the bounds between them) and goes on exactly as ``retime_phase`` would, whose
    result it returns. Not a result (it holds a suspended computation), hence not frozen.

    Attributes:
        lower_bound_s: a lower bound [s] of the finished phase's duration (its duration once done;
            inf when it failed).
        window_s: the smoothing window [s] of the held try (0.0 without a rate limit, inf when it failed);
            a lower bound of the final window.
        capped: the phase gave up at ``max_window_s`` (not a property of the path).
    """

    def __init__(self, steps=None, verify_fn=None, conclude=None, *, result: PhaseResult | None = None):
        self._steps, self._verify, self._conclude, self._result = steps, verify_fn, conclude, result
        self._wall = self._cpu = 0.0
        self._request = None
        self.capped = False
        if result is None:
            self._advance(None)

    def _advance(self, sent):
        """Run the loop until it asks for a verification (or ends); its active time is counted."""
        w, c = time.perf_counter(), time.process_time()
        try:
            self._request = self._steps.send(sent)
        except StopIteration as stop:
            self._request = None
            self._wall += time.perf_counter() - w
            self._cpu += time.process_time() - c
            self._result = self._conclude(stop.value, self._wall, self._cpu)
            self.capped = isinstance(stop.value, RetimeResult) and "min_duration_s" in stop.value.timings
            return
        self._wall += time.perf_counter() - w
        self._cpu += time.process_time() - c

    @property
    def done(self) -> bool:
        return self._result is not None

    @property
    def lower_bound_s(self) -> float:
        if self._result is not None:
            r = self._result
            return r.duration_s if r.status is Status.OK else math.inf
        if self._request[0] == "paused":
            return float(self._request[1])
        return float(self._request[1].duration_s)

    @property
    def window_s(self) -> float:
        if self._result is not None:
            r = self._result
            return r.retime_timings.get("window_s", 0.0) if r.status is Status.OK else math.inf
        if self._request[0] == "paused":
            return float(self._request[2])
        return float(self._request[1].window_s)

    @property
    def capped_min_duration_s(self) -> float:
        """A lower bound [s] of the duration the phase would have without ``max_window_s``, when it gave
        up there (its TOPP-RA law plus the window it stopped at); inf otherwise."""
        return float(self._result.retime_timings["min_duration_s"]) if self.capped else math.inf

    @property
    def result(self) -> PhaseResult | None:
        """The finished phase (None until ``finish()``, or until it failed before its verification)."""
        return self._result

    def finish(self) -> PhaseResult:
        """The phase verified densely and completed (computed once)."""
        while self._result is None:
            if self._request[0] == "paused":
                self._advance(None)
                continue
            w, c = time.perf_counter(), time.process_time()
            rep = self._verify(*self._request[1:])
            dt = time.perf_counter() - w
            self._wall += dt
            self._cpu += time.process_time() - c
            self._advance((rep, dt))
        return self._result


def begin_retime_phase(name, jp: JointPath, dyn, torso, tau_limits, task, payload_kg, robust: Robustness, *,
                       ws=None, tcp_path=None, base: dict | None = None, max_window_s: float | None = None,
                       pause_window_s: float | None = None) -> PendingPhase:
    """``retime_phase`` up to the first dense verification of a rate-limited phase (``PendingPhase``).

    Without a torque-rate limit, or when the phase fails before (re-check, TOPP-RA, the window cap),
    the returned ``PendingPhase`` is already done. Arguments as ``retime_phase``; with
    ``pause_window_s`` [s] it stops earlier, the first time the averaging window exceeds it (a
    caller that only needs a short phase learns that it is not one without the tries that follow;
    ``finish()`` goes on from there, to the result ``retime_phase`` gives).
    """
    base = dict(name=name, payload_kg=payload_kg) if base is None else dict(base)
    tcp_path = jp.tcp if tcp_path is None else tcp_path
    if ws is not None:
        ok, s_bad = recheck(ws, jp)
        if not ok:
            return PendingPhase(result=PhaseResult(
                status=Status.PATH_INVALID, tcp_path=tcp_path, joint_path=jp,
                reason=f"{name}: the joint spline leaves the workspace at s = {s_bad:.3f}", **base))
    amax = None if task.accel_limit_rad_s2 is None else (float(task.accel_limit_rad_s2),) * 3
    rate = task.torque_rate_nm_s

    def _retime(backoff, speed_backoff, refine_grid=False, kink_knots=None):
        return retime(jp.q, dyn, tau_limits, torso.speed_limits_rad_s, s=jp.s, gridpoints=task.gridpoints,
                      accel_limits_rad_s2=amax, tau_shift_nm=robust.shift_fn(torso), tau_backoff_nm=backoff,
                      speed_backoff=speed_backoff, refine_grid=refine_grid, kink_knots=kink_knots)

    def _verify(traj, t, q, qd, qdd):
        """Pinocchio at the 1 kHz samples, then the bounds between them (torque; torque rate if limited)."""
        rep = verify(t, q, qd, qdd, torso, dyn, tau_limits, accel_limits_rad_s2=amax,
                     tau_shift_nm=robust.shift_nm(torso, q[:, 1:3]))
        if not rep.ok:
            return rep
        return with_between(rep, verify_between_samples(
            traj, torso, dyn, tau_limits, rate_hz=1000.0, torque_rate_limit_nm_s=rate,
            force_margin_n=robust.force_margin_n, headroom_nm=robust.headroom_nm))

    def _result(traj, rep, peak_rate):
        status = Status.OK if rep.ok else Status.VERIFY_FAILED
        reason = "" if rep.ok else f"{name}: dense verification failed: {rep.violations[0].message}"
        if rep.ok and rate is not None and peak_rate > rate * (1.0 + RATE_TOL):
            status, reason = Status.RETIME_INFEASIBLE, (f"{name}: torque rate {peak_rate:.0f} N m/s above the limit "
                                                        f"{rate:g} N m/s after {RATE_ATTEMPTS} attempts")
        return PhaseResult(status=status, reason=reason, tcp_path=tcp_path, joint_path=jp,
                           duration_s=traj.duration_s, verify=rep, trajectory=traj, **base)

    def _failed(rt):
        return PhaseResult(status=rt.status, reason=f"{name}: {rt.reason}", tcp_path=tcp_path, joint_path=jp, **base)

    if rate is None:
        law = _unlimited_law(_retime, _verify, base)
        return PendingPhase(result=_failed(law) if isinstance(law, RetimeResult) else _result(*law, 0.0))

    def conclude(out, wall_s, cpu_s):
        if isinstance(out, RetimeResult):
            base["retime_timings"] = dict(out.timings, rate_limited_total_s=wall_s, rate_limited_cpu_s=cpu_s)
            return _failed(out)
        traj, rep, peak_rate, info = out
        # retime, averaging and their checks, all attempts; the TOPP-RA settings of the last attempt
        base["retime_timings"] = dict(info, rate_limited_total_s=wall_s, rate_limited_cpu_s=cpu_s)
        return _result(traj, rep, peak_rate)

    lim = quick_limits(dyn, torso, tau_limits, amax, robust)

    def _smooth():
        return rate_limited_steps(_retime, lim, rate, max_window_s, pause_window_s)

    if getattr(task, "retime_method", "optimal") == "smooth" or amax is not None:
        return PendingPhase(_smooth(), _verify, conclude)

    def _law(topp, backoff, speed_backoff, rho, start):
        return rate_limited_law(topp, dyn, shrunk_tau_limits(tau_limits, backoff), rate,
                                np.asarray(torso.speed_limits_rad_s, dtype=float) * speed_backoff,
                                shift_fn=robust.shift_fn(torso), rho=rho, start=start)

    return PendingPhase(optimal_rate_steps(_retime, _law, lim, rate, max_window_s, _smooth), _verify, conclude)


REFINED_ATTEMPTS = 5
"""TOPP-RA runs on the refined grid (``retime(refine_grid=True)``) of a phase without a rate limit
whose plain law failed its verification."""
NOMINAL_ATTEMPTS = 3
"""TOPP-RA runs of a phase without a rate limit when only the between-samples torque bound fails."""


def _unlimited_law(retime_fn, verify_fn, base: dict):
    """The law of a phase without a torque-rate limit: TOPP-RA's (``retime_fn(tau_backoff_nm,
    speed_backoff, refine_grid)``), verified densely (``verify_fn(trajectory, t, q, qd, qdd)``), its
    torque limits tightened while only the bound between the samples fails. Returns (trajectory,
    report), or the failed ``RetimeResult``; the TOPP-RA timings go to ``base["retime_timings"]``."""
    # first on the plain grid; if that law fails its verification, once more on a grid refined
    # until the law keeps the limits between the gridpoints too (``retime``'s ``refine_grid``:
    # scene paths, whose torque varies too fast along s for N intervals)
    for refine in (False, True):
        backoff = 0.2
        for _ in range(REFINED_ATTEMPTS if refine else NOMINAL_ATTEMPTS):
            rt = retime_fn(backoff, 0.995, refine)
            base["retime_timings"] = dict(rt.timings, refine_grid=True) if refine else dict(rt.timings)
            if rt.status is not Status.OK:
                return rt
            traj = rt.trajectory
            rep = verify_fn(traj, *traj.sample_uniform(1000.0))
            between = [v.amount for v in rep.violations if v.constraint.endswith("_between")]
            if rep.ok or len(between) != len(rep.violations):
                break
            if refine:      # the largest excess of the bound (not only of the violations listed first)
                between.append(max(rep.between.tau_over_nm))
            backoff += max(between) + 0.02     # only the bound between samples: tighter TOPP-RA limits
        if rep.ok:
            break
    return traj, rep
