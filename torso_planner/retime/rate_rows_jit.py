"""Compiled (numba) rows of the near-optimal law's linear programs: the code of
``torso_planner.retime.rate_rows``, which is the name to use (it imports this module, and numba, on
the first call).

``torso_planner.retime.rate_lp`` states the programs; its numpy assembly (``_Rows``, kept as the
reference) and these kernels give bit-identical rows in the same order, so HiGHS sees the same
program. Row layout: every row a . x <= ub over x_0..x_N has four entries, ``cols`` (R, 4) int64
indices into x_0..x_N and ``vals`` (R, 4) (0.0: no entry; an entry on the fixed ends x_0 = x_N = 0
is 0.0 too).

Packed torques ``vals_lin`` (B, 2, 2, 3, N) float: per binding model b, joint j (tau2, tau3), side
(0: R, the torque at the start of interval i; 1: L, at its end) the (lo, hi, const) of
tau = lo x_i + hi x_{i+1} + const [N m]. ``rest`` (B, 2, 2): the static torques at the start and the
end [N m]. ``lim_lo``, ``lim_hi`` (N+1, 2): the torque limits at the gridpoints [N m]. ``mid``
(B, 2, 3, K): (lo, hi, const) of the torque at the middle of the (K,) intervals ``mid_at`` int64
(x there is (x_i + x_{i+1}) / 2), ``mid_lo``, ``mid_hi`` (K, 2) its limits.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from torso_planner.numba_cache import keyed_njit

_jit = keyed_njit(__name__, [Path(__file__)])


@_jit
def _put(cols, vals, ub, r, c0, v0, c1, v1, c2, v2, c3, v3, u):
    cols[r, 0], cols[r, 1], cols[r, 2], cols[r, 3] = c0, c1, c2, c3
    vals[r, 0], vals[r, 1], vals[r, 2], vals[r, 3] = v0, v1, v2, v3
    ub[r] = u


@_jit
def _bound_row(cols, vals, ub, r, sign, i, lo, hi, c, lim_lo, lim_hi):
    """Row r of a torque lo x_i + hi x_{i+1} + c against its limits: tau <= lim_hi (sign 0) or
    -tau <= -lim_lo (sign 1)."""
    if sign == 0:
        _put(cols, vals, ub, r, i, lo, i + 1, hi, 0, 0.0, 0, 0.0, lim_hi - c)
    else:
        _put(cols, vals, ub, r, i, -lo, i + 1, -hi, 0, 0.0, 0, 0.0, c - lim_lo)


@_jit
def _diff_row(cols, vals, ub, r, sign, ip, plo, phi, iq, qlo, qhi, budget, dc):
    """Row r of |tau_p - tau_q| <= budget (tau_p = plo x_ip + phi x_{ip+1} + ..., tau_q likewise, dc the
    difference of their constants): tau_p - tau_q <= budget (sign 0) or tau_q - tau_p <= budget (sign 1)."""
    if sign == 0:
        _put(cols, vals, ub, r, ip, plo, ip + 1, phi, iq, -qlo, iq + 1, -qhi, budget - dc)
    else:
        _put(cols, vals, ub, r, ip, -plo, ip + 1, -phi, iq, qlo, iq + 1, qhi, budget + dc)


@_jit
def _interpolated(lin, b, j, tg, dt, t, c0, cn):
    """(k, lo, hi, const) of the base law's torque at time ``t`` (``rate_lp._interpolated``)."""
    n = dt.size
    lo_i, hi_i = 0, n + 1              # searchsorted(tg, t, side="right"): the first index with tg > t
    while lo_i < hi_i:
        mid = (lo_i + hi_i) // 2
        if tg[mid] <= t:
            lo_i = mid + 1
        else:
            hi_i = mid
    k = min(max(lo_i - 1, 0), n - 1)
    th = min(max((t - tg[k]) / dt[k], 0.0), 1.0)
    inside = 1.0 if (t >= 0.0 and t <= tg[n]) else 0.0
    const = (1 - th) * lin[b, j, 0, 2, k] + th * lin[b, j, 1, 2, k]
    if t < 0.0:
        const = c0
    elif t > tg[n]:
        const = cn
    lo = inside * ((1 - th) * lin[b, j, 0, 0, k] + th * lin[b, j, 1, 0, k])
    hi = inside * ((1 - th) * lin[b, j, 0, 1, k] + th * lin[b, j, 1, 1, k])
    return k, lo, hi, const


