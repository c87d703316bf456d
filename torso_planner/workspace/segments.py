"""Exact validity of straight TCP segments (edge checking without a resolution).

Why it is exact. Every constraint of ``Workspace.valid`` (``torso_planner.workspace.constraints``) is a sign test of a
function of the TCP point p that is continuous on the reachable annulus and whose zero set lies
on a known curve (each constraint's ``zero_circles``; the tau2 curves from ``Tau2Limit``):

* q3 range (r^2 test): circles about the origin of radius R(q3_max), R(q3_min') (q3_min' with the
  singularity margin), plus l2 + l3 and |l2 - l3| where the elbow formula degenerates;
* q2 bound a (elbow half-plane test, ``e . n >= 0`` vanishes for q2 = a and q2 = a + pi):
  circles about +-l2 u(a) of radius l3;
* q2 + q3 bound s (second-link half-plane test): circles about +-l3 u(s) of radius l2;
* tau3 bound tau (shifted by the margins): q2 + q3 = alpha +- arccos(-tau / (F l3)) when
  |.| <= 1, i.e. circles about l3 u(s) of radius l2;
* tau2 bound c: the line F n . p = c, or with a load disc rho > 0 the curves
  t2(p) +- rho |p| = c, whose squared form is a quadratic in the segment parameter (convex: see
  below);
* clearance margin d > 0 (invalid where the distance to a Table II arc is < d; the workspace
  tests "in the band |rho - R| < d and in the arc's span, or within d of an arc end", the same
  set, whose truth does not change across the span rays inside the band because the end discs
  cover them): circles of radius R +- d about each arc centre and of radius d about each end.

Curves of convex constraints need no roots: the tau2 set is a slab (or, with a load disc, the
intersection of two second-order cones) and r <= R(q3_min') is a disc, so they hold on the whole
segment when they hold at both ends, which are tested. Origin circles outside
[R(q3_max), R(q3_min')) cross only where the r^2 test fails on both sides. ``SegmentChecker``
leaves these out by default (``prune=False`` keeps the full superset; both are tested).

So along a segment ``a + t (b - a)``, t in [0, 1], the truth value of "valid" is constant on each
open interval between consecutive crossings of these curves (the set of curves is a superset;
extra roots only add test points). The segment is valid iff both ends and one point inside each
open interval (its midpoint) are valid: a crossing point between two valid intervals is valid
because the valid set is closed (all tests are non-strict inequalities of continuous functions).
The exact point checker ``Workspace.valid`` (batch) or ``Workspace.valid_xz`` (single segment,
plain floats: OMPL's callback, where numpy's per-call overhead dominates) decides the test points.
To survive near-tangencies where a rounded discriminant turns negative, such a quadratic yields
the pair of roots bounding the rounding uncertainty about its vertex (the closest approach to a
circle's centre), so the tangency point itself is tested. q1 interpolates linearly and its range
is an interval, so checking both ends suffices.

Every rejection comes with a *witness*: a parameter t whose point ``Workspace.valid`` rejects, so a
rejected segment is provably invalid and an accepted one is valid up to floating-point rounding of
the roots (tests compare against a 10^4-point dense check).
"""
from __future__ import annotations

import math

import numpy as np

from torso_planner.errors import InvalidInputError
from torso_planner.validate import expect_type
from torso_planner.workspace.workspace import Workspace


_TANGENT_RTOL = 1e-13
"""Relative tolerance of a rounded discriminant: a discriminant in (-tol, 0) counts as a tangency.

``tol = _TANGENT_RTOL * (qb^2 + 4 |qa|' |qc|')`` with |qa|', |qc|' the sums of the magnitudes of the
terms that were cancelled to form qa and qc (e.g. |v|^2 + R^2 for a circle), which bounds their
rounding error (about 30x the worst case of a few eps).
"""


