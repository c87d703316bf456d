"""The vectorized feasibility checker: the paper's kinematic x dynamic workspace, with margins.

How the exact Cartesian test works (no trigonometry at run time). For a TCP point p with
r^2 = |p|^2, the elbow e of the unique q3 >= 0 solution is the circle-circle intersection

    r^2 e = (A x - H z, A z + H x),  A = (r^2 + l2^2 - l3^2) / 2,  H = sqrt(l2^2 r^2 - A^2),

and r^2 d = r^2 p - r^2 e is r^2 times the second link l3 u(q2 + q3). Then every constraint of
the paper is a sign test or a linear inequality:

* q3 in [q3_min, q3_max]      <=>  r^2 in [R(q3_max)^2, R(q3_min)^2]       (arcs 2, 5; law of cosines)
* q2 in [q2_min, q2_max]      <=>  e in an angular sector                (arcs 1, 4)
* q2 + q3 in [min, max]       <=>  d in an angular sector                (arcs 3, 6)
* tau2 = -(z F_x - x F_z)     linear in p                               (eq. 8, lines)
* tau3 = -(d_z F_x - d_x F_z) linear in d                               (eq. 9-15, semicircles)

With margins, tau_i is shifted by |J_i| rho (|J_1| = |p|, |J_2| = l3, rho the load-disc radius)
and by the torque headroom, q3_min is raised, and the exact distance to the Table II arcs must be
at least the clearance margin. The joint-space truth (``joint_truth.py``: IK + Table I + eq. 5)
is a separate implementation used as the oracle in tests and benchmarks.
"""
from __future__ import annotations

import math
import os
import sys
import threading
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np

from .validate import as_points, interval
from .boundaries import kinematic_arcs, tau2_lines, tau3_semicircles
from .errors import InvalidInputError
from .geometry import Arc, Line, in_sector
from .load import Load
from .margins import Margins
from .torso import Torso

_CHUNK = 16384            # points per numpy pass: keeps temporaries in cache
def _threads_from_env() -> int:
    txt = os.environ.get("TORSO_FEASIBILITY_THREADS", "").strip()
    return int(txt) if txt.isdigit() and int(txt) > 0 else min(4, os.cpu_count() or 1)


_THREADS = _threads_from_env()
"""Threads for big batches (> 2 chunks); ``TORSO_FEASIBILITY_THREADS=1`` when processes already use every core."""
_pool: ThreadPoolExecutor | None = None

# Cell lookup table (a conservative, exact prefilter of ``valid`` for big batches): an
# _LUT_CELLS x _LUT_CELLS grid over the reachable disc; a cell is "pure" when no zero set of any
# sign test of ``_valid_chunk`` comes within its half-diagonal, so every point in it has the
# centre's answer; points in the other cells take the exact path. Built lazily, once a
# Workspace has checked _LUT_AFTER_POINTS points in batches of at least _LUT_MIN_BATCH.
_LUT_CELLS = 256          # one byte per axis: the (x, z) cell bytes read as a uint16 are the index
_LUT_AFTER_POINTS = 1 << 19
_LUT_MIN_BATCH = 4096
_LUT_IMPURE, _LUT_INVALID, _LUT_VALID = 2, 0, 1
_LUT_OK = sys.byteorder == "little"
_LUT_LOCK = threading.Lock()   # module level, so that a Workspace stays picklable


def _executor() -> ThreadPoolExecutor:
    global _pool
    if _pool is None:
        _pool = ThreadPoolExecutor(max_workers=_THREADS, thread_name_prefix="feasibility")
    return _pool


def _for_chunks(n: int, work) -> None:
    """Call ``work(i, j)`` on consecutive chunks [i, j) of _CHUNK covering [0, n), threaded if big."""
    if n <= 2 * _CHUNK:
        work(0, n)
        return
    if _THREADS == 1:
        for i in range(0, n, _CHUNK):
            work(i, min(i + _CHUNK, n))
        return
    for _ in _executor().map(lambda i: work(i, min(i + _CHUNK, n)), range(0, n, _CHUNK)):
        pass


def _map_chunks(n: int, work, dtype, tail: tuple[int, ...] = ()) -> np.ndarray:
    """(n, *tail) array with ``out[i:j] = work(i, j)`` over chunks of _CHUNK, on the thread pool if big.

    Memory beyond ``out``: one chunk's temporaries per thread (``work`` sees at most _CHUNK rows).
    """
    if n <= 2 * _CHUNK:
        return np.asarray(work(0, n), dtype=dtype)
    out = np.empty((n, *tail), dtype=dtype)

    def one(i: int, j: int) -> None:
        out[i:j] = work(i, j)

    _for_chunks(n, one)
    return out


