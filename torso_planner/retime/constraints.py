"""TOPP-RA constraints of the coupled torso: batched motor torques (Pinocchio) and joint speeds."""
from __future__ import annotations

import numpy as np
import toppra.constraint as ta_constraint
from toppra.constants import INFTY
from toppra.constraint.linear_constraint import canlinear_colloc_to_interpolate

from torso_planner.model.dynamics import TorsoDynamics

from torso_planner.retime.lumped import LumpedTorques


class BatchedTorqueConstraint(ta_constraint.LinearConstraint):
    """tau_lo + d(q) <= tau_j <= tau_hi - d(q) for the joints ``rows`` (default q2, q3), for every
    dynamics model given, Interpolation scheme.

    ``dynamics``: one model or a sequence (e.g. the two ends of a payload interval: torques are
    affine in the payload, so the ends cover the interval). ``shift_nm``: optional callable
    (N, 3) joint positions -> (N, len(rows)) non-negative, position-dependent shrink of the limits
    [N m] (e.g. headroom + |J_i(q)| f_ext). For each model, a, b, c come from the torques over
    3(N+1) states: c = ID(q, 0, 0), a = ID(q, 0, q') - c, b = ID(q, q', q'') - c; the shrink enters
    as two rows per torque, tau + d <= hi and tau - d >= lo. For ``TorsoDynamics`` models (the
    lumped-mass torso) ID is the closed form of ``torso_planner.retime.lumped`` (equal to Pinocchio to
    1e-12 N m, tests/test_lumped_torques.py; tau2, tau3 are proportional to the lumped mass, so one
    evaluation serves every model); any other model: one batched ``inverse_dynamics`` call each.
    """

    def __init__(self, dynamics, tau_limits_nm, rows=(1, 2), shift_nm=None):
        super().__init__()
        self.models = tuple(dynamics) if isinstance(dynamics, (list, tuple)) else (dynamics,)
        self.dynamics = self.models[0]
        self.rows = tuple(rows)
        self.shift_nm = shift_nm
        lim = np.asarray(tau_limits_nm, dtype=float)
        self._lim = lim
        k = len(self.rows)
        self.identical = True
        self.set_discretization_type(ta_constraint.DiscretizationType.Interpolation)
        self.dof = 3
        m = len(self.models)
        eye = np.eye(k)
        blocks_f, blocks_g = [], []
        for _ in range(m):   # per model: tau <= hi, -tau <= -lo; with a shift: (tau + d) <= hi, -(tau - d) <= -lo
            if shift_nm is None:
                blocks_f.append(np.vstack([eye, -eye]))
            else:
                blocks_f.append(np.block([[eye, np.zeros((k, k))], [np.zeros((k, k)), -eye]]))
            blocks_g.append(np.concatenate([lim[:, 1], -lim[:, 0]]))
        self._F = _block_diag(blocks_f)
        self._g = np.concatenate(blocks_g)

    def compute_constraint_params(self, path, gridpoints):
        terms, d = self._terms(path, gridpoints)
        a_all, b_all, c_all = [], [], []
        for a, b, c in terms:
            if self.shift_nm is None:
                a_all.append(a)
                b_all.append(b)
                c_all.append(c)
            else:
                a_all += [a, a]
                b_all += [b, b]
                c_all += [c + d, c - d]
        return canlinear_colloc_to_interpolate(np.hstack(a_all), np.hstack(b_all), np.hstack(c_all), self._F, self._g,
                                               None, None, gridpoints, identical=True)

    def _terms(self, path, s):
        """Per model, the (a, b, c) of tau = a sdd + b sd^2 + c at the (P,) path positions ``s``, each
        (P, len(rows)) [N m per unit], and the (P, len(rows)) limit shrink (None without one)."""
        n = s.shape[0]
        p = path(s)
        ps = path(s, 1)
        pss = path(s, 2)
        z = np.zeros_like(p)
        d = None if self.shift_nm is None else np.asarray(self.shift_nm(p), dtype=float)
        qs, qds, qdds = np.concatenate([p, p, p]), np.concatenate([z, z, ps]), np.concatenate([z, ps, pss])
        lumped = self._lumped()
        per_kg = None if lumped is None else lumped.per_kg(qs, qds, qdds)
        out = []
        for model in self.models:
            if per_kg is not None:          # closed form, exact for the lumped-mass torso (tau2, tau3 ~ M)
                tau = per_kg * float(model.total_mass_kg)
            else:
                tau = model.inverse_dynamics(qs, qds, qdds)[:, self.rows]
            c = tau[:n]
            out.append((tau[n:2 * n] - c, tau[2 * n:] - c, c))
        return out, d

    def excess_between_nm(self, path, gridpoints, sd, fractions) -> np.ndarray:
        """(N,) how far the torques leave this constraint's limits inside each grid interval [N m]
        (<= 0: inside), for every model, at the interior points s_i + f (s_{i+1} - s_i), f in
        ``fractions`` (in (0, 1)), under the constant-path-acceleration law of the (N+1,) path
        speeds ``sd`` [1/s] (``Trajectory.from_grid``: sdd_i = (sd_{i+1}^2 - sd_i^2) / (2 ds_i), sd^2
        linear in s on the interval). There tau = a(s) sdd_i + b(s) sd(s)^2 + c(s) is the
        trajectory's torque exactly, which the Interpolation scheme bounds at the interval's ends only.
        """
        grid = np.asarray(gridpoints, dtype=float)
        f = np.asarray(fractions, dtype=float)
        x = np.asarray(sd, dtype=float) ** 2
        ds = np.diff(grid)
        u = 0.5 * np.diff(x) / ds
        s = (grid[:-1, None] + ds[:, None] * f[None, :]).ravel()
        xs = (x[:-1, None] + np.diff(x)[:, None] * f[None, :]).ravel()[:, None]
        us = np.repeat(u, f.size)[:, None]
        terms, d = self._terms(path, s)
        dd = 0.0 if d is None else d
        lo, hi = self._lim[:, 0], self._lim[:, 1]
        worst = np.full(s.shape[0], -np.inf)
        for a, b, c in terms:
            tau = a * us + b * xs + c
            worst = np.maximum(worst, np.maximum(tau + dd - hi, lo - (tau - dd)).max(axis=1))
        return worst.reshape(ds.size, f.size).max(axis=1)

    def static_torques(self, q) -> list:
        """Per model, the (N, len(rows)) static torques (gravity alone) at (N, 3) joint positions [N m]:
        the constraint's c term, in closed form for lumped-mass models as ``compute_constraint_params``
        (any other model: its ``gravity``)."""
        lumped = self._lumped()
        if lumped is None:
            return [np.asarray(m.gravity(q))[:, self.rows] for m in self.models]
        z = np.zeros_like(q)
        per_kg = lumped.per_kg(q, z, z)
        return [per_kg * float(m.total_mass_kg) for m in self.models]

    def _lumped(self):
        """The closed-form torques when every model is a lumped-mass ``TorsoDynamics`` of one torso and
        the rows are (tau2, tau3); None otherwise (then each model's ``inverse_dynamics``)."""
        if self.rows != (1, 2):
            return None
        torsos = {getattr(m, "torso", None) for m in self.models}
        if len(torsos) != 1 or None in torsos or not all(isinstance(m, TorsoDynamics) for m in self.models):
            return None
        return LumpedTorques.of(next(iter(torsos)))