@_jit
def _limit_rows(lin, lim_lo, lim_hi, cols, vals, ub):
    """The torque-limit rows (per model, joint, side R/L: tau <= hi, then -tau <= -lo); returns the next row."""
    n = lin.shape[4]
    r = 0
    for b in range(lin.shape[0]):
        for j in range(2):
            for side in range(2):
                for sign in range(2):
                    for i in range(n):
                        g = i + side
                        _bound_row(cols, vals, ub, r, sign, i, lin[b, j, side, 0, i], lin[b, j, side, 1, i],
                                   lin[b, j, side, 2, i], lim_lo[g, j], lim_hi[g, j])
                        r += 1
    return r


@_jit
def _interval_rate_rows(lin, b, j, dt, rate, cols, vals, ub, r):
    """|tau_L - tau_R| <= rate dt_i inside each interval of model b, joint j; returns the next row."""
    for sign in range(2):
        for i in range(dt.size):
            _diff_row(cols, vals, ub, r, sign, i, lin[b, j, 1, 0, i], lin[b, j, 1, 1, i], i, lin[b, j, 0, 0, i],
                      lin[b, j, 0, 1, i], rate * dt[i], lin[b, j, 1, 2, i] - lin[b, j, 0, 2, i])
            r += 1
    return r


@_jit
def _window_rate_rows(lin, b, j, c0, cn, ak, alo, ahi, ac, budget, cols, vals, ub, r):
    """|tau(t_i+-) - tau(t_i -+ w)| <= budget of model b, joint j: the one-sided gridpoint torques (side 0:
    just after, R of interval i, rest after the end; side 1: just before, L of interval i - 1, rest
    before the start) against the law at t_i - w (``ak``... first half) and t_i + w (second half);
    returns the next row."""
    n = lin.shape[4]
    for side in range(2):
        for sign in range(2):
            for half in range(2):
                for g in range(n + 1):
                    e = half * (n + 1) + g
                    k = ak[e]
                    if side == 0:
                        pi = g if g < n else n - 1
                        plo = lin[b, j, 0, 0, g] if g < n else 0.0
                        phi = lin[b, j, 0, 1, g] if g < n else 0.0
                        pc = lin[b, j, 0, 2, g] if g < n else cn
                    else:
                        pi = g - 1 if g > 0 else 0
                        plo = lin[b, j, 1, 0, g - 1] if g > 0 else 0.0
                        phi = lin[b, j, 1, 1, g - 1] if g > 0 else 0.0
                        pc = lin[b, j, 1, 2, g - 1] if g > 0 else c0
                    _diff_row(cols, vals, ub, r, sign, pi, plo, phi, k, alo[e], ahi[e], budget, pc - ac[e])
                    r += 1
    return r


@_jit
def _mid_rows(lin, mid_at, mid, mid_lo, mid_hi, b, j, half, rate, cols, vals, ub, r):
    """Rows of the torque M at the middle of the intervals ``mid_at``, model b, joint j: lo <= M <= hi
    (M <= hi, then -M <= -lo), then |M - R| <= rate half_0 and |L - M| <= rate half_1 (each: + then
    -); returns the next row."""
    for sign in range(2):
        for e in range(mid_at.size):
            _bound_row(cols, vals, ub, r, sign, mid_at[e], mid[b, j, 0, e], mid[b, j, 1, e], mid[b, j, 2, e],
                       mid_lo[e, j], mid_hi[e, j])
            r += 1
    for part in range(2):
        for sign in range(2):
            for e in range(mid_at.size):
                i = mid_at[e]
                if part == 0:           # p = M, q = R
                    plo, phi, pc = mid[b, j, 0, e], mid[b, j, 1, e], mid[b, j, 2, e]
                    qlo, qhi, qc = lin[b, j, 0, 0, i], lin[b, j, 0, 1, i], lin[b, j, 0, 2, i]
                else:                   # p = L, q = M
                    plo, phi, pc = lin[b, j, 1, 0, i], lin[b, j, 1, 1, i], lin[b, j, 1, 2, i]
                    qlo, qhi, qc = mid[b, j, 0, e], mid[b, j, 1, e], mid[b, j, 2, e]
                _diff_row(cols, vals, ub, r, sign, i, plo, phi, i, qlo, qhi, rate * half[i, part], pc - qc)
                r += 1
    return r


