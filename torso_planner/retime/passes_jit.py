"""Compiled (numba) TOPP-RA passes: the backward pass (controllable sets) and the forward pass (greedy
path speeds) of ``torso_planner.retime.passes``, with each stage's linear program solved here instead
of by toppra's seidel solver wrapper. ``torso_planner.retime.solve`` uses them for ``backend="compiled"``
(the default); ``backend="fast"`` keeps toppra's solver, the reference they are tested against.

Stage i of a grid with N intervals has the variables (u, x) = (path acceleration, squared path speed
at s_i) and the rows ``au[i, k] u + ax[i, k] x <= rhs[i, k]`` (the canonical rows of every constraint,
their F and g applied: ``stage_rows``), the bounds ``xlo[i] <= x <= xhi[i]``, ``ulo[i] <= u <= uhi[i]``,
and the next stage's interval ``K[i+1, 0] <= x + 2 ds_i u <= K[i+1, 1]``. The backward pass takes the
least and the largest x of that polygon (a two-variable program, solved incrementally: each row that
the optimum so far breaks moves it onto the row's line, ``_lp2``); the forward pass, with x fixed,
the largest u (``_largest_u``). Rows are scaled to unit norm; a row counts as kept within ``TOL``;
a row with a NaN or infinite entry (a NaN torque term) makes its stage infeasible.
The steps and constants of the passes (the back-off of the next speed, the retries) are toppra's.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from torso_planner.numba_cache import keyed_njit

_jit = keyed_njit(__name__, [Path(__file__)])

TOL = 1e-10
"""A unit-norm row holds when it is broken by at most this much (units of its variables)."""
BOX = 1e12
"""Bound on |u| and x of every stage program (a polygon the rows leave open is cut here)."""


@_jit
def _lp2(cu, cx, ru, rx, rr, m):
    """max cu u + cx x over the m unit-norm rows ru u + rx x <= rr and the box |u|, |x| <= BOX, by adding
    the rows one by one (an optimum that breaks the next row moves onto its line, the best point there
    within the rows before). Returns (u, x), NaN when the rows leave no point."""
    u = BOX if cu > 0.0 else -BOX
    x = BOX if cx > 0.0 else -BOX
    if cu == 0.0:
        u = 0.0
    for k in range(m):
        if ru[k] * u + rx[k] * x <= rr[k] + TOL:
            continue
        if ru[k] == 0.0 and rx[k] == 0.0:       # a broken row without variables: 0 <= rr < 0
            return math.nan, math.nan
        # the line ru u + rx x = rr: p0 + t d with d along it
        pu, px = ru[k] * rr[k], rx[k] * rr[k]
        du, dx = -rx[k], ru[k]
        tlo, thi = -math.inf, math.inf
        for j in range(k + 4):
            if j < k:
                au, ax, r = ru[j], rx[j], rr[j]
            else:                               # the box: u <= B, -u <= B, x <= B, -x <= B
                q = j - k
                au = 1.0 if q == 0 else (-1.0 if q == 1 else 0.0)
                ax = 1.0 if q == 2 else (-1.0 if q == 3 else 0.0)
                r = BOX
            den = au * du + ax * dx
            num = r - (au * pu + ax * px)
            if den == 0.0:                      # parallel: the row holds on the whole line or nowhere
                if num < -TOL:
                    return math.nan, math.nan
                continue
            t = num / den
            if den > 0.0:
                thi = min(thi, t)
            else:
                tlo = max(tlo, t)
        if tlo > thi + TOL:
            return math.nan, math.nan
        if thi < tlo:
            thi = tlo = 0.5 * (tlo + thi)
        cd = cu * du + cx * dx
        t = thi if cd > 0.0 else (tlo if cd < 0.0 else max(tlo, min(thi, 0.0)))
        u, x = pu + t * du, px + t * dx
    return u, x


@_jit
def _rows(i, au, ax, rhs, xlo, xhi, ulo, uhi, ds, klo, khi, fix_x, ru, rx, rr):
    """Fill ru, rx, rr with stage i's unit-norm rows (its canonical rows, the bounds, the next stage's
    interval); with ``fix_x`` the x bounds are left out (the caller fixes x). Returns the row count."""
    m = 0
    for k in range(au.shape[1]):
        a, b, r = au[i, k], ax[i, k], rhs[i, k]
        nrm = math.sqrt(a * a + b * b)
        if not (math.isfinite(nrm) and math.isfinite(r)):       # NaN or inf: no point keeps the row
            ru[m], rx[m], rr[m] = 0.0, 0.0, -1.0
            m += 1
            continue
        if nrm == 0.0:
            if r < -TOL:
                ru[m], rx[m], rr[m] = 0.0, 0.0, -1.0        # an impossible row: 0 <= -1
                m += 1
            continue
        ru[m], rx[m], rr[m] = a / nrm, b / nrm, r / nrm
        m += 1
    bounds = ((0.0, 1.0, xhi[i]), (0.0, -1.0, -xlo[i]), (1.0, 0.0, uhi[i]), (-1.0, 0.0, -ulo[i]))
    for q in range(4):
        if fix_x and q < 2:
            continue
        a, b, r = bounds[q]
        if r != r:                                          # a NaN bound
            ru[m], rx[m], rr[m] = 0.0, 0.0, -1.0
            m += 1
        elif abs(r) < BOX:
            ru[m], rx[m], rr[m] = a, b, r
            m += 1
    two = 2.0 * ds[i]
    nrm = math.sqrt(two * two + 1.0)
    if khi < BOX:
        ru[m], rx[m], rr[m] = two / nrm, 1.0 / nrm, khi / nrm
        m += 1
    if klo > -BOX:
        ru[m], rx[m], rr[m] = -two / nrm, -1.0 / nrm, -klo / nrm
        m += 1
    return m


@_jit
def controllable_sets(au, ax, rhs, xlo, xhi, ulo, uhi, ds, sd_end):
    """Backward pass: K (N+1, 2) of squared path speeds (toppra's ``compute_controllable_sets``); rows
    from the failed stage down are NaN."""
    n = ds.size
    K = np.zeros((n + 1, 2))
    K[n, 0] = K[n, 1] = sd_end * sd_end
    size = au.shape[1] + 6
    ru, rx, rr = np.empty(size), np.empty(size), np.empty(size)
    for i in range(n - 1, -1, -1):
        m = _rows(i, au, ax, rhs, xlo, xhi, ulo, uhi, ds, K[i + 1, 0], K[i + 1, 1], False, ru, rx, rr)
        xu = _lp2(0.0, 1.0, ru, rx, rr, m)[1]
        xl = _lp2(0.0, -1.0, ru, rx, rr, m)[1]
        if xl != xl or xu != xu:
            K[: i + 1] = np.nan
            return K
        K[i, 0] = xl if xl > 0.0 else 0.0
        K[i, 1] = xu
    return K


@_jit
def _largest_u(i, x, au, ax, rhs, ulo, uhi, ds, klo, khi):
    """The largest u at stage i with x fixed (every row and bound), NaN when none is feasible."""
    hi, lo = uhi[i], ulo[i]
    if hi != hi or lo != lo:
        return math.nan
    for k in range(au.shape[1]):
        a, b, r = au[i, k], ax[i, k], rhs[i, k]
        nrm = math.sqrt(a * a + b * b)
        if not (math.isfinite(nrm) and math.isfinite(r)):
            return math.nan
        if nrm == 0.0:
            if r < -TOL:
                return math.nan
            continue
        a, rest = a / nrm, (r - b * x) / nrm
        if abs(a) <= 1e-14:
            if rest < -TOL:
                return math.nan
            continue
        if a > 0.0:
            hi = min(hi, rest / a)
        else:
            lo = max(lo, rest / a)
    two = 2.0 * ds[i]
    hi = min(hi, (khi - x) / two)
    lo = max(lo, (klo - x) / two)
    if lo > hi + TOL * math.sqrt(two * two + 1.0) / two:
        return math.nan
    return hi


@_jit
def forward_pass(au, ax, rhs, ulo, uhi, ds, K, sd_start, max_tries, small, tiny):
    """Forward pass (toppra's ``compute_parameterization``): (xs (N+1,), code) with code 0 "Ok",
    1 "FailUncontrollable" (the start speed is outside K[0]) or 2 "ErrUnknown" (a stage failed, or
    the law came to rest at an interior gridpoint: where only x = 0 is controllable, as at a static
    torque exactly at its limit, toppra's solver fails that stage within its tolerances; xs is NaN
    from there)."""
    n = ds.size
    xs = np.zeros(n + 1)
    x0 = sd_start * sd_start
    if x0 + small < K[0, 0] or K[0, 1] + small < x0:
        return xs, 1
    xs[0] = x0
    tries = 0
    i = 0
    while i < n:
        u = _largest_u(i, xs[i], au, ax, rhs, ulo, uhi, ds, K[i + 1, 0], K[i + 1, 1])
        if u != u:
            if tries < max_tries:
                xs[i] = max(xs[i] - tiny, 0.999 * xs[i])
                tries += 1
                continue
            xs[i + 1:] = np.nan
            return xs, 2
        tries = 0
        x_next = xs[i] + 2.0 * ds[i] * u
        x_next = max(x_next - tiny, 0.9999 * x_next)
        xs[i + 1] = min(K[i + 1, 1], max(K[i + 1, 0], x_next))
        if xs[i + 1] <= 0.0 and i + 1 < n:     # brought to rest inside the path: no rest-to-rest law
            xs[i + 1:] = np.nan
            return xs, 2
        i += 1
    return xs, 0
