"""Joint-space ground truth of the valid set: IK + Table I + eq. (5), with the torque margins.

An implementation independent of ``workspace.py`` (trigonometric IK and joint-space limits
instead of the Cartesian sign tests), used as the oracle in tests and as the baseline of the
feasibility benchmark. It ignores ``Margins.clearance_margin_m`` (a Cartesian notion).
"""
from __future__ import annotations

import numpy as np

from torso_planner.validate import as_points
from torso_planner.model.load import Load
from torso_planner.model.margins import Margins
from torso_planner.model.torso import Torso


def joint_space_valid(torso: Torso, load: Load, tau_limits_nm, margins: Margins, points) -> np.ndarray:
    """(N, 2) TCP points [m] -> (N,) bool: reachable, Table I (q3 >= q3_min), robust torque limits.

    Torques tau = -J(q)^T F (eq. 5); the worst case over the load disc of radius rho shifts tau_i
    by |J_i| rho (J_i the i-th column of J).
    """
    arr, single = as_points(points)
    q, reach = torso.ik(arr)
    ok = reach & torso.within_joint_limits(np.where(reach[:, None], q, 0.0), q3_min_rad=margins.q3_min_rad)
    j = torso.jacobian(np.nan_to_num(q))
    tau = -np.einsum("nij,i->nj", j, load.force_vector)
    rho = margins.force_radius_n(load)
    jn = np.linalg.norm(j, axis=1)                      # (N, 2) column norms
    tm = margins.tau_margin_nm
    for i, (lo, hi) in enumerate(tau_limits_nm):
        ok &= (tau[:, i] - rho * jn[:, i] >= lo + tm) & (tau[:, i] + rho * jn[:, i] <= hi - tm)
    return bool(ok[0]) if single else ok
