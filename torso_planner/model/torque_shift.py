"""The worst-case torque shift of a bounded TCP force plus a torque headroom, and how fast it can change.

An external force f at the TCP adds (J^T f)_i to motor i (i = 2, 3; J the TCP Jacobian of (q2, q3)),
so over every |f| <= f_max the torque moves by at most |J_i| f_max, the column norm of J times the
force bound (the worst case of a linear function over a disc, no sampling). With a headroom h kept
free for the feedback controller, each motor's limits shrink to [lo_i + d_i, hi_i - d_i] with

    d_i(q) = h + f_max |J_i(q)|,    |J_2| = |p| (column 1 of J is (z, -x)),  |J_3| = l3.

This is the one evaluation of that rule: the robust retiming (``torso_planner.retime.robust``), the
bound between the samples (``torso_planner.verify.between``) and the numpy reference of the planner's
duration estimate (``torso_planner.plan.objectives``; its compiled kernel repeats the two operations
per point) call it. The workspace's load disc (``Margins.force_radius_n``) is the same rule with the
disc radius rho for f_max, folded into its sign tests.
"""
from __future__ import annotations

import numpy as np

from torso_planner.validate import as_points


def jacobian_norms_m(torso, q23) -> np.ndarray:
    """|J_2|, |J_3| [m] of ``torso.jacobian``: (N, 2) joint angles (q2, q3) [rad] -> (N, 2); (2,) -> (1, 2)."""
    q, _ = as_points(np.asarray(q23, dtype=float).reshape(-1, 2), "q")     # NaN, inf: InvalidInputError
    q2, q23 = q[:, 0], q[:, 0] + q[:, 1]
    c23, s23 = np.cos(q23), np.sin(q23)
    l2, l3 = torso.l2_m, torso.l3_m
    x2, z2 = l2 * np.cos(q2) + l3 * c23, -l2 * np.sin(q2) - l3 * s23      # the columns of torso.jacobian:
    x3, z3 = l3 * c23, -l3 * s23                                          # dp/dq2, dp/dq3 (its arithmetic)
    out = np.empty((q.shape[0], 2))
    np.sqrt(x2 * x2 + z2 * z2, out=out[:, 0])
    np.sqrt(x3 * x3 + z3 * z3, out=out[:, 1])
    return out


def torque_shift_nm(jacobian_norms, force_margin_n: float, headroom_nm: float = 0.0):
    """d_i = headroom_nm + force_margin_n |J_i| [N m] (module docstring), shape preserving.

    Args:
        jacobian_norms: |J_i| [m] (N m per N of TCP force): an (N, 2) array of (|J_2|, |J_3|) per
            state, or any array or plain float (the same operations apply elementwise).
        force_margin_n: bound on the external force at the TCP [N], >= 0.
        headroom_nm: torque kept free on every motor limit [N m], >= 0.
    Returns:
        The shift of the same shape [N m], to subtract from hi_i and add to lo_i.
    """
    return headroom_nm + force_margin_n * jacobian_norms


def torque_shift_rate_nm_s(torso, force_margin_n: float) -> np.ndarray:
    """(2,) bound on |d d_i / dt| [N m/s] over every motion within ``torso.speed_limits_rad_s``.

    |J_2| = |p| changes at most at the TCP speed, |p'| <= (l2 + l3) v2 + l3 v3 (v2, v3 the q2, q3
    speed limits [rad/s]); |J_3| = l3 is constant; the headroom is constant.
    """
    vmax = np.asarray(torso.speed_limits_rad_s, dtype=float)
    v_tcp = (torso.l2_m + torso.l3_m) * vmax[1] + torso.l3_m * vmax[2]          # [m/s]
    return np.array([force_margin_n * v_tcp, 0.0])


__all__ = ["jacobian_norms_m", "torque_shift_nm", "torque_shift_rate_nm_s"]