def _block_diag(blocks) -> np.ndarray:
    rows = sum(b.shape[0] for b in blocks)
    cols = sum(b.shape[1] for b in blocks)
    out = np.zeros((rows, cols))
    r = c = 0
    for b in blocks:
        out[r:r + b.shape[0], c:c + b.shape[1]] = b
        r, c = r + b.shape[0], c + b.shape[1]
    return out


class SpeedConstraint(ta_constraint.LinearConstraint):
    """|qd_j| <= vmax_j as the bound sd^2 <= min_j (vmax_j / |q_j'(s)|)^2 (what toppra's
    ``JointVelocityConstraint`` computes, in numpy and without its per-instance string formatting).

    ``over_intervals``: False (default, toppra's): |q_j'| at each gridpoint, so the speed holds at the
    gridpoints only. True: |q_j'| is replaced by its maximum over the grid intervals next to the
    gridpoint (``max_abs_slope_over_intervals``, exact for a cubic spline path); sd^2 is linear in s
    on an interval (constant path acceleration), so it stays below its larger end value, and the
    speed then holds at every s of the path, not only at the gridpoints.
    """

    def __init__(self, vmax_rad_s, over_intervals: bool = False):
        super().__init__()
        self.vmax = np.asarray(vmax_rad_s, dtype=float)
        self.dof = self.vmax.size
        self.over_intervals = bool(over_intervals)

    def compute_constraint_params(self, path, gridpoints):
        if self.over_intervals:
            per_interval = max_abs_slope_over_intervals(path, gridpoints)          # (N, dof)
            qs = np.vstack([per_interval[:1], np.maximum(per_interval[:-1], per_interval[1:]), per_interval[-1:]])
        else:
            qs = path(gridpoints, 1)
        with np.errstate(divide="ignore"):
            ratio = np.where(np.abs(qs) > 0.0, (self.vmax / np.abs(qs)) ** 2, np.inf)
        xbound = np.zeros((gridpoints.shape[0], 2))
        xbound[:, 1] = np.minimum(ratio.min(axis=1), INFTY)
        return None, None, None, None, None, None, xbound


def max_abs_slope_over_intervals(path, gridpoints) -> np.ndarray:
    """(N, dof) max over s in [s_i, s_{i+1}] of |q_j'(s)| for a cubic spline path (a toppra
    ``SplineInterpolator``: its scipy ``CubicSpline`` ``cspl``) and (N+1,) increasing gridpoints.

    Exact: q' is continuous and quadratic on each spline piece, so its extremes on an interval are
    at the interval's ends or where q'' (linear on a piece) vanishes; those points are evaluated.
    """
    grid = np.asarray(gridpoints, dtype=float)
    d2 = path.cspl.derivative(2)
    x, c = np.asarray(d2.x, dtype=float), np.asarray(d2.c, dtype=float)     # q'' = c0 (s - x_k) + c1 on piece k
    c = c.reshape(c.shape[0], c.shape[1], -1)
    with np.errstate(divide="ignore", invalid="ignore"):
        roots = x[:-1, None] - c[1] / c[0]                                  # (pieces, dof)
    inside = (c[0] != 0.0) & (roots > x[:-1, None]) & (roots < x[1:, None])
    out = np.empty((grid.size - 1, c.shape[2]))
    for j in range(c.shape[2]):
        r = roots[inside[:, j], j]
        pts = np.union1d(grid, r[(r > grid[0]) & (r < grid[-1])])
        vals = np.abs(np.asarray(path(pts, 1), dtype=float).reshape(pts.size, -1)[:, j])
        start = np.searchsorted(pts, grid[:-1])
        end = np.searchsorted(pts, grid[1:])
        out[:, j] = np.maximum(np.maximum.reduceat(vals, start), vals[end])
    return out
