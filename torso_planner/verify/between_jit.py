"""Compiled (numba) between-samples bound: the closed-form torques and the bounds of ``torso_planner.verify.between``.

``bounds`` does, point by point and piece by piece, the operations of the numpy reference in the
same order (so the values are the same bit for bit: IEEE arithmetic, no fast-math; tested against
the reference in tests/test_verify_speed.py):

* ``LumpedTorques.derivatives_per_kg`` (tau, dtau/dt, d2tau/dt2 per kg of tau2, tau3) at every
  evaluation point;
* ``between._limit_shift`` (the shrink h + f |J_i| of the limits, ``Torso.fk`` for |J_2| = |p|: the
  TCP (x, z) is the w = z + i x of the torques, the same sines and cosines and sums);
* ``between._evaluation_points`` and ``_gap_mask`` (``evaluation_points``: the samples and both
  sides of every breakpoint gap, the knot crossings found as there);
* ``between._rate_bounds`` (the rate bound per piece, L3 from the smooth pieces) and
  ``between._worst_excess`` (how far each motor's torque may get past its shrunk limits).

Loaded on first use by ``torso_planner.verify.kernels`` (importing this module imports numba); its
cache is keyed by this file and ``sampling_jit`` (whose NaN rules it calls).
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from torso_planner.numba_cache import keyed_njit
from torso_planner.retime import sampling_jit
from torso_planner.retime.sampling_jit import law_at, law_positions, np_clip, np_maximum, position_at

_jit = keyed_njit(__name__, [Path(__file__), Path(sampling_jit.__file__)])


@_jit
def _bisect_left(a, x):
    """The first index i with x <= a[i] of the sorted ``a`` (``np.searchsorted(side="left")``)."""
    lo, hi = 0, a.shape[0]
    while lo < hi:
        mid = (lo + hi) >> 1
        if a[mid] < x:
            lo = mid + 1
        else:
            hi = mid
    return lo


@_jit
def _sorted(a):
    """``a`` if it is sorted (nondecreasing), else a sorted copy."""
    for i in range(a.shape[0] - 1):
        if not a[i] <= a[i + 1]:
            return np.sort(a)
    return a


@_jit
def _merge(a, b):
    """The sorted ``a`` and ``b`` merged into one sorted array (duplicates kept)."""
    out = np.empty(a.shape[0] + b.shape[0])
    i = j = 0
    for k in range(out.shape[0]):
        if j >= b.shape[0] or (i < a.shape[0] and a[i] <= b[j]):
            out[k] = a[i]
            i += 1
        else:
            out[k] = b[j]
            j += 1
    return out


@_jit
def _unique_sorted(b):
    """Each value of the sorted ``b`` once: ``np.unique`` of a float array without NaN or negative zeros."""
    out = np.empty(b.shape[0])
    m = 0
    for i in range(b.shape[0]):
        if m == 0 or b[i] != out[m - 1]:
            out[m] = b[i]
            m += 1
    return out[:m]


@_jit
def _knot_gaps(kind, t_grid, grid_s, sd, sdd, p_knots, w, x, s_all, samples, knot_gap):
    """(times, half-widths) of the gaps around the crossings of the interior knots x[1:-1] of the path
    (``between._knot_gaps``, per knot: the same operations) from s(t) ``s_all`` (nondecreasing) at
    the (n,) ``samples`` [s]."""
    n = samples.shape[0]
    knots = np.empty(max(x.shape[0] - 2, 0))
    m = 0
    for a in range(1, x.shape[0] - 1):
        if x[a] > s_all[0] and x[a] < s_all[n - 1]:
            knots[m] = x[a]
            m += 1
    tk = np.empty(m)
    half = np.empty(m)
    for a in range(m):
        kn = knots[a]
        i_hi = min(max(_bisect_left(s_all, kn), 1), n - 1)
        t_lo, t_hi = samples[i_hi - 1], samples[i_hi]
        ds = np_maximum(s_all[i_hi] - s_all[i_hi - 1], 1e-300)
        t0 = t_lo + (kn - s_all[i_hi - 1]) / ds * (t_hi - t_lo)
        sk, vk, _, _, _, _ = law_at(kind, t_grid, grid_s, sd, sdd, p_knots, w, t0, 0, 0)
        step = (sk - kn) / np_maximum(vk, 1e-300) if vk > 0.0 else 0.0
        t1 = np_clip(t0 - step, t_lo, t_hi)
        h = knot_gap
        bracketed = False
        for _ in range(3):
            s_a = position_at(kind, t_grid, grid_s, sd, sdd, p_knots, w, t1 - h, 0, 0)[0]
            s_b = position_at(kind, t_grid, grid_s, sd, sdd, p_knots, w, t1 + h, 0, 0)[0]
            if s_a <= kn and kn <= s_b:
                bracketed = True
                break
            h = h * 10.0
        if not bracketed:       # the whole sample interval, which brackets it, is the gap
            t1, h = 0.5 * (t_lo + t_hi), 0.5 * (t_hi - t_lo)
        tk[a] = t1
        half[a] = h
    return tk, half


@_jit
def evaluation_points(kind, t_grid, grid_s, sd, sdd, p_knots, w, x, samples, duration, eps, knot_gap):
    """(ok, points (P,) [s], gap (P - 1,) bool) of ``between._evaluation_points`` and ``_gap_mask`` for the
    law (``sampling_jit``'s arguments) on a path with knots ``x``, from the (n,) ``samples`` [s].

    ok False (and empty arrays) when s(t) at the samples is not nondecreasing: the caller then takes
    the numpy path (whose ``np.searchsorted`` on such values is not reproduced here)."""
    n = samples.shape[0]
    s_all = np.empty(n)
    law_positions(kind, t_grid, grid_s, sd, sdd, p_knots, w, samples, s_all)
    for i in range(n - 1):
        if not s_all[i] <= s_all[i + 1]:
            return False, np.empty(0), np.empty(0, dtype=np.bool_)
    tk, half_k = _knot_gaps(kind, t_grid, grid_s, sd, sdd, p_knots, w, x, s_all, samples, knot_gap)
    if kind == 0:
        law = t_grid[1:t_grid.shape[0] - 1].copy()
    else:
        b = _unique_sorted(_merge(_sorted(t_grid), _sorted(t_grid + w)))
        law = b[(b > 0.0) & (b < duration)]
    keep_law = (law - eps > 0.0) & (law + eps < duration)
    keep_k = (tk - half_k > 0.0) & (tk + half_k < duration)
    law, tk, half_k = law[keep_law], tk[keep_k], half_k[keep_k]
    lo = np.concatenate((law - eps, tk - half_k))        # the gap ends, as centers -/+ halves
    hi = np.concatenate((law + eps, tk + half_k))
    pts = _merge(_merge(_sorted(samples), _sorted(law - eps)), _sorted(law + eps))
    pts = _unique_sorted(_merge(pts, _merge(_sorted(tk - half_k), _sorted(tk + half_k))))
    mark = np.zeros(pts.shape[0], dtype=np.int64)
    for c in range(lo.shape[0]):
        mark[_bisect_left(pts, lo[c])] += 1
        mark[_bisect_left(pts, hi[c])] -= 1
    gap = np.empty(pts.shape[0] - 1, dtype=np.bool_)
    run = 0
    for i in range(pts.shape[0] - 1):
        run += mark[i]
        gap[i] = run > 0
    return True, pts, gap


@_jit
def _link(L, a0, a1, a2, a3, a4):
    """L e^{i th} and its first four time derivatives (real, imag) from th and its derivatives a1..a4
    (``LumpedTorques.derivatives_per_kg``'s ``e``): returns the ten parts in order."""
    b0 = L * math.cos(a0)
    b1 = L * math.sin(a0)
    v2 = a1 * a1
    f10, f11 = 0.0, a1
    f20, f21 = -v2, a2
    f30, f31 = -3.0 * a1 * a2, a3 - v2 * a1
    f40, f41 = -3.0 * a2 * a2 - 4.0 * a1 * a3 + v2 * v2, a4 - 6.0 * v2 * a2
    return (b0, b1,
            f10 * b0 - f11 * b1, f10 * b1 + f11 * b0,
            f20 * b0 - f21 * b1, f20 * b1 + f21 * b0,
            f30 * b0 - f31 * b1, f30 * b1 + f31 * b0,
            f40 * b0 - f41 * b1, f40 * b1 + f41 * b0)


@_jit
def lumped_derivatives(q, qd, qdd, qddd, qdddd, l2, l3, g, tau, d1, d2, norm_p):
    """tau, dtau/dt, d2tau/dt2 per kg (each (P, 2) filled in) from the (P, 3) joint derivatives, and
    norm_p (P,) = |p| [m] of the TCP (``Torso.fk``: its x, z are those of w here, the same operations)."""
    for k in range(q.shape[0]):
        e = _link(l2, q[k, 1], qd[k, 1], qdd[k, 1], qddd[k, 1], qdddd[k, 1])
        h = _link(l3, q[k, 1] + q[k, 2], qd[k, 1] + qd[k, 2], qdd[k, 1] + qdd[k, 2], qddd[k, 1] + qddd[k, 2],
                  qdddd[k, 1] + qdddd[k, 2])
        w00, w01 = e[0] + h[0], e[1] + h[1]
        w10, w11 = e[2] + h[2], e[3] + h[3]
        w20, w21 = e[4] + h[4], e[5] + h[5]
        w30, w31 = e[6] + h[6], e[7] + h[7]
        w40, w41 = e[8] + h[8], e[9] + h[9]
        norm_p[k] = math.sqrt(w01 * w01 + w00 * w00)           # p = (x, z) = (w_im, w_re)
        x0, x1, x2, x3, x4 = w01, w11, w21, w31, w41
        om0, om1, omj = qd[k, 0], qdd[k, 0], qddd[k, 0]
        om2 = om0 * om0
        a00, a01 = w20 + g, x2 - x0 * om2
        a10, a11 = w30, x3 - x1 * om2 - 2.0 * x0 * om0 * om1
        a20, a21 = w40, (x4 - x2 * om2 - 4.0 * x1 * om0 * om1 - 2.0 * x0 * om1 * om1
                         - 2.0 * x0 * om0 * omj)
        # dw/dq2 = i w, dw/dq3 = i (l3 e^{i th2}); i u = (-u_im, u_re); Re(conj(u) v) = u_re v_re + u_im v_im
        for col in range(2):
            if col == 0:
                W00, W01, W10, W11, W20, W21 = -w01, w00, -w11, w10, -w21, w20
            else:
                W00, W01, W10, W11, W20, W21 = -h[1], h[0], -h[3], h[2], -h[5], h[4]
            tau[k, col] = W00 * a00 + W01 * a01
            d1[k, col] = (W10 * a00 + W11 * a01) + (W00 * a10 + W01 * a11)
            d2[k, col] = (W20 * a00 + W21 * a01) + 2.0 * (W10 * a10 + W11 * a11) + (W00 * a20 + W01 * a21)


@_jit
def _third_derivative_bound(d2, pts, gap, safety):
    """L3: ``safety`` times the largest |Delta d2tau/dt2| / g over the smooth pieces (0 without one)."""
    best = -math.inf
    any_smooth = False
    for i in range(gap.shape[0]):
        if gap[i]:
            continue
        any_smooth = True
        g = pts[i + 1] - pts[i]
        for j in range(2):
            v = abs(d2[i + 1, j] - d2[i, j]) / g
            if v > best or v != v:
                best = v
                if v != v:
                    return math.nan
    return safety * best if any_smooth else 0.0


@_jit
def bounds(pts, q, qd, qdd, qddd, qdddd, gap, l2, l3_m, gravity, m_lo, m_hi, lim, force_margin_n, headroom_nm,
           shift_rate, safety, worst, rate_bound):
    """The bounds of ``verify_between_samples`` over the (P,) evaluation points ``pts`` [s].

    ``q``..``qdddd``: (P, 3) joint positions and time derivatives there; ``gap``: (P - 1,) bool, the
    pieces in a breakpoint gap; ``lim``: (2, 2) torque limits [N m]; ``shift_rate``: (2,) bound on the
    rate of the limit shrink [N m/s]. Fills ``worst`` (2, P - 1) (per motor tau2, tau3: bound on the
    excess past the shrunk limits on each piece [N m], over the masses m_lo, m_hi [kg]) and
    ``rate_bound`` (2, P - 1) [N m/s]; returns L3 (per kg) [N m/(kg s^3)].
    """
    n = pts.shape[0]
    tau = np.empty((n, 2))
    d1 = np.empty((n, 2))
    d2 = np.empty((n, 2))
    norm_p = np.empty(n)
    lumped_derivatives(q, qd, qdd, qddd, qdddd, l2, l3_m, gravity, tau, d1, d2, norm_p)
    shift = np.empty((n, 2))
    for k in range(n):
        shift[k, 0] = headroom_nm + force_margin_n * norm_p[k]
        shift[k, 1] = headroom_nm + force_margin_n * l3_m
    l3 = _third_derivative_bound(d2, pts, gap, safety)
    for i in range(n - 1):
        g = pts[i + 1] - pts[i]
        half = 0.5 * g
        cubic = l3 * (g * g / 8.0)
        cubic_one = l3 * (g * g)
        for j in range(2):
            a1 = abs(d1[i, j])
            b1 = abs(d1[i + 1, j])
            r_piece = np_maximum(a1 + abs(d2[i, j]) * half, b1 + abs(d2[i + 1, j]) * half) + cubic
            one_sided = np_maximum(a1 + abs(d2[i, j]) * g, b1 + abs(d2[i + 1, j]) * g) + cubic_one
            if gap[i]:
                dq = abs(tau[i + 1, j] - tau[i, j]) / g
                rate_bound[j, i] = m_hi * np_maximum(one_sided, dq)
                r_piece = one_sided
            else:
                rate_bound[j, i] = m_hi * r_piece
            hi0, hi1 = lim[j, 1] - shift[i, j], lim[j, 1] - shift[i + 1, j]
            lo0, lo1 = lim[j, 0] + shift[i, j], lim[j, 0] + shift[i + 1, j]
            w = -math.inf
            for m in (m_lo, m_hi):
                up0, up1 = m * tau[i, j] - hi0, m * tau[i + 1, j] - hi1
                dn0, dn1 = lo0 - m * tau[i, j], lo1 - m * tau[i + 1, j]
                slack = (m * r_piece + shift_rate[j]) * g * 0.5
                if gap[i]:
                    up_b = np_maximum(up0, up1) + slack
                    dn_b = np_maximum(dn0, dn1) + slack
                else:
                    up_b = 0.5 * (up0 + up1) + slack
                    dn_b = 0.5 * (dn0 + dn1) + slack
                w = np_maximum(w, np_maximum(up_b, dn_b))
            worst[j, i] = w
    return l3


__all__ = ["bounds", "lumped_derivatives"]
