"""Slow scene phases retimed again: a sparser spline along the same edges, or a split at sharp corners.

Why: the torque-rate limited law of a phase is TOPP-RA's time-optimal law averaged over one window
T (``torso_planner.retime.smooth``). A planned (q1, x, z) path is a polyline (corners; after OMPL's
smoothing, many short edges with kinks of a few degrees) and the joint spline through IK waypoints
every 1 cm bends hard at each vertex, so TOPP-RA slows sharply there; the average over T passes
each such place at the *mean* speed of the window, and the window that keeps |d tau/dt| under the
limit grows towards the whole phase (measured, 10 kg, seed 0: 7.9 s in the under-table lift, 13.7 s
in the place-shelf carry, 0.81 s in the in-bin lift, against 0.12 s on a straight lift).

``retime_split_phase`` keeps the planned phase when its window is short; else it compares, by
measurement, (1) the whole phase through waypoints every 5 and 10 cm (a spline that rounds the
kinks) and, when that stays slow, (2) splits at the vertices turning by more than
``MIN_TURN_DEG`` (the sharpest ``MAX_CANDIDATES``): every piece between two candidates (or the ends)
gets its own joint path and window, and a dynamic programme picks the partition of least total
duration (stopping at a corner is nearly free when the time-optimal law almost stops there). Every
replacement spline is certified against the phase's clearance (``certify_phase_spline``) to keep the
full margin of the planned edges (the planner's spline: half of it; the exported samples are
re-checked against the full margin), re-checked against the workspace, retimed and verified densely
by ``torso_planner.tasks.phase.retime_phase`` (robust, torque-rate limited, bounds between samples). The
shortest wins; the planned phase is one of the options, and when it wins the result is exactly
today's. Only the options that can still win are verified: each is first retimed up to its dense
verification (``torso_planner.tasks.phase.begin_retime_phase``; its duration so far bounds the final one from
below), then verified in the order of those bounds until the least is a verified duration (the
pieces of a split likewise, on the least chain); the choice is the one of verifying every option
(measured on 210 scene phases: the same, bit for bit, at about 3/4 of the CPU time). A split phase plays its pieces one after the other (``PiecewiseTrajectory``): junctions
at a path vertex, at rest with zero acceleration.
"""
from __future__ import annotations

import logging
import math
import time
from dataclasses import replace

import numpy as np

from torso_planner.errors import InvalidInputError

from torso_planner.tasks.phase import PhaseResult, begin_retime_phase
from torso_planner.retime.trajectory import PiecewiseTrajectory
from torso_planner.plan.scene_joint_path import SPACING_M, certify_phase_spline, corner_turns_rad, scene_joint_path
from torso_planner.status import Status
from torso_planner.verify.verify import BetweenReport, VerifyReport
from torso_planner.plan.joint_path import JointPath

log = logging.getLogger(__name__)

MIN_TURN_DEG = 2.0
"""Smallest turn [deg] of a vertex that may split a phase. OMPL's smoothed paths have many vertices
turning by 0.2-4 deg (in-bin lifts: 15 to 100); splitting at all of them costs far more than it
saves (in-bin seed 0: 6.5 s against 2.5 s unsplit); the search picks among the sharpest. Measured
on 10 seeds x 3 scenes: 2 deg against 5 deg shortens the in-bin tasks (max 11.5 -> 6.1 s) and
changes nothing under the table or on the shelf; 1 deg changes nothing more
(docs/implementation-notes.md)."""
GATE_WINDOW_S = 1.0
"""A phase whose unsplit smoothing window stays below this [s] is not split (straight phases:
0.12-0.24 s, smoothed in-bin lifts up to 0.8 s); the search costs several retimings. 0.5 s gave the
same durations on the 30 measured tasks."""
SPARSE_GATE_WINDOW_S = 0.3
"""A phase whose unsplit window stays below this [s] is returned as it is (straight phases: 0.12-0.24 s)."""
SPARSE_SPACINGS_M = (0.05, 0.10)
"""Waypoint spacings [m] of the sparse variants of a whole phase. OMPL's smoothed paths are polylines
with many short edges turning by 1-7 deg; the spline through waypoints every 1 cm follows every
kink, one through waypoints every 5-10 cm rounds them (certified at the full margin) and keeps
the smoothing window of a straight phase (in-bin lift, seed 0: 0.12 s instead of 0.81 s)."""
MAX_CANDIDATES = 6
"""At most this many candidate corners (the sharpest) per phase: (C + 1)(C + 2) / 2 pieces to retime."""
MIN_PIECE_WAYPOINTS = 4
"""A piece has at least this many joint waypoints (a cubic spline, not a line or a parabola): a piece
shorter than ``(MIN_PIECE_WAYPOINTS - 1) * SPACING_M`` gets them closer together. Such short pieces
sit between a sharp corner and a phase's end (in-bin lift, RRTstar with the duration objective: a
70 deg corner 1.8 cm after the lift-off pose; dropped, it left no split and the phase took 114 s
through one 112 s window; kept, 2.6 s)."""


