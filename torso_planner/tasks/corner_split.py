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
(measured on 210 scene phases: the same, bit for bit, at about 3/4 of the CPU time). A split phase
plays its pieces one after the other (``PiecewiseTrajectory``, joined by
``torso_planner.tasks.piecewise_phase``): junctions at a path vertex, at rest with zero acceleration.
"""
from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass, field, replace

import numpy as np

from torso_planner.errors import InvalidInputError

from torso_planner.retime.trajectory import PiecewiseTrajectory
from torso_planner.tasks.phase import PhaseResult, begin_retime_phase, retime_phase
from torso_planner.tasks.piecewise_phase import join_pieces
from torso_planner.tasks.retime_options import KnownOption, UnsplitOption, least_option
from torso_planner.plan.scene_joint_path import SPACING_M, certify_phase_spline, corner_turns_rad, scene_joint_path
from torso_planner.status import Status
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
    optimal = None
    if clearance is not None and getattr(task, "retime_method", "smooth") != "smooth":
        # the search is gated by the smoothing window (the near-optimal method's 10 ms says nothing of
        # a slow phase): it runs with the smoothed method, and the path it chooses (each piece of a
        # split) is then retimed near-optimally, kept when shorter (on the 1 cm planned spline itself
        # the programs are far from optimal: in-bin lift 2.055 s against 1.795 s smoothed through the
        # sparser spline)
        optimal, task = task, replace(task, retime_method="smooth")
    r = _search(_Search(name, path, whole_jp, clearance, margin_m, dyn, torso, tau_limits, task, payload_kg, robust,
                        ws, base, optimal_task=optimal), min_turn_deg, max_candidates, gate_window_s, sparse_spacings_m)
    if optimal is None or isinstance(r.trajectory, PiecewiseTrajectory):
        return r
    return _optimal_on_chosen_path(r, dyn, torso, tau_limits, optimal, payload_kg, robust, ws)


def _search(s: "_Search", min_turn_deg, max_candidates, gate_window_s, sparse_spacings_m) -> PhaseResult:
    """``retime_split_phase``'s search of the phase ``s`` with its task's (smoothed) method (the other
    arguments as there)."""
    t0 = time.perf_counter()
    clearance, path, torso = s.clearance, s.path, s.torso
    if clearance is None:
        return s.unsplit().finish()
    # the same result as uncapped whenever the cap is not reached; paused once the window shows it slow
    first = s.unsplit(gate_window_s, SPARSE_GATE_WINDOW_S)
    if first.window_s <= SPARSE_GATE_WINDOW_S:      # the window only widens
        r = first.finish()
        if r.status is Status.OK and _window(r) <= SPARSE_GATE_WINDOW_S:
            return r                         # a smooth phase: nothing to gain
    # the planned phase as an option (again without the gate's cap if it gave up there, see below)
    whole = UnsplitOption(first, lambda: s.unsplit(_cap_of(s.best_known())))
    s.cands.append((0, whole))
    s.add_sparse_variants(sparse_spacings_m, first)
    won, slow = s.screen(first, gate_window_s)
    corners = split_candidates(torso, path, min_turn_deg=min_turn_deg, max_candidates=max_candidates)
    s.cap_s = math.inf if won is None else won[1].lower_bound_s
    split = s.split_at(corners) if corners and slow else None
    if split is not None:
        s.cands.append((1 + len(sparse_spacings_m), KnownOption(sum(r.duration_s for r in split[1]))))
    # the planned phase again without the gate's cap, if that stopped it: only now (capped by the
    # best option, the split's too) and only if it may still win
    whole.restart_allowed = True
    won = least_option(s.cands)
    if won is None:                          # nothing passed: the planned phase's failure
        return whole.finish()
    info = _search_info(t0, whole, s.pieces)
    if won[0] == 0:                          # the planned phase: exactly retime_phase's result
        return won[1].result
    return _replacement(s, won, split, info)


def _optimal_on_chosen_path(r: PhaseResult, dyn, torso, tau_limits, task, payload_kg, robust, ws) -> PhaseResult:
    """The near-optimal law along the joint path the smoothed search chose (the planned or a sparser
    spline; a split phase stays as it is), kept when it is shorter. ``retime_timings`` keeps the
    search's records and counts the work of both (``rate_limited_total_s``; ``rate_limited_cpu_s`` when
    the search measured it); ``smooth_duration_s`` or ``optimal_duration_s`` says what the other one
    gave (None: it failed)."""
    if r.status is not Status.OK or r.joint_path is None or isinstance(r.trajectory, PiecewiseTrajectory):
        return r
    base = dict(name=r.name, payload_kg=r.payload_kg, plan_timings=r.plan_timings,
                n_validity_checks=r.n_validity_checks, planner_direct=r.planner_direct)
    o = retime_phase(r.name, r.joint_path, dyn, torso, tau_limits, task, payload_kg, robust, ws=ws,
                     tcp_path=r.tcp_path, base=base)
    keys = ("rate_limited_total_s", "rate_limited_cpu_s") if "rate_limited_cpu_s" in r.retime_timings \
        else ("rate_limited_total_s",)                      # a search's CPU time is not measured
    both = {key: r.retime_timings.get(key, 0.0) + o.retime_timings.get(key, 0.0) for key in keys}
    if o.status is not Status.OK or o.duration_s >= r.duration_s:
        return replace(r, retime_timings=dict(r.retime_timings, **both,
                                              optimal_duration_s=o.duration_s if o.status is Status.OK else None))
    kept = {k: v for k, v in r.retime_timings.items() if k not in o.retime_timings and k not in keys}
    rt = {k: v for k, v in o.retime_timings.items() if k in both or k != "rate_limited_cpu_s"}
    return replace(o, retime_timings=dict(rt, **kept, **both, smooth_duration_s=r.duration_s))


def _window(r) -> float:
    """The smoothing window [s] of a phase result (inf unless it is OK)."""
    return r.retime_timings.get("window_s", 0.0) if r is not None and r.status is Status.OK else math.inf


def _cap_of(d):
    """A window cap [s] for ``begin_retime_phase`` (None: inf, no cap)."""
    return None if math.isinf(d) else d


@dataclass
class _Search:
    """The options of one phase under comparison in ``retime_split_phase`` (its arguments, the options
    so far). Not a result (it holds pending retimings), hence not frozen.

    Attributes (besides the phase's): cands: (order, option): the planned phase 0, the sparse variants
    1, 2, ..., a split last; pieces: {(i, j): the piece between split nodes i and j retimed up to its
    dense verification, None without a certified spline}; spacing_of: {order: waypoint spacing [m] of
    a sparse variant}; cap_s: the window cap of the pieces begun from now on [s] (inf: none); optimal_task:
    the task whose near-optimal method retimes the pieces of a winning split too (None: not).
    """

    name: str
    path: np.ndarray
    whole_jp: JointPath
    clearance: object
    margin_m: float
    dyn: object
    torso: object
    tau_limits: object
    task: object
    payload_kg: float
    robust: object
    ws: object = None
    base: dict | None = None
    cands: list = field(default_factory=list)
    pieces: dict = field(default_factory=dict)
    spacing_of: dict = field(default_factory=dict)
    optimal_task: object = None
    cap_s: float = math.inf

    def unsplit(self, cap_s=None, pause_s=None):
        """The planned phase retimed up to its dense verification (``begin_retime_phase``)."""
        return begin_retime_phase(self.name, self.whole_jp, self.dyn, self.torso, self.tau_limits, self.task,
                                  self.payload_kg, self.robust, tcp_path=self.path, base=self.base,
                                  max_window_s=cap_s, pause_window_s=pause_s, ws=self.ws)

    def begin(self, jp, cap_s):
        """Joint path ``jp`` retimed up to its dense verification, its window capped at ``cap_s`` [s] (inf: none)."""
        return begin_retime_phase(self.name, jp, self.dyn, self.torso, self.tau_limits, self.task, self.payload_kg,
                                  self.robust, max_window_s=_cap_of(cap_s), ws=self.ws)

    def best_known(self) -> float:
        """The least verified duration so far [s] (a candidate whose window exceeds it cannot win)."""
        return min((c.lower_bound_s for _, c in self.cands if c.done), default=math.inf)

    def spline(self, sub, spacing_m, seen=()):
        """The joint path of path ``sub`` with waypoints every ``spacing_m``, its spline certified at the
        full margin; None when it cannot be built or certified, or equals one of ``seen``."""
        try:
            jp = scene_joint_path(self.torso, sub, spacing_m=spacing_m)
        except InvalidInputError:
            return None
        if jp.q.shape[0] < MIN_PIECE_WAYPOINTS or any(_same_path(jp, o) for o in seen):
            return None
        return jp if certify_phase_spline(self.clearance, jp, self.margin_m).valid else None

    def add_sparse_variants(self, spacings_m, first) -> None:
        """The whole phase through sparser waypoints (a smoother spline along the same edges) as options."""
        seen = [self.whole_jp]
        for i, sp_m in enumerate(spacings_m):
            jp = self.spline(self.path, sp_m, seen)
            if jp is not None:
                seen.append(jp)
                self.cands.append((1 + i, self.begin(jp, self.best_known())))
                self.spacing_of[1 + i] = sp_m
                if first.done:               # the planned phase is decided: each variant in turn, capped
                    self.cands[-1][1].finish()

    def screen(self, first, gate_window_s: float):
        """(the least option so far or None, whether the phase is slow: the planned phase ``first``
        failed and no sparse variant has a window up to ``gate_window_s`` [s]; then the corners are searched)."""
        won = least_option(self.cands)
        if not first.done and not (won is not None and won[1].window_s <= gate_window_s):
            first.finish()
            won = least_option(self.cands)
        first_ok = first.done and first.result.status is Status.OK
        sparse = None
        if not first_ok:
            for _, c in self.cands[1:]:      # the best sparse variant's window decides
                c.finish()
            won = least_option(self.cands)
            ok = [(c.result.duration_s, o, c) for o, c in self.cands[1:] if c.result.status is Status.OK]
            sparse = min(ok, key=lambda x: x[:2])[2] if ok else None
        return won, not first_ok and (sparse is None or sparse.window_s > gate_window_s)

    def piece(self, nodes, i: int, j: int):
        """The piece between split nodes i and j, retimed up to its dense verification (None: no spline)."""
        if (i, j) not in self.pieces:
            sub = self.path[nodes[i]:nodes[j] + 1]
            jp = self.spline(sub, piece_spacing_m(self.torso, sub))
            self.pieces[(i, j)] = None if jp is None else self.begin(jp, self.cap_s)
        return self.pieces[(i, j)]

    def bound(self, nodes, i: int, j: int) -> float:
        """A lower bound [s] of the piece between split nodes i and j (inf without one)."""
        p = self.piece(nodes, i, j)
        return math.inf if p is None else p.lower_bound_s

    def split_at(self, corners):
        """The shortest verified split of the phase at some of ``corners`` (vertex indices): (the
        vertices split at, the pieces' results), or None when no chain of pieces passes."""
        nodes = [0] + corners + [self.path.shape[0] - 1]
        m = len(nodes)
        for i in range(m - 1):               # split at every candidate: verified, a bound for the caps
            if self.piece(nodes, i, i + 1) is not None:
                self.piece(nodes, i, i + 1).finish()
        self.cap_s = min(self.cap_s, sum(self.bound(nodes, i, i + 1) for i in range(m - 1)))
        self.pieces[(0, m - 1)] = None       # the whole phase: its variants
        while True:
            # the chain's unverified pieces are verified and the search repeats until the least chain
            # is verified throughout (then no other chain, each at least its bound, is shorter)
            chain = self.least_chain(nodes)
            if chain is None:
                return None
            todo = [c for c in chain if not self.pieces[c].done]
            if not todo:
                return [nodes[i] for i, _ in chain[1:]], [self.pieces[c].result for c in chain]
            for c in todo:
                self.pieces[c].finish()

    def least_chain(self, nodes):
        """The pieces [(i, j), ...] from the first split node to the last of least total over their
        lower bounds (a dynamic programme); None when every chain has an infinite bound."""
        m = len(nodes)
        best = [0.0] + [math.inf] * (m - 1)
        prev = [-1] * m
        for j in range(1, m):
            for i in range(j):
                d = best[i] + self.bound(nodes, i, j)
                if d < best[j]:
                    best[j], prev[j] = d, i
        if not math.isfinite(best[-1]):
            return None
        chain, j = [], m - 1
        while j > 0:
            chain.append((prev[j], j))
            j = prev[j]
        return chain[::-1]


def _search_info(t0: float, whole: UnsplitOption, pieces: dict) -> dict:
    """What the ``retime_timings`` of a replacement record of the search begun at ``t0`` (``perf_counter``)."""
    wr = whole.result
    return dict(split_search_s=time.perf_counter() - t0,
                unsplit_reason=wr.reason if wr is not None else
                f"not verified: at least {whole.lower_bound_s:.3f} s (its TOPP-RA law and window so far), "
                "longer than the chosen",
                unsplit_duration_s=wr.duration_s if wr is not None and wr.status is Status.OK else None,
                unsplit_min_duration_s=whole.lower_bound_s,
                pieces_evaluated=sum(1 for v in pieces.values() if v is not None),
                pieces_verified=sum(1 for v in pieces.values() if v is not None and v.result is not None
                                    and v.result.verify is not None))


def _replacement(s: _Search, won, split, info: dict) -> PhaseResult:
    """The winning sparse variant or split ``won`` (order, option) as the phase's result, ``info`` and
    the search's time in its ``retime_timings``; ``split``: (vertices, the pieces' results) or None."""
    t0 = time.perf_counter()
    order, chosen = won
    if not isinstance(chosen, KnownOption):
        kept = {} if s.base is None else {k: v for k, v in s.base.items() if k not in ("name", "payload_kg")}
        out = replace(chosen.result, tcp_path=s.path, **kept)
        rt = dict(out.retime_timings, sparse_spacing_m=s.spacing_of[order], **info)
        kind = "sparse"
    else:
        pieces = split[1]
        if s.optimal_task is not None:
            pieces = [_optimal_on_chosen_path(p, s.dyn, s.torso, s.tau_limits, s.optimal_task, s.payload_kg, s.robust,
                                              s.ws) for p in pieces]
        out = join_pieces(s.name, pieces, tcp_path=s.path, base=s.base)
        rt = dict(out.retime_timings, split_at=split[0], **info)
        kind = "split"
    # retime time: the search and the near-optimal pieces, less the final verification (CPU: not measured)
    search_s = info["split_search_s"] + (time.perf_counter() - t0)
    rt["total_s"] = max(0.0, search_s - out.verify.elapsed_s)
    if "rate_limited_total_s" in rt:
        rt["rate_limited_total_s"] = search_s
    rt.pop("rate_limited_cpu_s", None)
    log.info("%s: %s %s: %.3f s (unsplit: %s)", s.name, kind, rt.get("split_at", rt.get("sparse_spacing_m")),
             out.duration_s, f"{info['unsplit_duration_s']:.3f} s" if info["unsplit_duration_s"] is not None
             else info["unsplit_reason"])
    return replace(out, retime_timings=rt)
