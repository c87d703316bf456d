"""One phase from the consecutive rest-to-rest pieces of a phase split at its corners.

Their trajectories played one after the other (``PiecewiseTrajectory``), their joint paths and
verification reports joined (``torso_planner.tasks.corner_split`` splits a slow scene phase).
"""
from __future__ import annotations

from dataclasses import replace

import numpy as np

from torso_planner.errors import InvalidInputError
from torso_planner.plan.joint_path import JointPath
from torso_planner.retime.trajectory import PiecewiseTrajectory
from torso_planner.status import Status
from torso_planner.tasks.phase import PhaseResult
from torso_planner.verify.report import BetweenReport, VerifyReport


def join_pieces(name: str, results, *, tcp_path=None, base: dict | None = None) -> PhaseResult:
    """One ``PhaseResult`` from the OK results of consecutive rest-to-rest pieces.

    The trajectory is their ``PiecewiseTrajectory``; the joint path their waypoints (junctions once,
    s by cumulative TCP length); the verification their reports joined (samples, peaks, between-samples
    bounds: the worst piece's; violations shifted to the phase's time).
    """
    results = list(results)
    if not results or any(r.status is not Status.OK or r.trajectory is None for r in results):
        raise InvalidInputError("results", "needs one or more OK pieces with trajectories")
    base = dict(name=name, payload_kg=results[0].payload_kg) if base is None else dict(base)
    traj = PiecewiseTrajectory(tuple(r.trajectory for r in results))
    starts = traj.start_times_s
    jps = [r.joint_path for r in results]
    lengths = np.array([jp.length_m for jp in jps])
    offs = np.concatenate([[0.0], np.cumsum(lengths)[:-1]])
    total = float(lengths.sum())
    s = np.concatenate([(o + jp.s[int(k > 0):] * L) / total for k, (jp, o, L) in enumerate(zip(jps, offs, lengths))])
    jp = JointPath(s=s, tcp=np.vstack([j.tcp[int(k > 0):] for k, j in enumerate(jps)]),
                   q=np.vstack([j.q[int(k > 0):] for k, j in enumerate(jps)]), length_m=total)
    reps = [r.verify for r in results]
    shift = lambda vs, t0: tuple(replace(v, time_s=v.time_s + t0) for v in vs)  # noqa: E731
    bet = [r.between for r in reps]
    between = None if any(b is None for b in bet) else BetweenReport(
        ok=all(b.ok for b in bet), n_pieces=sum(b.n_pieces for b in bet),
        violations=sum((shift(b.violations, t0) for b, t0 in zip(bet, starts)), ()),
        tau_over_nm=tuple(np.max([b.tau_over_nm for b in bet], axis=0).tolist()),
        peak_rate_bound_nm_s=tuple(np.max([b.peak_rate_bound_nm_s for b in bet], axis=0).tolist()),
        third_derivative_nm_s3=max(b.third_derivative_nm_s3 for b in bet), elapsed_s=sum(b.elapsed_s for b in bet))
    by: dict = {}
    for r in reps:
        for c, (n, worst) in r.by_constraint.items():
            n0, w0 = by.get(c, (0, 0.0))
            by[c] = (n0 + n, max(w0, worst))
    rep = VerifyReport(ok=all(r.ok for r in reps), n_samples=sum(r.n_samples for r in reps),
                       violations=sum((shift(r.violations, t0) for r, t0 in zip(reps, starts)), ()),
                       total_violations=sum(r.total_violations for r in reps), by_constraint=by,
                       max_tau_ratio=max(r.max_tau_ratio for r in reps),
                       tau_ratios=tuple(np.max([r.tau_ratios for r in reps], axis=0).tolist()),
                       max_speed_ratio=max(r.max_speed_ratio for r in reps),
                       elapsed_s=sum(r.elapsed_s for r in reps), between=between)
    base.pop("retime_timings", None)
    timings = {"total_s": sum(r.retime_s for r in results), "pieces": len(results),   # the pieces' own
               "window_s": max(r.retime_timings.get("window_s", 0.0) for r in results),
               "piece_windows_s": [r.retime_timings.get("window_s", 0.0) for r in results],
               "piece_durations_s": [r.duration_s for r in results]}
    return PhaseResult(status=Status.OK if rep.ok else Status.VERIFY_FAILED, reason="",
                       tcp_path=jp.tcp if tcp_path is None else tcp_path, joint_path=jp,
                       duration_s=traj.duration_s, verify=rep, trajectory=traj, retime_timings=timings, **base)