def split_candidates(torso, path, *, min_turn_deg: float = MIN_TURN_DEG, max_candidates: int = MAX_CANDIDATES):
    """Sorted interior vertex indices of the (K, 3) path that may split it: turn > ``min_turn_deg``,
    the ``max_candidates`` sharpest."""
    turns = corner_turns_rad(torso, path)
    idx = np.flatnonzero(turns > math.radians(min_turn_deg))
    if idx.size > max_candidates:
        idx = idx[np.argsort(turns[idx])[::-1][:max_candidates]]
    return sorted(int(i) + 1 for i in idx)


def piece_spacing_m(torso, path) -> float:
    """Waypoint spacing [m] of a piece's joint path (the (K, 3) (q1, x, z) path between two split
    nodes): ``SPACING_M``, closer on a piece so short that it would have fewer than
    ``MIN_PIECE_WAYPOINTS`` waypoints (in the metric of ``scene_joint_path``)."""
    d = np.diff(np.asarray(path, dtype=float), axis=0)
    length_m = float(np.maximum(np.hypot(d[:, 1], d[:, 2]), (torso.l2_m + torso.l3_m) * np.abs(d[:, 0])).sum())
    # ceil(m_k / spacing) intervals per edge: at least ceil(length / spacing) = MIN_PIECE_WAYPOINTS - 1
    short_m = length_m / (MIN_PIECE_WAYPOINTS - 1)
    return SPACING_M if short_m >= SPACING_M or short_m <= 0.0 else short_m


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


class _Known:
    """An option already verified (a split phase): ``lower_bound_s`` is its duration [s]."""

    done = True
    window_s = 0.0
    result = None

    def __init__(self, duration_s: float):
        self.lower_bound_s = float(duration_s)


class _Unsplit:
    """The planned phase as an option: ``first`` (a ``PendingPhase`` with the gate's window cap) and,
    when that gave up at the cap, the phase again without it (``restart()``, a ``PendingPhase``),
    started only when it may still win; the interface of ``PendingPhase`` that ``_least`` uses."""

    def __init__(self, first, restart):
        self.first, self._restart, self._again = first, restart, None
        self.restart_allowed = False         # until then a capped first is out of the running

    @property
    def _capped(self) -> bool:
        return self.first.done and self.first.capped

    @property
    def done(self) -> bool:
        return self._again.done if self._again is not None else self.first.done and not self.first.capped

    @property
    def lower_bound_s(self) -> float:
        if self._again is not None:
            return max(self.first.capped_min_duration_s, self._again.lower_bound_s)
        if self._capped:
            return self.first.capped_min_duration_s if self.restart_allowed else math.inf
        return self.first.lower_bound_s

    @property
    def window_s(self) -> float:
        if self._again is not None:
            return self._again.window_s
        return math.inf if self._capped else self.first.window_s

    @property
    def result(self):
        return self._again.result if self._again is not None else self.first.result

    def finish(self) -> PhaseResult:
        r = self.first.finish()
        if not self.first.capped or not self.restart_allowed:
            return r
        if self._again is None:
            self._again = self._restart()
        return self._again.finish()


def _least(cands):
    """The (order, candidate) of least final duration (ties: least order) among ``cands``, a list of
    (order, ``PendingPhase`` or ``_Unsplit``); None when none passes.

    Candidates are finished (verified densely) in the order of their lower bounds until the least
    bound is a finished candidate's duration: every other one lasts at least as long, so only the
    candidates that could win are verified.
    """
    while True:
        live = [(c.lower_bound_s, o, c) for o, c in cands if math.isfinite(c.lower_bound_s)]
        if not live:
            return None
        _, o, c = min(live, key=lambda x: x[:2])
        if c.done:
            return o, c
        c.finish()


def _same_path(a, b) -> bool:
    """Two joint paths the retimer cannot tell apart (the same waypoints at the same s)."""
    return a.q.shape == b.q.shape and np.array_equal(a.q, b.q) and np.array_equal(a.s, b.s)


