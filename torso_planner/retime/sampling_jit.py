"""Compiled (numba) sampling of a retimed trajectory: the time law s(t) and the cubic path q(s).

The operations of the numpy reference, point by point and in the same order, so the values are the
same bit for bit (IEEE arithmetic, no fast-math; tested against the reference on lift trajectories
and edge cases in tests/test_verify_speed.py):

* the time law: ``Trajectory._params`` (constant path acceleration per grid interval) or
  ``SmoothedTrajectory._params`` and ``_position`` (its moving average over a window; ``_base_state``);
* the path: scipy's ``PPoly`` evaluation (``evaluate_poly1`` of ``scipy.interpolate._ppoly``: Horner
  by increasing powers, the interval with x[i] <= s < x[i+1], the last one closed, extrapolated
  beyond the ends) of the spline and of its derivative splines, each with its own coefficients
  (toppra's ``cspld``, ``cspldd`` and ``cspl.derivative(3)``, not re-derived here);
* ``TimeLawSampling.sample_derivatives``: the chain rule from (s, sd, sdd, sddd); its q, qd, qdd are
  ``TimeLawSampling.sample``'s.

Loaded on first use by ``torso_planner.retime.kernels`` (importing this module imports numba). A law is
passed as ``kind, t_grid, grid_s, sd, sdd, p_knots, window``: kind 0 a constant-sdd law (``p_knots``
and ``window`` unused), kind 1 its average over ``window`` [s] with ``p_knots`` (N+1,) the integral
of s at the grid times. A path as ``x`` (J+1,) knots and ``c0``..``c3`` (4..1, J, 3) the coefficients
of q, dq/ds, d2q/ds2, d3q/ds3. Times [s], path parameter, rad and its time derivatives.
"""
from __future__ import annotations

import numba
import numpy as np

_jit = numba.njit(cache=True, nogil=True, fastmath=False)
_jit_inline = numba.njit(cache=True, nogil=True, fastmath=False, inline="always")


@_jit_inline
def np_clip(x, lo, hi):
    """``np.clip`` of a float: x itself on a tie with a bound, NaN stays NaN."""
    m = lo if x < lo else x
    return hi if m > hi else m


@_jit_inline
def np_maximum(a, b):
    """``np.maximum`` of two floats: NaN if either is, else ``b`` unless a > b."""
    return a if (a > b or a != a) else b


@_jit_inline
def _bisect_right(a, x):
    """The number of entries of the sorted (nondecreasing) ``a`` that are <= x (``np.searchsorted(side="right")``)."""
    lo, hi = 0, a.shape[0]
    while lo < hi:
        mid = (lo + hi) >> 1
        if x < a[mid]:
            hi = mid
        else:
            lo = mid + 1
    return lo


@_jit_inline
def _interval(x, n, t, hint):
    """``clip(searchsorted(x, t, "right") - 1, 0, n - 1)``: the interval of t among the n pieces of the
    sorted knots ``x`` (n + 1 of them). ``hint``: the interval of the previous time (sorted times are
    found in a step); the answer does not depend on it."""
    if 0 <= hint < n:
        if x[hint] <= t and (hint == n - 1 or t < x[hint + 1]):
            return hint
        if hint + 1 < n and x[hint + 1] <= t and (hint + 1 == n - 1 or t < x[hint + 2]):
            return hint + 1
    i = _bisect_right(x, t) - 1
    if i < 0:
        return 0
    return n - 1 if i > n - 1 else i


@_jit_inline
def _const_law(t_grid, grid_s, sd, sdd, t, hint):
    """(s, sd, sdd, interval) of the constant-sdd law at time t (``Trajectory._params``)."""
    i = _interval(t_grid, sdd.shape[0], t, hint)
    dt = t - t_grid[i]
    u = sdd[i]
    v = sd[i] + dt * u
    s = grid_s[i] + dt * sd[i] + 0.5 * dt * dt * u
    return np_clip(s, grid_s[0], grid_s[grid_s.shape[0] - 1]), np_maximum(v, 0.0), u, i


@_jit_inline
def _base_state(t_grid, grid_s, sd, sdd, p_knots, t, hint):
    """(s, sd, sdd, integral of s, interval) of the constant-sdd law at time t, at rest outside it
    (``SmoothedTrajectory._base_state``)."""
    T = t_grid[t_grid.shape[0] - 1]
    tc = np_clip(t, 0.0, T)
    i = _interval(t_grid, sdd.shape[0], tc, hint)
    d = tc - t_grid[i]
    u = sdd[i]
    v = sd[i] + d * u
    s = grid_s[i] + d * sd[i] + 0.5 * d * d * u
    p = p_knots[i] + grid_s[i] * d + 0.5 * sd[i] * d * d + u * (d * d * d) / 6.0
    if t < 0.0:
        return grid_s[0], 0.0, 0.0, grid_s[0] * t, i
    if t > T:
        last = grid_s.shape[0] - 1
        return grid_s[last], 0.0, 0.0, p_knots[p_knots.shape[0] - 1] + grid_s[last] * (t - T), i
    return s, v, u, p, i


