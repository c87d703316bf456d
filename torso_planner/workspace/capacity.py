"""Payload capacity of a TCP point: the largest payload the torques allow there (closed form).

For the lift load case (upper body + payload, straight down) the load is F = M g (0, -1) with
M = m_upper_body + m, and the static torques are tau_i = -J^T F = M g J_z,i (eq. 5; J_z,2 = -x,
J_z,3 = -l3 sin(q2 + q3)). With the margins (docs/model.md §2) the torques must stay in
[lo_i + t_m + |J_i| rho, hi_i - t_m - |J_i| rho] with rho = M a_m + f_m, so each torque bound is
affine in M:

    M (g J_z,i + a_m |J_i|) <= hi_i - t_m - f_m |J_i|,    M (g J_z,i - a_m |J_i|) >= lo_i + t_m + f_m |J_i|

and the valid payloads at a point form an interval in M, solved exactly here. Kinematic validity
(Table I/II, the clearance and q3 margins) does not depend on the payload and is not part of this
function: combine it with ``Workspace.valid`` of any load case (the kinematic constraints are the
same). Tested against ``Workspace.valid`` at the capacity +- a small step.
"""
from __future__ import annotations

import numpy as np

from torso_planner.validate import as_points
from torso_planner.model.margins import Margins
from torso_planner.model.torso import GRAVITY_M_S2, Torso
from torso_planner.workspace import compiled


def payload_capacity_kg(torso: Torso, margins: Margins, tau_limits_nm, points) -> np.ndarray | float:
    """Largest payload [kg] for which the torque constraints of the lift load case hold at each point.

    Args:
        torso: the model (link lengths, upper-body mass).
        margins: the safety margins (their torque part: accel, force and torque margins).
        tau_limits_nm: ((tau2_lo, tau2_hi), (tau3_lo, tau3_hi)) [N m].
        points: (2,) or (N, 2) TCP (x, z) [m].
    Returns:
        (N,) or scalar [kg]: ``inf`` where no payload breaks a torque limit, ``-inf`` where even the
        upper body alone (payload 0) does, or where the point is out of reach.
    """
    arr, single = as_points(points)
    lim = np.asarray(tau_limits_nm, dtype=float)
    q, reach = torso.ik(arr)
    j = torso.jacobian(np.nan_to_num(q))                      # (N, 2, 2): rows x, z; columns q2, q3
    g, a, f, tm = GRAVITY_M_S2, margins.accel_margin_m_s2, margins.force_margin_n, margins.tau_margin_nm
    fns = compiled.active()
    if fns is not None:                                       # the loop below, point by point, compiled
        cap = np.empty(arr.shape[0])
        fns["capacity"](np.ascontiguousarray(j), np.ascontiguousarray(reach),
                        np.array([g, a, f, tm, torso.upper_body_mass_kg, *lim.ravel()]), cap)
        return float(cap[0]) if single else cap
    jz = j[:, 1, :]                                           # (N, 2)
    jn = np.linalg.norm(j, axis=1)                            # (N, 2): |J_2| = |p|, |J_3| = l3
    m_lo = np.full(arr.shape[0], -np.inf)                     # bounds on M = upper body + payload
    m_hi = np.full(arr.shape[0], np.inf)
    ok = reach.copy()
    for i in range(2):
        # A M <= B  and  C M >= D
        for coef, rhs, upper in ((g * jz[:, i] + a * jn[:, i], lim[i, 1] - tm - f * jn[:, i], True),
                                 (g * jz[:, i] - a * jn[:, i], lim[i, 0] + tm + f * jn[:, i], False)):
            with np.errstate(divide="ignore", invalid="ignore"):
                bound = rhs / coef
            if upper:        # coef M <= rhs
                m_hi = np.where(coef > 0, np.minimum(m_hi, bound), m_hi)
                m_lo = np.where(coef < 0, np.maximum(m_lo, bound), m_lo)
                ok &= ~((coef == 0) & (rhs < 0))
            else:            # coef M >= rhs
                m_lo = np.where(coef > 0, np.maximum(m_lo, bound), m_lo)
                m_hi = np.where(coef < 0, np.minimum(m_hi, bound), m_hi)
                ok &= ~((coef == 0) & (rhs > 0))
    ub = torso.upper_body_mass_kg
    ok &= (m_hi >= ub) & (m_lo <= m_hi) & (m_lo <= ub)        # payload 0 must be valid (monotone from there)
    cap = np.where(ok, m_hi - ub, -np.inf)
    return float(cap[0]) if single else cap