def retime_split_phase(name, path, whole_jp, clearance, margin_m, dyn, torso, tau_limits, task, payload_kg,
                       robust, *, ws=None, base: dict | None = None, min_turn_deg: float = MIN_TURN_DEG,
                       max_candidates: int = MAX_CANDIDATES, gate_window_s: float = GATE_WINDOW_S,
                       sparse_spacings_m=SPARSE_SPACINGS_M) -> PhaseResult:
    """The shortest verified retiming of a scene phase: as planned, through sparser waypoints, or split.

    Args:
        name: phase name; path: its planned (K, 3) (q1, x, z) path with certified edges.
        whole_jp: the planned joint path (``scene_joint_path(path)``, its spline certified by the planner).
        clearance: the phase's ``SceneClearance`` (its obstacles and payload hold); margin_m: the
            clearance [m] a replacement spline must keep (the margin of the planned edges).
            clearance None: the phase is retimed as planned, nothing else.
        dyn, torso, tau_limits, task, payload_kg, robust, ws, base: as ``torso_planner.tasks.phase.retime_phase``.
        min_turn_deg, max_candidates: the candidate corners (``split_candidates``).
        gate_window_s: the corners are searched only when the planned phase needs a smoothing window
            above this [s] (or fails) and no sparse variant brings it below.
        sparse_spacings_m: waypoint spacings [m] of the sparse variants of the whole phase (() for none).

    The planned phase is kept when its window is at most ``SPARSE_GATE_WINDOW_S`` or nothing is
    shorter (then the result is exactly ``retime_phase``'s). The planned phase and its sparse
    variants are retimed up to their first try that passes the closed-form checks (a lower bound of
    their duration, ``torso_planner.tasks.phase.PendingPhase``); only those that can still win are verified
    densely, least bound first, so the choice is the one of verifying them all. A sparse variant
    whose joint path is that of the planned phase or of an earlier variant is not retimed again.
    ``retime_timings`` of a replacement records ``sparse_spacing_m`` or ``split_at`` (vertex
    indices), ``pieces_evaluated``, ``split_search_s`` (wall time of the search),
    ``unsplit_duration_s`` (None when the planned phase failed, was pruned or never needed its
    verification: ``unsplit_reason`` says which) and ``unsplit_min_duration_s`` (its lower bound [s]).
    """
    t0 = time.perf_counter()
    kw = dict(ws=ws)

    def unsplit(cap_s=None, pause_s=None):
        return begin_retime_phase(name, whole_jp, dyn, torso, tau_limits, task, payload_kg, robust, tcp_path=path,
                                  base=base, max_window_s=cap_s, pause_window_s=pause_s, **kw)

    def dur(r):
        return r.duration_s if r is not None and r.status is Status.OK else math.inf

    def window(r):
        return r.retime_timings.get("window_s", 0.0) if r is not None and r.status is Status.OK else math.inf

    if clearance is None:
        return unsplit().finish()
    # the same result as uncapped whenever the cap is not reached; paused once the window shows it slow
    first = unsplit(gate_window_s, SPARSE_GATE_WINDOW_S)
    if first.window_s <= SPARSE_GATE_WINDOW_S:      # the window only widens
        r = first.finish()
        if r.status is Status.OK and window(r) <= SPARSE_GATE_WINDOW_S:
            return r                         # a smooth phase: nothing to gain
    cands: list = []                         # (order, candidate): the planned phase 0, sparse variants 1, 2, ...

    def best_known():
        """The least verified duration so far [s] (a candidate whose window exceeds it cannot win)."""
        return min((c.lower_bound_s for _, c in cands if c.done), default=math.inf)

    def cap_of(d):
        return None if math.isinf(d) else d

    # the planned phase as an option (again without the gate's cap if it gave up there, see below)
    whole = _Unsplit(first, lambda: unsplit(cap_of(best_known())))
    cands.append((0, whole))
    cost: dict = {}

    def spline(sub, spacing_m, seen=()):
        """The joint path of path ``sub`` with waypoints every ``spacing_m``, its spline certified at the
        full margin; None when it cannot be built or certified, or equals one of ``seen``."""
        try:
            jp = scene_joint_path(torso, sub, spacing_m=spacing_m)
        except InvalidInputError:
            return None
        if jp.q.shape[0] < MIN_PIECE_WAYPOINTS or any(_same_path(jp, o) for o in seen):
            return None
        return jp if certify_phase_spline(clearance, jp, margin_m).valid else None

    def begin(jp, cap_s):
        return begin_retime_phase(name, jp, dyn, torso, tau_limits, task, payload_kg, robust,
                                  max_window_s=cap_of(cap_s), **kw)

    # the whole phase through sparser waypoints (a smoother spline along the same edges)
    seen, spacing_of = [whole_jp], {}
    for i, sp_m in enumerate(sparse_spacings_m):
        jp = spline(path, sp_m, seen)
        if jp is not None:
            seen.append(jp)
            cands.append((1 + i, begin(jp, best_known())))
            spacing_of[1 + i] = sp_m
            if first.done:                   # the planned phase is decided: each variant in turn, capped
                cands[-1][1].finish()
    won = _least(cands)
    # "slow" (search the corners): the planned phase failed and no sparse variant has a short window
    if not first.done and not (won is not None and won[1].window_s <= gate_window_s):
        first.finish()
        won = _least(cands)
    first_ok = first.done and first.result.status is Status.OK
    sparse = None
    if not first_ok:
        for _, c in cands[1:]:               # the best sparse variant's window decides
            c.finish()
        won = _least(cands)
        ok = [(dur(c.result), o, c) for o, c in cands[1:] if c.result.status is Status.OK]
        sparse = min(ok, key=lambda x: x[:2])[2] if ok else None
    cands_split = split_candidates(torso, path, min_turn_deg=min_turn_deg, max_candidates=max_candidates)
    slow = not first_ok and (sparse is None or sparse.window_s > gate_window_s)
    cap = [math.inf if won is None else won[1].lower_bound_s]
    split = None
    if cands_split and slow:
        nodes = [0] + cands_split + [path.shape[0] - 1]
        m = len(nodes)

        def piece(i, j):
            """The piece between candidates i and j, retimed up to its dense verification (None: no spline)."""
            if (i, j) not in cost:
                sub = path[nodes[i]:nodes[j] + 1]
                jp = spline(sub, piece_spacing_m(torso, sub))
                cost[(i, j)] = None if jp is None else begin(jp, cap[0])
            return cost[(i, j)]

        def bound(i, j):
            p = piece(i, j)
            return math.inf if p is None else p.lower_bound_s

        for i in range(m - 1):               # split at every candidate: verified, a bound for the caps
            if piece(i, i + 1) is not None:
                piece(i, i + 1).finish()
        cap[0] = min(cap[0], sum(bound(i, i + 1) for i in range(m - 1)))
        cost[(0, m - 1)] = None              # the whole phase: its variants
        while True:
            # least total over the pieces' lower bounds; the chain's unverified pieces are verified
            # and the search repeats until the least chain is verified throughout (then no other
            # chain, each at least its bound, is shorter)
            best = [0.0] + [math.inf] * (m - 1)
            prev = [-1] * m
            for j in range(1, m):
                for i in range(j):
                    d = best[i] + bound(i, j)
                    if d < best[j]:
                        best[j], prev[j] = d, i
            if not math.isfinite(best[-1]):
                break
            chain, j = [], m - 1
            while j > 0:
                chain.append((prev[j], j))
                j = prev[j]
            chain = chain[::-1]
            todo = [c for c in chain if not cost[c].done]
            if not todo:
                split = ([nodes[i] for i, _ in chain[1:]], [cost[c].result for c in chain])
                break
            for c in todo:
                cost[c].finish()
    if split is not None:
        cands.append((1 + len(sparse_spacings_m), _Known(sum(r.duration_s for r in split[1]))))
    # the planned phase again without the gate's cap, if that stopped it: only now (capped by the
    # best option, the split's too) and only if it may still win
    whole.restart_allowed = True
    won = _least(cands)
    if won is None:                          # nothing passed: the planned phase's failure
        return whole.finish()
    order, chosen = won
    wr = whole.result
    info = dict(split_search_s=time.perf_counter() - t0,
                unsplit_reason=wr.reason if wr is not None else
                f"not verified: at least {whole.lower_bound_s:.3f} s (its TOPP-RA law and window so far), "
                "longer than the chosen",
                unsplit_duration_s=wr.duration_s if wr is not None and wr.status is Status.OK else None,
                unsplit_min_duration_s=whole.lower_bound_s,
                pieces_evaluated=sum(1 for v in cost.values() if v is not None),
                pieces_verified=sum(1 for v in cost.values() if v is not None and v.result is not None
                                    and v.result.verify is not None))
    if order == 0:                           # the planned phase: exactly retime_phase's result
        return chosen.result
    if not isinstance(chosen, _Known):
        out = replace(chosen.result, tcp_path=path, **({} if base is None else
                                                      {k: v for k, v in base.items() if k not in ("name", "payload_kg")}))
        rt = dict(out.retime_timings, sparse_spacing_m=spacing_of[order], **info)
        kind = "sparse"
    else:
        out = join_pieces(name, split[1], tcp_path=path, base=base)
        rt = dict(out.retime_timings, split_at=split[0], **info)
        kind = "split"
    # the phase's retime time is the whole search less the chosen result's final verification
    rt["total_s"] = max(0.0, info["split_search_s"] - out.verify.elapsed_s)
    rt.pop("rate_limited_total_s", None)
    log.info("%s: %s %s: %.3f s (unsplit: %s)", name, kind, rt.get("split_at", rt.get("sparse_spacing_m")),
             out.duration_s, f"{info['unsplit_duration_s']:.3f} s" if info["unsplit_duration_s"] is not None
             else info["unsplit_reason"])
    return replace(out, retime_timings=rt)