@_jit_inline
def law_at(kind, t_grid, grid_s, sd, sdd, p_knots, w, t, h1, h0):
    """(s, sd, sdd, sddd, h1, h0) of the law at time t (``_params_jerk``; sddd = 0 for the constant-sdd
    law); h1, h0: the grid intervals of t and t - w (hints for the next time)."""
    if kind == 0:
        s, v, u, h1 = _const_law(t_grid, grid_s, sd, sdd, t, h1)
        return s, v, u, 0.0, h1, h0
    s1, v1, u1, p1, h1 = _base_state(t_grid, grid_s, sd, sdd, p_knots, t, h1)
    s0, v0, u0, p0, h0 = _base_state(t_grid, grid_s, sd, sdd, p_knots, t - w, h0)
    s = np_clip((p1 - p0) / w, grid_s[0], grid_s[grid_s.shape[0] - 1])
    return s, np_maximum((s1 - s0) / w, 0.0), (v1 - v0) / w, (u1 - u0) / w, h1, h0


@_jit
def law_params(kind, t_grid, grid_s, sd, sdd, p_knots, w, t, s_out, v_out, u_out, j_out):
    """s, sd, sdd, sddd (each (K,)) of the law at (K,) times ``t`` (unclamped: as the reference)."""
    h1 = h0 = 0
    for k in range(t.shape[0]):
        s_out[k], v_out[k], u_out[k], j_out[k], h1, h0 = law_at(kind, t_grid, grid_s, sd, sdd, p_knots, w, t[k], h1, h0)


@_jit_inline
def position_at(kind, t_grid, grid_s, sd, sdd, p_knots, w, t, h1, h0):
    """(s, h1, h0) of the law at time t (``_position``: for the average, from the integrals alone)."""
    if kind == 0:
        s, _, _, h1 = _const_law(t_grid, grid_s, sd, sdd, t, h1)
        return s, h1, h0
    p1, h1 = _base_state(t_grid, grid_s, sd, sdd, p_knots, t, h1)[3:]
    p0, h0 = _base_state(t_grid, grid_s, sd, sdd, p_knots, t - w, h0)[3:]
    return np_clip((p1 - p0) / w, grid_s[0], grid_s[grid_s.shape[0] - 1]), h1, h0


@_jit
def law_positions(kind, t_grid, grid_s, sd, sdd, p_knots, w, t, s_out):
    """s (K,) of the law at (K,) times ``t`` (``position_at``)."""
    h1 = h0 = 0
    for k in range(t.shape[0]):
        s_out[k], h1, h0 = position_at(kind, t_grid, grid_s, sd, sdd, p_knots, w, t[k], h1, h0)


@_jit_inline
def _cubic(c, i, j, r):
    """scipy's ``evaluate_poly1`` (no derivative) of a cubic: column j of piece i at local coordinate r."""
    return 0.0 + c[3, i, j] + c[2, i, j] * r + c[1, i, j] * (r * r) + c[0, i, j] * (r * r * r)


@_jit_inline
def _quadratic(c, i, j, r):
    """``_cubic`` for a quadratic (the first derivative)."""
    return 0.0 + c[2, i, j] + c[1, i, j] * r + c[0, i, j] * (r * r)


@_jit_inline
def _linear(c, i, j, r):
    """``_cubic`` for a linear piece (the second derivative)."""
    return 0.0 + c[1, i, j] + c[0, i, j] * r


@_jit
def sample_derivatives(kind, t_grid, grid_s, sd, sdd, p_knots, w, x, c0, c1, c2, c3, t, q, qd, qdd, qddd, qdddd):
    """``TimeLawSampling.sample_derivatives`` at (K,) times ``t`` already clamped: the five (K, 3) filled in."""
    m = t.shape[0]
    ss, vs, us, js = np.empty(m), np.empty(m), np.empty(m), np.empty(m)
    law_params(kind, t_grid, grid_s, sd, sdd, p_knots, w, t, ss, vs, us, js)
    n = c0.shape[1]
    i = 0
    for k in range(m):
        s, v, u, jk = ss[k], vs[k], us[k], js[k]
        i = _interval(x, n, s, i)
        r = s - x[i]
        for j in range(3):
            d1 = _quadratic(c1, i, j, r)
            d2 = _linear(c2, i, j, r)
            d3 = 0.0 + c3[0, i, j]
            q[k, j] = _cubic(c0, i, j, r)
            qd[k, j] = d1 * v
            qdd[k, j] = d2 * (v * v) + d1 * u
            qddd[k, j] = d3 * (v * v * v) + 3.0 * d2 * v * u + d1 * jk
            qdddd[k, j] = 6.0 * d3 * (v * v) * u + d2 * (3.0 * (u * u) + 4.0 * v * jk)


__all__ = ["law_at", "law_params", "law_positions", "position_at", "sample_derivatives", "np_clip", "np_maximum"]