def _quadratic_roots(qa, qb, qc, sa, sc) -> tuple[np.ndarray, np.ndarray]:
    """Real roots (r1, r2) of qa t^2 + qb t + qc = 0, elementwise; an uncertainty pair at near-tangency.

    ``sa``, ``sc``: magnitude scales of qa, qc (see ``_TANGENT_RTOL``). Inputs broadcast to a
    common shape S; returns two arrays of shape S, NaN where a root does not exist. Where the
    discriminant is negative by no more than its rounding tolerance ``tol`` (a double root may
    have been rounded away), the pair ``tv -+ sqrt(tol) / (2 |qa|)`` around the vertex
    ``tv = -qb / (2 qa)`` is returned instead: the interval that may hold the true roots, whose
    midpoint (the tangency point) then becomes a test point. Linear equations (qa ~ 0) give their
    single root. Same arithmetic, operation by operation, as ``_scalar_roots``. Call inside
    ``np.errstate(all="ignore")``.
    """
    qbb = qb * qb
    disc = qbb - 4.0 * qa * qc
    q = -0.5 * (qb + np.copysign(np.sqrt(np.abs(disc)), qb))
    r1 = q / qa
    r2 = qc / q
    neg = disc < 0.0
    if neg.any():
        shape = disc.shape
        tol = _TANGENT_RTOL * (qbb + 4.0 * sa * sc)
        near = neg & (disc > -np.broadcast_to(tol, shape))
        r1[neg] = np.nan
        r2[neg] = np.nan
        if near.any():
            qa_n = np.broadcast_to(qa, shape)[near]
            tv = -np.broadcast_to(qb, shape)[near] / (2.0 * qa_n)
            w = np.sqrt(np.broadcast_to(tol, shape)[near]) / (2.0 * np.abs(qa_n))
            r1[near] = tv - w
            r2[near] = tv + w
    lin = np.abs(qa) <= 1e-14 * (np.abs(qb) + np.abs(qc))
    if lin.any():
        lin = np.broadcast_to(lin, r1.shape)
        r1[lin] = (-np.broadcast_to(qc, r1.shape) / np.broadcast_to(qb, r1.shape))[lin]
        r2[lin] = np.nan
    return r1, r2


def _scalar_roots(qa: float, qb: float, qc: float, sa: float, sc: float, out: list) -> None:
    """Append the roots of qa t^2 + qb t + qc in (0, 1) to ``out`` (same rules as ``_quadratic_roots``)."""
    if abs(qa) <= 1e-14 * (abs(qb) + abs(qc)):
        if qb != 0.0:
            t = -qc / qb
            if 0.0 < t < 1.0:
                out.append(t)
        return
    disc = qb * qb - 4.0 * qa * qc
    if disc >= 0.0:
        q = -0.5 * (qb + math.copysign(math.sqrt(disc), qb))
        t = q / qa
        if 0.0 < t < 1.0:
            out.append(t)
        if q != 0.0:
            t = qc / q
            if 0.0 < t < 1.0:
                out.append(t)
    else:
        tol = _TANGENT_RTOL * (qb * qb + 4.0 * sa * sc)
        if disc > -tol:
            tv = -qb / (2.0 * qa)
            w = math.sqrt(tol) / (2.0 * abs(qa))
            for t in (tv - w, tv + w):
                if 0.0 < t < 1.0:
                    out.append(t)


_SCALAR_MAX_EDGES = 8
"""``valid_path`` checks paths with at most this many edges edge by edge in pure Python (same decisions)."""