@_jit
def program_rows(lin, rest, lim_lo, lim_hi, tg, dt, rate, w, mid_at, mid, mid_lo, mid_hi, half):
    """Every row of one program (``rate_lp._Problem.solve``): the torque limits, then per model and
    joint the rate inside each interval and of each one-sided gridpoint torque against the law at
    t_i -+ w, then per model and joint the rows of the torque at the middles of the (K,) intervals
    ``mid_at`` (``_mid_rows``). ``tg`` (N+1,) gridpoint, ``dt`` (N,) interval and ``half`` (N, 2)
    half-interval times of the previous law [s], ``rate`` the rate bound used [N m/s], ``w`` the window [s],
    ``mid`` (B, 2, 3, K) the middle torques, ``mid_lo``, ``mid_hi`` (K, 2) their limits [N m].
    Returns (cols (R, 4), vals (R, 4), ub (R,))."""
    nb = lin.shape[0]
    n = dt.size
    total = nb * 2 * 4 * n + nb * 2 * (2 * n + 8 * (n + 1)) + nb * 2 * 6 * mid_at.size
    cols = np.zeros((total, 4), dtype=np.int64)
    vals = np.zeros((total, 4))
    ub = np.empty(total)
    r = _limit_rows(lin, lim_lo, lim_hi, cols, vals, ub)
    ak = np.empty(2 * (n + 1), dtype=np.int64)        # the law at t_i - w (first half), t_i + w (second)
    alo = np.empty(2 * (n + 1))
    ahi = np.empty(2 * (n + 1))
    ac = np.empty(2 * (n + 1))
    for b in range(nb):
        for j in range(2):
            r = _interval_rate_rows(lin, b, j, dt, rate, cols, vals, ub, r)
            c0, cn = rest[b, j, 0], rest[b, j, 1]
            for e in range(2 * (n + 1)):
                t = tg[e] - w if e <= n else tg[e - n - 1] + w
                ak[e], alo[e], ahi[e], ac[e] = _interpolated(lin, b, j, tg, dt, t, c0, cn)
            r = _window_rate_rows(lin, b, j, c0, cn, ak, alo, ahi, ac, rate * w, cols, vals, ub, r)
    for b in range(nb):
        for j in range(2):
            r = _mid_rows(lin, mid_at, mid, mid_lo, mid_hi, b, j, half, rate, cols, vals, ub, r)
    # one entry per column and row: duplicates summed into the first; the fixed ends are no variables
    for q in range(total):
        for a in range(4):
            for bb in range(a + 1, 4):
                if cols[q, a] == cols[q, bb]:
                    vals[q, a] += vals[q, bb]
                    vals[q, bb] = 0.0
        for a in range(4):
            if cols[q, a] == 0 or cols[q, a] == n:
                vals[q, a] = 0.0
    return cols, vals, ub


@_jit
def slack(cols, vals, ub, x_inner):
    """(R,) ub - A x for the (N-1,) interior x (x_0 = x_N = 0), summed as numpy sums a row."""
    R = ub.size
    n = x_inner.size + 1
    out = np.empty(R)
    for r in range(R):
        acc = 0.0
        for k in range(4):
            c = cols[r, k]
            xv = x_inner[c - 1] if 0 < c < n else 0.0
            acc = vals[r, k] * xv if k == 0 else acc + vals[r, k] * xv
        out[r] = ub[r] - acc
    return out


@_jit
def box_slack(cols, vals, ub, lo_inner, hi_inner):
    """(R,) ub - max A x over the box lo <= x <= hi of the (N-1,) interior x (x_0 = x_N = 0): the least
    slack any x in the box leaves; a row with box slack >= 0 holds everywhere in the box."""
    R = ub.size
    n = lo_inner.size + 1
    out = np.empty(R)
    for r in range(R):
        acc = 0.0
        for k in range(4):
            c = cols[r, k]
            v = vals[r, k]
            if v != 0.0 and 0 < c < n:
                acc += v * hi_inner[c - 1] if v > 0.0 else v * lo_inner[c - 1]
        out[r] = ub[r] - acc
    return out


@_jit
def csr_rows(cols, vals, rows):
    """(starts int32, column indices int32 over x_1..x_{N-1}, values) of ``rows``, as HiGHS reads them."""
    nnz = 0
    for q in rows:
        for k in range(4):
            if vals[q, k] != 0.0:
                nnz += 1
    starts = np.empty(rows.size, dtype=np.int32)
    index = np.empty(nnz, dtype=np.int32)
    value = np.empty(nnz)
    p = 0
    for e in range(rows.size):
        q = rows[e]
        starts[e] = p
        for k in range(4):
            if vals[q, k] != 0.0:
                index[p] = cols[q, k] - 1
                value[p] = vals[q, k]
                p += 1
    return starts, index, value


@_jit
def times(x, ds):
    """((N+1,) gridpoint times [s], (N,) interval times [s]) of the squared path speeds ``x``."""
    n = ds.size
    tg = np.empty(n + 1)
    dt = np.empty(n)
    tg[0] = 0.0
    acc = 0.0
    for i in range(n):
        d = 2.0 * ds[i] / max(math.sqrt(max(x[i], 0.0)) + math.sqrt(max(x[i + 1], 0.0)), 1e-300)
        dt[i] = d
        acc += d
        tg[i + 1] = acc
    return tg, dt