def _half_planes(start: float, end: float):
    """Sector [start, end] (span <= pi) as half-planes (cx, cz) with cx*vx + cz*vz >= 0; dedup."""
    hp = [(math.cos(start), -math.sin(start)), (-math.cos(end), math.sin(end))]
    if abs(hp[0][0] - hp[1][0]) < 1e-15 and abs(hp[0][1] - hp[1][1]) < 1e-15:
        hp = hp[:1]
    return tuple(hp)


def _arc_consts(a: Arc) -> tuple:
    """(cx, cz, R, (2, 2) end points, half-planes of the span or None if span > pi, arc) for ``_arc_distance``."""
    return (a.center[0], a.center[1], a.radius_m, a.endpoints(),
            _half_planes(a.theta_start_rad, a.theta_end_rad) if a.span_rad <= math.pi else None, a)


def _arc_distance(x: np.ndarray, z: np.ndarray, consts: tuple) -> np.ndarray:
    """Exact distance [m] of points (x, z), each (n,), to one clipped arc (``Arc.distance``, trig-free)."""
    cx, cz, R, ends, planes, arc = consts
    vx = x - cx
    vz = z - cz
    if planes is None:
        span = in_sector(vx, vz, arc.theta_start_rad, arc.theta_end_rad)
    else:
        span = np.ones(x.shape, dtype=bool)
        for px, pz in planes:
            span &= (px * vx + pz * vz) >= 0.0
    w0x, w0z, w1x, w1z = x - ends[0, 0], z - ends[0, 1], x - ends[1, 0], z - ends[1, 1]
    w0x *= w0x
    w0z *= w0z
    w0x += w0z
    w1x *= w1x
    w1z *= w1z
    w1x += w1z
    np.minimum(w0x, w1x, out=w0x)
    np.sqrt(w0x, out=w0x)                       # distance to the nearer end point
    vx *= vx
    vz *= vz
    vx += vz
    np.sqrt(vx, out=vx)
    vx -= R
    np.abs(vx, out=vx)                          # distance to the circle
    np.copyto(w0x, vx, where=span)
    return w0x


def _argmin_rows(t: np.ndarray) -> np.ndarray:
    """Column-wise argmin of a (K, n) array (first index on ties), as (n,) int8; K elementwise passes."""
    best = t[0].copy()
    idx = np.zeros(t.shape[1], dtype=np.int8)
    for k in range(1, t.shape[0]):
        less = t[k] < best
        idx[less] = k
        np.minimum(best, t[k], out=best)
    return idx


def _min_rows(t: np.ndarray) -> np.ndarray:
    """Column-wise minimum of a (K, n) array, (n,); K - 1 elementwise passes."""
    best = t[0].copy()
    for k in range(1, t.shape[0]):
        np.minimum(best, t[k], out=best)
    return best


@dataclass(frozen=True)
class Verdict:
    """Why one point is (in)valid: the binding constraint and its amount, in natural units."""

    valid: bool
    constraint: str
    clearance_m: float
    message: str