class SegmentChecker:
    """Exact validity of straight TCP segments for one ``Workspace`` (numpy, batch-first).

    Args:
        ws: the workspace (load case, torque limits, margins).
        prune: leave out the curves of convex constraints (the tau2 set, the outer disc
            r <= R(q3_min)) and origin circles that lie where the r^2 test fails on both sides:
            the end tests decide those. ``prune=False`` uses the full superset (for verification).

    Attributes:
        circles: (C, 3) array of (cx, cz, R) [m] of all circles whose crossings are roots.
    """

    def __init__(self, ws: Workspace, prune: bool = True):
        expect_type(ws, Workspace, "ws")
        self.ws = ws
        # every constraint's zero circles, and the reach circles where the elbow degenerates
        kin = ws.kinematic
        circ: list[tuple[float, float, float]] = list(kin.q3.zero_circles())
        if ws.q3_min is not None:
            circ += ws.q3_min.zero_circles()
        circ += ws.elbow.reach_circles()
        circ += kin.q2.zero_circles() + kin.q23.zero_circles() + ws.tau3.zero_circles()
        if kin.clearance is not None:
            circ += kin.clearance.zero_circles()
        if prune:
            # origin circles outside [r_lo, r_hi) cross only where the r^2 test fails on both sides,
            # and r <= r_hi is a convex (disc) constraint that the end tests already decide
            r_lo, r_hi = ws.radius_band_m
            circ = [c for c in circ if not (c[0] == 0.0 and c[1] == 0.0 and not r_lo <= c[2] < r_hi)]
        uniq: dict[tuple[float, float, float], tuple[float, float, float]] = {}
        for c in circ:                                           # e.g. -l2 u(90deg) == l2 u(-90deg)
            uniq.setdefault(tuple(round(v, 12) + 0.0 for v in c), c)
        self.circles = np.array([uniq[k] for k in sorted(uniq)], dtype=float)
        self._ccx = self.circles[:, 0]
        self._ccz = self.circles[:, 1]
        self._cr2 = self.circles[:, 2] ** 2
        self._circ_py = [(float(cx), float(cz), float(r) * float(r)) for cx, cz, r in self.circles]
        # tau2: t2(p) = g . p with g = (F_z, -F_x); bounds c; load-disc radius rho
        tau2 = ws.tau2
        fx, fz = tau2.fx, tau2.fz
        self._g = (fz, -fx)
        self._t2c = np.array((tau2.lo_nm, tau2.hi_nm), dtype=float)
        self._rho = float(tau2.rho_n)
        # the tau2 set {t2 - rho |p| >= lo, t2 + rho |p| <= hi} is convex (a slab, or two
        # second-order cones with a load disc): valid at both ends -> valid in between
        self._has_tau2 = (fx != 0.0 or fz != 0.0) and not prune
        self._t2c_py = tuple(float(c) for c in self._t2c)
        self._valid_xz = ws.valid_xz

    # ------------------------------------------------------------------ roots
    def roots(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """Candidate crossing parameters of segments a -> b: (m, 2), (m, 2) -> (m, K), NaN-padded.

        Only values strictly inside (0, 1) are kept; the rest are NaN. Not sorted.
        """
        ax, az = a[:, 0:1], a[:, 1:2]
        dx, dz = b[:, 0:1] - ax, b[:, 1:2] - az
        with np.errstate(all="ignore"):
            dd = dx * dx + dz * dz                               # (m, 1)
            vx, vz = ax - self._ccx, az - self._ccz              # (m, C)
            qb = 2.0 * (dx * vx + dz * vz)
            vv = vx * vx + vz * vz
            parts = list(_quadratic_roots(dd, qb, vv - self._cr2, dd, vv + self._cr2))
            if self._has_tau2:
                gx, gz = self._g
                u0 = (gx * ax + gz * az) - self._t2c             # (m, 2)
                u1 = gx * dx + gz * dz                           # (m, 1)
                if self._rho > 0.0:
                    r2 = self._rho * self._rho
                    aa = ax * ax + az * az
                    uu = u1 * u1
                    u00 = u0 * u0
                    qa = uu - r2 * dd
                    qb2 = 2.0 * (u0 * u1 - r2 * (ax * dx + az * dz))
                    parts += _quadratic_roots(qa, qb2, u00 - r2 * aa, uu + r2 * dd, u00 + r2 * aa)
                else:
                    parts.append(-u0 / u1)
            t = np.concatenate(parts, axis=1)
            t[~((t > 0.0) & (t < 1.0))] = np.nan
        t[dd[:, 0] == 0.0] = np.nan                               # a point: only its end is tested
        return t

    def test_parameters(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """Test parameters per segment, (m, K + 4), NaN-padded, not sorted: 0, 1/2, 1 and the
        midpoints between consecutive distinct crossings (the same set as ``valid_xz_segment``)."""
        r = self.roots(a, b)
        m, k = r.shape
        t = np.empty((m, k + 2))
        t[:, 0] = 0.0
        t[:, 1] = 1.0
        t[:, 2:] = r
        t.sort(axis=1)                                           # NaN last; 0 first, then roots, then 1
        lo, hi = t[:, :-1], t[:, 1:]
        out = np.empty((m, k + 4))
        out[:, 0] = 0.0
        out[:, 1] = 0.5
        out[:, 2] = 1.0
        with np.errstate(invalid="ignore"):
            mids = 0.5 * (lo + hi)
            mids[~(hi > lo)] = np.nan                            # absent or duplicate roots (as the scalar path)
        out[:, 3:] = mids
        return out

    def _evaluate(self, a, b):
        a = np.asarray(a, dtype=float)
        b = np.asarray(b, dtype=float)
        single = a.ndim == 1
        a2 = np.atleast_2d(a)
        b2 = np.atleast_2d(b)
        if a2.ndim != 2 or a2.shape[1] != 2 or a2.shape != b2.shape:
            raise InvalidInputError("segment", f"expected two (2,) or (m, 2) arrays of equal shape, "
                                               f"got {a.shape} and {b.shape}")
        if not (np.isfinite(a2).all() and np.isfinite(b2).all()):
            raise InvalidInputError("segment", "contains NaN or inf")
        t = self.test_parameters(a2, b2)
        rows, cols = np.nonzero(np.isfinite(t))
        tt = t[rows, cols]
        pts = a2[rows] + tt[:, None] * (b2[rows] - a2[rows])
        ok_pts = np.asarray(self.ws.valid(pts), dtype=bool)
        return single, a2.shape[0], rows, tt, ok_pts

    def valid(self, a, b) -> np.ndarray | bool:
        """Exact validity of segments a -> b (TCP (x, z) [m]): (2,), (2,) -> bool; (m, 2), (m, 2) -> (m,).

        A single segment goes through the pure-Python path ``valid_xz_segment``, a stack through
        the numpy path ``valid_batch``; both decide the same way (tested).
        """
        a_arr = np.asarray(a, dtype=float)
        if a_arr.ndim == 1:
            b_arr = np.asarray(b, dtype=float)
            if a_arr.shape != (2,) or b_arr.shape != (2,):
                raise InvalidInputError("segment", f"expected two (2,) points, got {a_arr.shape} and {b_arr.shape}")
            if not (np.isfinite(a_arr).all() and np.isfinite(b_arr).all()):
                raise InvalidInputError("segment", f"contains NaN or inf: {a_arr.tolist()} -> {b_arr.tolist()}")
            return self.valid_xz_segment(float(a_arr[0]), float(a_arr[1]), float(b_arr[0]), float(b_arr[1]))
        return self.valid_batch(a, b)

    def valid_batch(self, a, b) -> np.ndarray | bool:
        """numpy path of ``valid`` (roots of all segments at once, one ``Workspace.valid`` call)."""
        single, m, rows, _, ok_pts = self._evaluate(a, b)
        ok = np.ones(m, dtype=bool)
        ok[rows[~ok_pts]] = False
        return bool(ok[0]) if single else ok

    def valid_xz_segment(self, ax: float, az: float, bx: float, bz: float) -> bool:
        """Pure-Python exact test of one segment (plain floats [m]); ends first, then the midpoints."""
        vxz = self._valid_xz
        if not (vxz(ax, az) and vxz(bx, bz)):
            return False
        dx, dz = bx - ax, bz - az
        dd = dx * dx + dz * dz
        if dd == 0.0:
            return True
        if not vxz(ax + 0.5 * dx, az + 0.5 * dz):             # cheap early exit: an invalid witness
            return False
        ts: list[float] = []
        append = ts.append
        sqrt, copysign, rtol = math.sqrt, math.copysign, _TANGENT_RTOL
        for cx, cz, r2 in self._circ_py:              # inlined _scalar_roots(dd, qb, qc, dd, vv + r2)
            vx = ax - cx
            vz = az - cz
            vv = vx * vx + vz * vz
            qb = 2.0 * (dx * vx + dz * vz)
            qc = vv - r2
            if dd <= 1e-14 * (abs(qb) + abs(qc)):
                _scalar_roots(dd, qb, qc, dd, vv + r2, ts)
                continue
            disc = qb * qb - 4.0 * dd * qc
            if disc >= 0.0:
                q = -0.5 * (qb + copysign(sqrt(disc), qb))
                t = q / dd
                if 0.0 < t < 1.0:
                    append(t)
                if q != 0.0:
                    t = qc / q
                    if 0.0 < t < 1.0:
                        append(t)
            elif disc > -rtol * (qb * qb + 4.0 * dd * (vv + r2)):
                _scalar_roots(dd, qb, qc, dd, vv + r2, ts)
        if self._has_tau2:
            gx, gz = self._g
            u1 = gx * dx + gz * dz
            ga = gx * ax + gz * az
            rho = self._rho
            if rho > 0.0:
                rr = rho * rho
                qa = u1 * u1 - rr * dd
                sa = u1 * u1 + rr * dd
                ad = ax * dx + az * dz
                aa = ax * ax + az * az
                for c in self._t2c_py:
                    u0 = ga - c
                    _scalar_roots(qa, 2.0 * (u0 * u1 - rr * ad), u0 * u0 - rr * aa, sa, u0 * u0 + rr * aa, ts)
            elif u1 != 0.0:
                for c in self._t2c_py:
                    t = (c - ga) / u1
                    if 0.0 < t < 1.0:
                        ts.append(t)
        ts.sort()
        prev = 0.0
        for t in ts:
            if t > prev:
                m = 0.5 * (prev + t)
                if not vxz(ax + m * dx, az + m * dz):
                    return False
                prev = t
        m = 0.5 * (prev + 1.0)
        return bool(vxz(ax + m * dx, az + m * dz))

    def witness(self, a, b) -> np.ndarray | float:
        """Smallest test parameter t in [0, 1] whose point is invalid, NaN for valid segments.

        (2,), (2,) -> float; (m, 2), (m, 2) -> (m,). ``Workspace.valid(a + t (b - a))`` is False there.
        """
        single, m, rows, tt, ok_pts = self._evaluate(a, b)
        w = np.full(m, np.inf)
        np.minimum.at(w, rows[~ok_pts], tt[~ok_pts])
        w[np.isinf(w)] = np.nan
        return float(w[0]) if single else w

    def valid_path(self, path) -> np.ndarray:
        """Per-edge validity of a polyline of TCP points: (K, 2) -> (K - 1,) bool ((1, 2) -> (0,))."""
        p = np.asarray(path, dtype=float)
        if p.ndim != 2 or p.shape[1] != 2 or p.shape[0] < 1:
            raise InvalidInputError("path", f"expected shape (K, 2) with K >= 1, got {p.shape}")
        if p.shape[0] == 1:
            return np.zeros(0, dtype=bool)
        if not np.isfinite(p).all():
            raise InvalidInputError("path", "contains NaN or inf")
        if p.shape[0] <= _SCALAR_MAX_EDGES + 1:                # numpy's fixed cost dominates short paths
            pl = p.tolist()
            return np.array([self.valid_xz_segment(*pl[i], *pl[i + 1]) for i in range(len(pl) - 1)], dtype=bool)
        return np.asarray(self.valid_batch(p[:-1], p[1:]), dtype=bool)
