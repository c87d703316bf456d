"""Motor torques that are linear in two neighbouring squared path speeds, and the numpy assembly of
the near-optimal law's program rows from them (``torso_planner.retime.rate_lp``: the reference that
the compiled rows of ``rate_rows_jit`` equal bit for bit).

On a grid s_0..s_N with squared path speeds x_0..x_N [1/s^2] and u_i = (x_{i+1} - x_i) / (2 ds_i) on
interval i, a torque tau = a(s) u + b(s) x + c(s) at an end of interval i is lo x_i + hi x_{i+1} +
const [N m] (``Values``). Rows a . x <= ub over x_0..x_N have at most 4 entries (``Rows``,
``RowMatrix``).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from torso_planner.retime import rate_rows


@dataclass(frozen=True, eq=False)
class Values:
    """Torques of one joint that are linear in two neighbouring x: tau = lo * x_i + hi * x_{i+1} + const
    for the (K,) intervals ``i`` (each array (K,))."""

    i: np.ndarray
    lo: np.ndarray
    hi: np.ndarray
    const: np.ndarray


def at_speeds(packed: np.ndarray, x: np.ndarray) -> np.ndarray:
    """lo x_i + hi x_{i+1} + const of packed (..., 3, N) torques at the (N+1,) x [N m]: (..., N)."""
    return packed[..., 0, :] * x[:-1] + packed[..., 1, :] * x[1:] + packed[..., 2, :]


def subset(v: Values, at: np.ndarray) -> Values:
    """``v`` at the intervals ``at`` (v indexed by interval)."""
    return Values(at, v.lo[at], v.hi[at], v.const[at])


def interval_values(a, b, c, ds):
    """Per joint, (R values, L values): the torque at the start and end of each interval under its u."""
    n = ds.size
    i = np.arange(n)
    k = 0.5 / ds
    right = tuple(Values(i, b[:-1, j] - a[:-1, j] * k, a[:-1, j] * k, c[:-1, j]) for j in range(2))
    left = tuple(Values(i, -a[1:, j] * k, b[1:, j] + a[1:, j] * k, c[1:, j]) for j in range(2))
    return right, left


def node_values(v: Values, c0: float, cn: float, plus: bool) -> Values:
    """The (N+1,) one-sided torques at the gridpoints: just after (``plus``: R of interval i, rest after
    the end) or just before (L of interval i - 1, rest before the start)."""
    z = np.zeros(1)
    if plus:
        return Values(np.concatenate([v.i, [v.i[-1]]]), np.concatenate([v.lo, z]), np.concatenate([v.hi, z]),
                       np.concatenate([v.const, [cn]]))
    return Values(np.concatenate([[0], v.i]), np.concatenate([z, v.lo]), np.concatenate([z, v.hi]),
                   np.concatenate([[c0], v.const]))


def twice(v: Values) -> Values:
    """``v`` repeated (the node values against both shifted times)."""
    return Values(np.tile(v.i, 2), np.tile(v.lo, 2), np.tile(v.hi, 2), np.tile(v.const, 2))


def interpolated(R: Values, L: Values, tg, dt, t, c0: float, cn: float) -> Values:
    """The base law's torque at times ``t``: inside interval k linear in time between its R and L
    values (the gridpoint times of the previous program); at rest before the start / after the end."""
    n = dt.size
    k = np.clip(np.searchsorted(tg, t, side="right") - 1, 0, n - 1)
    th = np.clip((t - tg[k]) / dt[k], 0.0, 1.0)
    inside = ((t >= 0.0) & (t <= tg[-1])).astype(float)
    const = (1 - th) * R.const[k] + th * L.const[k]
    const = np.where(t < 0.0, c0, np.where(t > tg[-1], cn, const))
    return Values(k, inside * ((1 - th) * R.lo[k] + th * L.lo[k]), inside * ((1 - th) * R.hi[k] + th * L.hi[k]),
                   const)


class Rows:
    """Rows a . x <= ub over x_0..x_N, each with at most 4 entries (two neighbouring pairs), gathered in blocks."""

    def __init__(self, n: int):
        self.n = n
        self.cols, self.vals, self.ub = [], [], []

    def _add(self, cols_vals, ub):
        k = ub.size
        c = np.zeros((k, 4), dtype=np.int64)
        v = np.zeros((k, 4))
        for j, (cols, vals) in enumerate(cols_vals):
            c[:, j], v[:, j] = cols, vals
        self.cols.append(c)
        self.vals.append(v)
        self.ub.append(ub)

    def add_bounds(self, v: Values, lo, hi):
        """lo <= tau <= hi."""
        self._add([(v.i, v.lo), (v.i + 1, v.hi)], hi - v.const)
        self._add([(v.i, -v.lo), (v.i + 1, -v.hi)], v.const - lo)

    def add_abs_diff(self, p: Values, q: Values, budget):
        """|tau_p - tau_q| <= budget."""
        dc = p.const - q.const
        terms = [(p.i, p.lo), (p.i + 1, p.hi), (q.i, -q.lo), (q.i + 1, -q.hi)]
        self._add(terms, budget - dc)
        self._add([(c, -v) for c, v in terms], budget + dc)

    def matrix(self) -> "RowMatrix":
        cols, vals = np.concatenate(self.cols), np.concatenate(self.vals)
        for a in range(4):                      # one entry per column and row: duplicates summed into the first
            for b in range(a + 1, 4):
                same = cols[:, a] == cols[:, b]
                vals[:, a] += np.where(same, vals[:, b], 0.0)
                vals[:, b] = np.where(same, 0.0, vals[:, b])
        vals[(cols == 0) | (cols == self.n)] = 0.0            # x_0 = x_N = 0 are not variables
        return RowMatrix(cols, vals, np.concatenate(self.ub))


@dataclass(frozen=True, eq=False)
class RowMatrix:
    """Rows of at most 4 entries: ``cols`` (R, 4) indices into x_0..x_N, ``vals`` (R, 4) (0: no entry),
    ``ub`` (R,)."""

    cols: np.ndarray
    vals: np.ndarray
    ub: np.ndarray

    def slack(self, x_inner: np.ndarray) -> np.ndarray:
        """ub - A x for the (N-1,) interior x (compiled, ``rate_rows.slack``)."""
        return rate_rows.slack(self.cols, self.vals, self.ub, np.ascontiguousarray(x_inner, dtype=float))

    def box_slack(self, lo_inner: np.ndarray, hi_inner: np.ndarray) -> np.ndarray:
        """ub - max A x over lo <= x <= hi (interior x; compiled, ``rate_rows.box_slack``)."""
        c = np.ascontiguousarray
        return rate_rows.box_slack(self.cols, self.vals, self.ub, c(lo_inner, dtype=float), c(hi_inner, dtype=float))

    def csr_rows(self, rows: np.ndarray):
        """(starts, column indices, values) of ``rows`` over the interior x_1..x_{N-1}, as HiGHS reads them."""
        return rate_rows.csr_rows(self.cols, self.vals, np.asarray(rows, dtype=np.int64))
