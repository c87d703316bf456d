"""TOPP-RA constraints of the coupled torso: batched motor torques (Pinocchio) and joint speeds."""
from __future__ import annotations

import numpy as np
import toppra.constraint as ta_constraint
from toppra.constants import INFTY
from toppra.constraint.linear_constraint import canlinear_colloc_to_interpolate

from feasibility.dynamics import TorsoDynamics

from .lumped import LumpedTorques


class BatchedTorqueConstraint(ta_constraint.LinearConstraint):
    """tau_lo + d(q) <= tau_j <= tau_hi - d(q) for the joints ``rows`` (default q2, q3), for every
    dynamics model given, Interpolation scheme.

    ``dynamics``: one model or a sequence (e.g. the two ends of a payload interval: torques are
    affine in the payload, so the ends cover the interval). ``shift_nm``: optional callable
    (N, 3) joint positions -> (N, len(rows)) non-negative, position-dependent shrink of the limits
    [N m] (e.g. headroom + |J_i(q)| f_ext). For each model, a, b, c come from the torques over
    3(N+1) states: c = ID(q, 0, 0), a = ID(q, 0, q') - c, b = ID(q, q', q'') - c; the shrink enters
    as two rows per torque, tau + d <= hi and tau - d >= lo. For ``TorsoDynamics`` models (the
    lumped-mass torso) ID is the closed form of ``planner.retime.lumped`` (equal to Pinocchio to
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
        n = gridpoints.shape[0]
        p = path(gridpoints)
        ps = path(gridpoints, 1)
        pss = path(gridpoints, 2)
        z = np.zeros_like(p)
        d = None if self.shift_nm is None else np.asarray(self.shift_nm(p), dtype=float)
        qs, qds, qdds = np.concatenate([p, p, p]), np.concatenate([z, z, ps]), np.concatenate([z, ps, pss])
        a_all, b_all, c_all = [], [], []
        lumped = self._lumped()
        per_kg = None if lumped is None else lumped.per_kg(qs, qds, qdds)
        for model in self.models:
            if per_kg is not None:          # closed form, exact for the lumped-mass torso (tau2, tau3 ~ M)
                tau = per_kg * float(model.total_mass_kg)
            else:
                tau = model.inverse_dynamics(qs, qds, qdds)[:, self.rows]
            c = tau[:n]
            a = tau[n:2 * n] - c
            b = tau[2 * n:] - c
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
    ``JointVelocityConstraint`` computes, in numpy and without its per-instance string formatting)."""

    def __init__(self, vmax_rad_s):
        super().__init__()
        self.vmax = np.asarray(vmax_rad_s, dtype=float)
        self.dof = self.vmax.size

    def compute_constraint_params(self, path, gridpoints):
        qs = path(gridpoints, 1)
        with np.errstate(divide="ignore"):
            ratio = np.where(np.abs(qs) > 0.0, (self.vmax / np.abs(qs)) ** 2, np.inf)
        xbound = np.zeros((gridpoints.shape[0], 2))
        xbound[:, 1] = np.minimum(ratio.min(axis=1), INFTY)
        return None, None, None, None, None, None, xbound