class Workspace:
    """Valid set of TCP points for one torso, load case, torque limits and margins.

    Args:
        torso: the robot model.
        load: the load case at the TCP (eq. 4).
        tau_limits_nm: ((tau2_min, tau2_max), (tau3_min, tau3_max)) [N m]; default: the torso's.
        margins: safety margins; default ``Margins()`` (documented defaults); ``Margins.none()``
            gives exactly the paper's region.

    Methods take (N, 2) arrays of TCP points (x, z) [m] (or a single (2,) point) and return
    (N,) arrays (or a scalar). ``valid_joints`` takes (q2, q3) [rad].
    """

    def __init__(self, torso: Torso, load: Load, tau_limits_nm=None, margins: Margins | None = None):
        if not isinstance(torso, Torso):
            raise InvalidInputError("torso", f"expected a Torso, got {type(torso).__name__}")
        if not isinstance(load, Load):
            raise InvalidInputError("load", f"expected a Load, got {type(load).__name__}")
        if tau_limits_nm is None:
            tau_limits_nm = torso.tau_limits_nm
        try:
            lims = tuple(interval(t, f"tau_limits_nm[{i}]") for i, t in enumerate(tau_limits_nm))
        except TypeError as exc:
            raise InvalidInputError("tau_limits_nm", f"expected ((lo, hi), (lo, hi)), got {tau_limits_nm!r}") from exc
        if len(lims) != 2:
            raise InvalidInputError("tau_limits_nm", f"expected two (lo, hi) pairs, got {tau_limits_nm!r}")
        margins = Margins() if margins is None else margins
        if not isinstance(margins, Margins):
            raise InvalidInputError("margins", f"expected Margins, got {type(margins).__name__}")
        self.torso, self.load, self.tau_limits_nm, self.margins = torso, load, lims, margins

        l2, l3 = torso.l2_m, torso.l3_m
        fvec = load.force_vector
        self._fx, self._fz = float(fvec[0]), float(fvec[1])
        self.rho_n = margins.force_radius_n(load)
        tm = margins.tau_margin_nm
        (t2lo, t2hi), (t3lo, t3hi) = lims
        # effective torque bounds: headroom, plus the worst case over the load disc for tau3 (|J_2| = l3)
        self._t2lo, self._t2hi = t2lo + tm, t2hi - tm
        self._t3lo, self._t3hi = t3lo + tm + l3 * self.rho_n, t3hi - tm - l3 * self.rho_n
        (a0, a1), (b0, b1), (s0, s1) = torso.q2_range_rad, torso.q3_range_rad, torso.q23_range_rad
        self._q3min = max(b0, margins.q3_min_rad)
        self._r2_lo = float(torso.radius_at_q3(b1)) ** 2
        self._r2_hi = float(torso.radius_at_q3(min(self._q3min, b1))) ** 2
        self._a = 0.5 * (l2 * l2 - l3 * l3)
        self._l2sq = l2 * l2
        self._e_planes = _half_planes(a0, a1)
        self._d_planes = _half_planes(s0, s1)
        self._dmargin = margins.clearance_margin_m

        # primitives (for clearance, plotting, the motion validator and the controller)
        self.kinematic_arcs: tuple[Arc, ...] = kinematic_arcs(torso)
        self.tau2_lines: tuple[Line, ...] = tau2_lines(load, (self._t2lo, self._t2hi))
        self.tau3_arcs: tuple[Arc, ...] = tau3_semicircles(torso, load, (self._t3lo, self._t3hi))
        self.q3_min_radius_m = float(torso.radius_at_q3(self._q3min)) if self._q3min > b0 else None
        self.names: tuple[str, ...] = (tuple(a.name for a in self.kinematic_arcs)
                                       + ((f"q3_min={math.degrees(self._q3min):.4g}deg",) if self.q3_min_radius_m else ())
                                       + ("tau2_min", "tau2_max", "tau3_min", "tau3_max"))
        self._arc_consts = [_arc_consts(a) for a in self.kinematic_arcs]
        # clearance test "distance to arc k < d" (``_too_close``): a point is within d of a clipped
        # arc iff it is in the band lo2 < |p - c|^2 < hi2 of its circle and in its angular span,
        # or within d of an endpoint (which also puts it in the band); lo2 = None when R <= d.
        d = self._dmargin
        self._clear_d2 = d * d
        self._clear_consts = tuple(
            (cx, cz, cx == 0.0 and cz == 0.0, (R - d) ** 2 if R > d else None, (R + d) ** 2,
             planes if planes is not None else (arc.theta_start_rad, arc.theta_end_rad),
             tuple((float(e[0]), float(e[1])) for e in ends))
            for cx, cz, R, ends, planes, arc in self._arc_consts)
        # signed-distance table (``_table_chunk``): the Table II region with q3 >= q3_min of the
        # torso (its boundary is exactly the clipped arcs), the reach annulus |l2 - l3| <= r <= l2 + l3
        # (where the elbow, and so tau3, is defined), the tau2 Lipschitz constant |F| + rho and the
        # tau3 semicircles of each limit, as constants of ``_arc_distance``
        self._r2_kin_hi = float(torso.radius_at_q3(b0)) ** 2
        self._reach_lo, self._reach_hi = abs(l2 - l3), l2 + l3
        self._tau2_lip = math.hypot(self._fx, self._fz) + self.rho_n
        self._tau3_consts = tuple(
            tuple(_arc_consts(c) for c in self.tau3_arcs if c.name.startswith(label)) for label in ("tau3_min", "tau3_max"))
        # cell lookup table of ``valid`` for big batches (``_build_lut``), built lazily
        self._lut: tuple | None = None
        self._lut_seen = 0

    # ----------------------------------------------------------------- repr
    def __repr__(self) -> str:
        return (f"Workspace({self.torso.name}, {self.load.describe()}, tau_limits_nm={self.tau_limits_nm}, "
                f"margins={self.margins})")

    @property
    def tau2_bounds_nm(self) -> tuple[float, float]:
        """tau2 bounds after torque headroom, before the |p| rho disc shift [N m]."""
        return self._t2lo, self._t2hi

    @property
    def tau3_bounds_nm(self) -> tuple[float, float]:
        """tau3 bounds after headroom and the l3 rho disc shift [N m]."""
        return self._t3lo, self._t3hi

    # ------------------------------------------------------------ core test
    def _valid_chunk(self, x: np.ndarray, z: np.ndarray) -> np.ndarray:
        r2 = x * x + z * z
        ok = (r2 >= self._r2_lo) & (r2 <= self._r2_hi)
        a = 0.5 * r2
        a += self._a
        h = self._l2sq * r2
        h -= a * a
        np.maximum(h, 0.0, out=h)
        np.sqrt(h, out=h)
        ex = a * x
        ex -= h * z
        ez = a * z
        ez += h * x
        for cx, cz in self._e_planes:
            ok &= (cx * ex + cz * ez) >= 0.0
        dx = r2 * x
        dx -= ex
        dz = r2 * z
        dz -= ez
        for cx, cz in self._d_planes:
            ok &= (cx * dx + cz * dz) >= 0.0
        fx, fz = self._fx, self._fz
        t2 = fz * x
        t2 -= fx * z
        if self.rho_n > 0.0:
            sh = np.sqrt(r2)
            sh *= self.rho_n
            ok &= (t2 - sh >= self._t2lo) & (t2 + sh <= self._t2hi)
        else:
            ok &= (t2 >= self._t2lo) & (t2 <= self._t2hi)
        t3 = fz * dx
        t3 -= fx * dz
        ok &= (t3 >= self._t3lo * r2) & (t3 <= self._t3hi * r2)
        if self._dmargin > 0.0:
            idx = np.flatnonzero(ok)
            if idx.size:
                ok[idx[self._too_close(x[idx], z[idx], r2[idx])]] = False
        return ok

    def _too_close(self, x: np.ndarray, z: np.ndarray, r2: np.ndarray) -> np.ndarray:
        """(n,) bool: exact distance to some Table II arc < clearance margin (same ops as ``valid_xz``)."""
        close = np.zeros(x.shape, dtype=bool)
        d2 = self._clear_d2
        for cx, cz, at_origin, lo2, hi2, span, ends in self._clear_consts:
            if at_origin:
                q = r2
            else:
                vx = x - cx
                vz = z - cz
                q = vx * vx
                q += vz * vz
            band = q < hi2
            if lo2 is not None:
                band &= q > lo2
            b = np.flatnonzero(band)
            if not b.size:
                continue
            xb, zb = x[b], z[b]
            vx = xb - cx
            vz = zb - cz
            if isinstance(span[0], tuple):
                hit = np.ones(b.size, dtype=bool)
                for px, pz in span:
                    hit &= (px * vx + pz * vz) >= 0.0
            else:
                hit = in_sector(vx, vz, span[0], span[1])
            for ex, ez in ends:
                wx = xb - ex
                wz = zb - ez
                w = wx * wx
                w += wz * wz
                hit |= w < d2
            close[b[hit]] = True
        return close

    def _kin_distance(self, x: np.ndarray, z: np.ndarray) -> np.ndarray:
        """Exact distance to the nearest Table II arc (clipped), (n,) [m]."""
        best = np.full(x.shape, np.inf)
        for consts in self._arc_consts:
            np.minimum(best, _arc_distance(x, z, consts), out=best)
        return best

    def _table_chunk(self, x: np.ndarray, z: np.ndarray) -> np.ndarray:
        """``constraint_table`` of points (x, z), each (n,), *transposed*: (K, n) [m], rows as ``names``.

        Each row's sign is the sign test of ``_valid_chunk`` for that constraint, and the column
        minimum (``clearance``) is 1-Lipschitz (see ``constraint_table``). Transposed so that
        each constraint fills a contiguous row and the minimum is K - 1 elementwise passes.
        """
        n = x.shape[0]
        out = np.empty((len(self.names), n))
        r2 = x * x + z * z
        r = np.sqrt(r2)
        a = 0.5 * r2 + self._a
        h = np.sqrt(np.maximum(self._l2sq * r2 - a * a, 0.0))
        ex, ez = a * x - h * z, a * z + h * x
        dx, dz = r2 * x - ex, r2 * z - ez
        # kinematic: the exact signed distance to the Table II region, minus the clearance margin
        nk = len(self._arc_consts)
        if nk:
            in_kin = (r2 >= self._r2_lo) & (r2 <= self._r2_kin_hi)
            for cx, cz in self._e_planes:
                in_kin &= (cx * ex + cz * ez) >= 0.0
            for cx, cz in self._d_planes:
                in_kin &= (cx * dx + cz * dz) >= 0.0
            for k, consts in enumerate(self._arc_consts):
                out[k] = _arc_distance(x, z, consts)
            rows = np.flatnonzero(~in_kin)
            if rows.size:                     # outside: the nearest arc's entry is minus the distance
                near = _argmin_rows(out[:nk, rows])
                out[near, rows] *= -1.0
            out[:nk] -= self._dmargin
        k = nk
        if self.q3_min_radius_m is not None:
            np.subtract(self.q3_min_radius_m, r, out=out[k])
            k += 1
        # tau2: slack / (|F| + rho), the slack's Lipschitz constant
        fx, fz = self._fx, self._fz
        t2 = fz * x - fx * z
        sh = self.rho_n * r
        for slack in (t2 - sh - self._t2lo, self._t2hi - t2 - sh):
            if self._tau2_lip > 0.0:
                np.divide(slack, self._tau2_lip, out=out[k])
            else:                             # no load and no disc: tau2 = 0 holds everywhere or nowhere
                out[k] = np.where(slack >= 0.0, np.inf, -np.inf)
            k += 1
        # tau3: defined in the reach annulus; its sign changes there only on the semicircles
        reach = (r >= self._reach_lo) & (r <= self._reach_hi)
        edge = np.maximum(np.minimum(r - self._reach_lo, self._reach_hi - r), 0.0)   # to the annulus' circles
        t3 = fz * dx - fx * dz
        for consts, holds in zip(self._tau3_consts, (t3 >= self._t3lo * r2, t3 <= self._t3hi * r2)):
            dist = np.full(n, np.inf)
            for c in consts:
                np.minimum(dist, _arc_distance(x, z, c), out=dist)
            holds |= ~reach
            np.copyto(out[k], np.where(holds, dist, -np.minimum(dist, edge)))
            k += 1
        return out

    def _run(self, arr: np.ndarray, fn) -> np.ndarray:
        """Apply ``fn(x, z) -> (n,) bool`` to an (N, 2) array in chunks, threaded for big N.

        ``x``, ``z`` are strided column views (no copy). For ``_valid_chunk`` on big batches the
        cell lookup table takes over (``_valid_lut``), with the same answers.
        """
        n = arr.shape[0]
        if fn == self._valid_chunk and n >= _LUT_MIN_BATCH and _LUT_OK:
            if self._lut is None:
                self._lut_seen += n
                if self._lut_seen >= _LUT_AFTER_POINTS:
                    self._ensure_lut()
            if self._lut is not None:
                return self._valid_lut(arr)
        x, z = arr[:, 0], arr[:, 1]
        return _map_chunks(n, lambda i, j: fn(x[i:j], z[i:j]), bool)

    # ------------------------------------------------- cell lookup table
    def _ensure_lut(self) -> None:
        with _LUT_LOCK:
            if self._lut is None:
                self._lut = self._build_lut()

    def _valid_lut(self, arr: np.ndarray) -> np.ndarray:
        """``valid`` through the cell table: pure cells answer directly, the others exactly."""
        arr = np.ascontiguousarray(arr)
        n = arr.shape[0]
        table, scale, offset = self._lut
        ok = np.empty(n, dtype=bool)
        pending: list[np.ndarray] = []

        def lookup(i: int, j: int) -> None:
            f = arr[i:j] * scale                       # (n, 2) cell coordinates, one byte each
            f += offset
            np.clip(f, 0.0, _LUT_CELLS - 1.0, out=f)
            state = table.take(f.astype(np.uint8).view(np.uint16).reshape(-1))  # iz * 256 + ix
            np.equal(state, _LUT_VALID, out=ok[i:j])
            rest = np.flatnonzero(state == _LUT_IMPURE)
            if rest.size:
                rest += i
                pending.append(rest)                   # list.append is atomic under the GIL

        _for_chunks(n, lookup)
        if pending:
            rest = np.concatenate(pending)
            sub = arr.take(rest, axis=0)
            x, z = sub[:, 0], sub[:, 1]
            ok[rest] = _map_chunks(rest.size, lambda i, j: self._valid_chunk(x[i:j], z[i:j]), bool)
        return ok

    def _build_lut(self):
        """The cell table: (256^2,) uint8 states (index iz * 256 + ix), cells of side h over [-R - 2h, R + 2h]^2.

        R is the outer radius of the reachable annulus, so the two outer rings of cells (where
        clipped outside points land) are purely invalid. A cell is pure (valid or invalid) only
        if each sign test of ``_valid_chunk`` keeps its sign on the disc of radius
        ``m = half-diagonal (1 + 1e-6) + 1e-9`` about the cell centre c, proved with a lower
        bound of the distance from c to the test's zero set:

        * r^2 tests: circles about 0 of radii sqrt(r2_lo), sqrt(r2_hi); also |c| > m.
        * inside that annulus e = elbow, d = p - e = l3 u(q2 + q3) are continuous; the
          half-plane test n . e >= 0 vanishes where e = +-l2 w (w a unit vector normal to n),
          i.e. on circles of radius l3 about +-l2 w; n . d >= 0 on circles of radius l2 about
          +-l3 w; tau3 = r^2 k . d with k = (F_z, -F_x) hits a limit on circles of radius l2
          about the (at most two) d with k . d = lim, |d| = l3.
        * tau2 -+ rho |p| - limit is (|F| + rho)-Lipschitz: distance >= |value| / (|F| + rho).
        * clearance: the distance to the Table II arcs is 1-Lipschitz: >= |dist - margin|.

        Pure valid: inside the annulus and every test holds. Pure invalid: outside the annulus
        by more than m, or inside it and some test fails by more than m. Otherwise: exact path.
        """
        ncell = _LUT_CELLS
        r_out = math.sqrt(self._r2_hi)
        h = 2.0 * r_out / (ncell - 4)
        x0 = -r_out - 2.0 * h
        c = x0 + (np.arange(ncell) + 0.5) * h
        px, pz = (a.ravel() for a in np.meshgrid(c, c, indexing="xy"))   # flat index iz * ncell + ix
        m = 0.5 * math.sqrt(2.0) * h * (1.0 + 1e-6) + 1e-9
        l2, l3 = self.torso.l2_m, self.torso.l3_m
        r2 = px * px + pz * pz
        r = np.sqrt(r2)

        def circle_gap(cx: float, cz: float, radius: float) -> np.ndarray:
            return np.abs(np.hypot(px - cx, pz - cz) - radius)

        in_lo, in_hi = r2 >= self._r2_lo, r2 <= self._r2_hi
        g_lo, g_hi = circle_gap(0.0, 0.0, math.sqrt(self._r2_lo)), circle_gap(0.0, 0.0, r_out)
        annulus = in_lo & in_hi & (g_lo > m) & (g_hi > m) & (r > m)
        outside = (~in_lo & (g_lo > m)) | (~in_hi & (g_hi > m))

        a = 0.5 * r2 + self._a
        hh = np.sqrt(np.maximum(self._l2sq * r2 - a * a, 0.0))
        ex, ez = a * px - hh * pz, a * pz + hh * px
        dx, dz = r2 * px - ex, r2 * pz - ez
        tests: list[tuple[np.ndarray, np.ndarray]] = []          # (holds at c, distance bound)
        for planes, vx, vz, arm, rad in ((self._e_planes, ex, ez, l2, l3), (self._d_planes, dx, dz, l3, l2)):
            for nx, nz in planes:
                nn = math.hypot(nx, nz)
                wx, wz = nz / nn, -nx / nn
                gap = np.minimum(circle_gap(arm * wx, arm * wz, rad), circle_gap(-arm * wx, -arm * wz, rad))
                tests.append(((nx * vx + nz * vz) >= 0.0, gap))
        fx, fz = self._fx, self._fz
        fnorm = math.hypot(fx, fz)
        t2 = fz * px - fx * pz
        sh = self.rho_n * r
        lip = fnorm + self.rho_n
        for val in (t2 - sh - self._t2lo, self._t2hi - t2 - sh):
            tests.append((val >= 0.0, np.abs(val) / lip if lip > 0.0 else np.full(val.shape, np.inf)))
        t3 = fz * dx - fx * dz
        for lim, holds in ((self._t3lo, t3 >= self._t3lo * r2), (self._t3hi, t3 <= self._t3hi * r2)):
            gap = np.full(px.shape, np.inf)
            if fnorm > 0.0 and abs(lim) / fnorm <= l3 * (1.0 + 1e-9):
                kx, kz = fz / fnorm, -fx / fnorm
                along = max(-l3, min(l3, lim / fnorm))
                across = math.sqrt(max(l3 * l3 - along * along, 0.0))
                for sgn in (1.0, -1.0):
                    gap = np.minimum(gap, circle_gap(along * kx - sgn * across * kz, along * kz + sgn * across * kx, l2))
            tests.append((holds, gap))
        if self._dmargin > 0.0:
            dk = self._kin_distance(px, pz)
            tests.append((dk >= self._dmargin, np.abs(dk - self._dmargin)))
        all_hold = annulus.copy()
        some_fails = np.zeros(px.shape, dtype=bool)
        for holds, gap in tests:
            far = gap > m
            all_hold &= holds & far
            some_fails |= ~holds & far
        table = np.full(px.shape, _LUT_IMPURE, dtype=np.uint8)
        table[outside | (annulus & some_fails)] = _LUT_INVALID
        table[all_hold] = _LUT_VALID
        return table, 1.0 / h, -x0 / h

    # --------------------------------------------------------- public API
    def valid(self, points) -> np.ndarray | bool:
        """Validity of TCP points: (2,) -> bool, (N, 2) -> (N,) bool."""
        arr, single = as_points(points)
        ok = self._run(arr, self._valid_chunk)
        return bool(ok[0]) if single else ok

    def valid_joints(self, q) -> np.ndarray | bool:
        """The same test on joint vectors (q2, q3) [rad]: Table I in joint space, then the TCP test."""
        arr, single = as_points(q, "q")
        ok = self.torso.within_joint_limits(arr, q3_min_rad=self._q3min) & self.valid(self.torso.fk(arr))
        return bool(ok[0]) if single else ok

    def valid_xz(self, x: float, z: float) -> bool:
        """Per-state test in plain Python floats (the OMPL callback); same arithmetic as ``valid``."""
        r2 = x * x + z * z
        if r2 < self._r2_lo or r2 > self._r2_hi:
            return False
        a = 0.5 * r2
        a += self._a
        h = self._l2sq * r2 - a * a
        h = math.sqrt(h) if h > 0.0 else 0.0
        ex = a * x - h * z
        ez = a * z + h * x
        for cx, cz in self._e_planes:
            if cx * ex + cz * ez < 0.0:
                return False
        dx = r2 * x - ex
        dz = r2 * z - ez
        for cx, cz in self._d_planes:
            if cx * dx + cz * dz < 0.0:
                return False
        fx, fz = self._fx, self._fz
        t2 = fz * x - fx * z
        if self.rho_n > 0.0:
            sh = math.sqrt(r2) * self.rho_n
            if t2 - sh < self._t2lo or t2 + sh > self._t2hi:
                return False
        elif t2 < self._t2lo or t2 > self._t2hi:
            return False
        t3 = fz * dx - fx * dz
        if t3 < self._t3lo * r2 or t3 > self._t3hi * r2:
            return False
        if self._dmargin > 0.0:
            d2 = self._clear_d2
            for cx, cz, at_origin, lo2, hi2, span, ends in self._clear_consts:
                if at_origin:
                    q = r2
                else:
                    vx = x - cx
                    vz = z - cz
                    q = vx * vx + vz * vz
                if not q < hi2 or (lo2 is not None and not q > lo2):
                    continue
                vx = x - cx
                vz = z - cz
                if isinstance(span[0], tuple):
                    hit = all(px * vx + pz * vz >= 0.0 for px, pz in span)
                else:
                    hit = bool(in_sector(vx, vz, span[0], span[1]))
                if hit:
                    return False
                for ex, ez in ends:
                    wx = x - ex
                    wz = z - ez
                    if wx * wx + wz * wz < d2:
                        return False
        return True

    def torques(self, points) -> np.ndarray:
        """Static motor torques tau = -J^T F (eq. 5) at TCP points: (2,) -> (2,), (N, 2) -> (N, 2) [N m].

        NaN where the point is not reachable.
        """
        arr, single = as_points(points)
        q, reach = self.torso.ik(arr)
        j = self.torso.jacobian(np.nan_to_num(q))
        tau = -np.einsum("nij,i->nj", j, self.load.force_vector)
        tau[~reach] = np.nan
        return tau[0] if single else tau

    def constraint_table(self, points) -> np.ndarray:
        """Signed distance to each constraint's boundary, (N, K) [m], columns named by ``names``.

        Positive where the constraint holds (the sign is the constraint's own test in ``valid``,
        so a row is all >= 0 exactly where ``valid``, up to rounding on the boundaries).

        * Kinematic columns (Table II arcs): the exact distance to the arc minus the clearance
          margin. Inside the Table II region (Table I in joint space) every column is
          positive-signed; outside it, the column of the nearest arc is minus (its distance + the
          margin), which is minus (the exact distance to the region + the margin), and the
          other arcs' columns keep their distance minus the margin.
        * q3_min: R(q3_min) - |p|, exact.
        * tau2: the torque slack divided by |F| + rho, its Lipschitz constant: the exact
          distance to the line without a load disc, a lower bound of the distance otherwise.
        * tau3 (defined where the elbow exists, |l2 - l3| <= |p| <= l2 + l3, the reach
          annulus): where the limit holds or outside the annulus, the exact distance to its
          semicircles (+inf if the limit can never bind, eq. 10); where it is violated, minus the
          distance to the nearer of its semicircles and the annulus' circles (the boundary of the
          violated set), which is finite even where the limit can never hold.

        A violated column's magnitude is a lower bound of the distance to the valid set, and the
        row minimum is 1-Lipschitz: why the Table II and tau3 columns take these values outside
        (the sign of a single column may flip where its magnitude is not 0 -- between nearest
        arcs, or on the reach circles, where the Table II region is already violated -- but the
        minimum never jumps). -inf only for a tau2 limit without load and load disc
        (|F| + rho = 0: tau2 = 0 everywhere) that excludes 0: the valid set is then empty.
        Computed in chunks (memory O(chunk) beyond the (N, K) result), threaded for big N.
        """
        arr, _ = as_points(points)
        x, z = arr[:, 0], arr[:, 1]
        table = _map_chunks(arr.shape[0], lambda i, j: self._table_chunk(x[i:j], z[i:j]).T, float, (len(self.names),))
        return np.ascontiguousarray(table)

    def clearance(self, points) -> np.ndarray | float:
        """Signed clearance [m]: (2,) -> float, (N, 2) -> (N,). Positive inside the valid set.

        The row minimum of ``constraint_table``. Inside: the distance to the nearest boundary of
        the valid set (exact for every boundary but the tau2 one with a load disc, where it is a
        lower bound). Outside: minus the largest per-constraint violation distance (a lower
        bound of the distance to the valid set; exact for the Table II region, the q3_min disc
        and, without load disc, the tau2 half-planes). Finite for every finite point (but for a
        tau2 limit that excludes the torque 0 of a zero load, -inf: the valid set is empty),
        1-Lipschitz, and its sign is ``valid`` off the boundary. Chunked and threaded like
        ``valid``: memory O(chunk) beyond the (N,) result.
        """
        arr, single = as_points(points)
        x, z = arr[:, 0], arr[:, 1]
        c = _map_chunks(arr.shape[0], lambda i, j: _min_rows(self._table_chunk(x[i:j], z[i:j])), float)
        return float(c[0]) if single else c

    def binding(self, points):
        """Name of the binding constraint: the most violated one outside, the nearest one inside.

        (2,) -> str, (N, 2) -> (N,) array of str (the argmin of the ``constraint_table`` row;
        outside the Table II region a kinematic constraint is named by the nearest arc).
        Chunked and threaded like ``clearance``.
        """
        arr, single = as_points(points)
        x, z = arr[:, 0], arr[:, 1]
        idx = _map_chunks(arr.shape[0], lambda i, j: _argmin_rows(self._table_chunk(x[i:j], z[i:j])), np.int8)
        names = np.asarray(self.names, dtype=object)[idx]
        return str(names[0]) if single else names

    def explain(self, point) -> Verdict:
        """Binding constraint of one point with its amount in natural units (deg, N m, m)."""
        arr, single = as_points(point)
        if not single:
            raise InvalidInputError("point", f"expected one (x, z) point, got shape {arr.shape}")
        p = arr[0]
        ok = self.valid(p)
        table = self.constraint_table(arr)[0]
        k = int(np.argmin(table))
        name = self.names[k]
        q, reach = self.torso.ik(p)
        if not reach:
            msg = f"TCP ({p[0]:.3f}, {p[1]:.3f}) m is out of reach (|p| = {np.hypot(*p):.3f} m)"
            return Verdict(False, name, float(table[k]), msg)
        tau = self.torques(p)
        r = float(np.hypot(*p))
        load_txt = self.load.describe()
        if name.startswith("tau2"):
            shift = self.rho_n * r
            if name == "tau2_min":
                lim = self._t2lo + shift
                msg = f"tau2 = {tau[0]:.1f} N m {'below' if tau[0] < lim else 'above'} {lim:.1f} N m"
            else:
                lim = self._t2hi - shift
                msg = f"tau2 = {tau[0]:.1f} N m {'above' if tau[0] > lim else 'below'} {lim:.1f} N m"
            msg += f" (limit {self.tau_limits_nm[0][name == 'tau2_max']:g} N m) at {load_txt}"
            if self._t2lo + shift > self._t2hi - shift:
                msg = (f"the margins leave no tau2 band here: limits {self.tau_limits_nm[0]} N m minus "
                       f"{self.margins.tau_margin_nm:g} N m headroom and |p| rho = {shift:.1f} N m (load disc "
                       f"rho = {self.rho_n:.1f} N) on each side, at {load_txt}")
        elif name.startswith("tau3"):
            lim = self._t3lo if name == "tau3_min" else self._t3hi
            lim0 = self.tau_limits_nm[1][name == "tau3_max"]
            rel = "below" if tau[1] < lim else "above"
            msg = f"tau3 = {tau[1]:.1f} N m {rel} {lim:.1f} N m (limit {lim0:g} N m) at {load_txt}"
            if self._t3lo > self._t3hi:
                msg = (f"the margins leave no tau3 band: limits {self.tau_limits_nm[1]} N m minus "
                       f"{self.margins.tau_margin_nm:g} N m headroom and l3 rho = {self.torso.l3_m * self.rho_n:.1f} N m "
                       f"(load disc rho = {self.rho_n:.1f} N) on each side, at {load_txt}")
        elif name.startswith("q3_min"):
            msg = f"q3 = {np.degrees(q[1]):.2f} deg, singularity margin needs >= {np.degrees(self._q3min):.4g} deg"
        else:
            msg = (f"{table[k] + self._dmargin:+.4f} m from {name} (q2 = {np.degrees(q[0]):.2f} deg, "
                   f"q3 = {np.degrees(q[1]):.2f} deg, q2+q3 = {np.degrees(q[0] + q[1]):.2f} deg)")
            if self._dmargin:
                msg += f", clearance margin {self._dmargin:g} m"
        return Verdict(bool(ok), name, float(table[k]), msg)
