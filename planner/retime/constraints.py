"""TOPP-RA constraints of the coupled torso: batched motor torques (Pinocchio) and joint speeds."""
from __future__ import annotations

import numpy as np
import toppra.constraint as ta_constraint
from toppra.constants import INFTY
from toppra.constraint.linear_constraint import canlinear_colloc_to_interpolate


class BatchedTorqueConstraint(ta_constraint.LinearConstraint):
    """tau_lo <= tau_j <= tau_hi for the joints ``rows`` (default q2, q3), Interpolation scheme.

    a, b, c come from one batched call ``dynamics.inverse_dynamics`` over 3(N+1) states:
    c = ID(q, 0, 0), a = ID(q, 0, q') - c, b = ID(q, q', q'') - c.
    """

    def __init__(self, dynamics, tau_limits_nm, rows=(1, 2)):
        super().__init__()
        self.dynamics = dynamics
        self.rows = tuple(rows)
        lim = np.asarray(tau_limits_nm, dtype=float)
        k = len(self.rows)
        self.identical = True
        self.set_discretization_type(ta_constraint.DiscretizationType.Interpolation)
        self.dof = 3
        self._F = np.vstack([np.eye(k), -np.eye(k)])
        self._g = np.concatenate([lim[:, 1], -lim[:, 0]])

    def compute_constraint_params(self, path, gridpoints):
        n = gridpoints.shape[0]
        p = path(gridpoints)
        ps = path(gridpoints, 1)
        pss = path(gridpoints, 2)
        z = np.zeros_like(p)
        tau = self.dynamics.inverse_dynamics(np.concatenate([p, p, p]), np.concatenate([z, z, ps]),
                                             np.concatenate([z, ps, pss]))[:, self.rows]
        c = tau[:n]
        a = tau[n:2 * n] - c
        b = tau[2 * n:] - c
        return canlinear_colloc_to_interpolate(a, b, c, self._F, self._g, None, None, gridpoints, identical=True)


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
