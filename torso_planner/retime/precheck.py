"""Before TOPP-RA: where along the path do the static torques already leave the limits?"""
from __future__ import annotations

import numpy as np

from torso_planner.retime.inputs import fmt_s


def static_precheck(grid, tau_static, shrunk, backoff, tau_static_hi=None):
    """First (by s) stretch of the grid where a static torque leaves the shrunk limits, or None.

    ``tau_static``: (N, 2) static (tau2, tau3) [N m]; with ``tau_static_hi`` given, ``tau_static`` is
    the lower envelope (checked against the lower limits) and ``tau_static_hi`` the upper one.
    """
    first = None
    upper = tau_static if tau_static_hi is None else tau_static_hi
    for j in range(2):
        for side, t, bad in (("below", tau_static[:, j], tau_static[:, j] < shrunk[j, 0]),
                             ("above", upper[:, j], upper[:, j] > shrunk[j, 1])):
            if not bad.any():
                continue
            i0 = int(np.flatnonzero(bad)[0])
            i1 = i0
            while i1 + 1 < bad.size and bad[i1 + 1]:
                i1 += 1
            k = i0 + int(np.argmax(np.abs(t[i0:i1 + 1])))
            if first is None or i0 < first[0]:
                first = (i0, i1, k, j, side, t[k])
    if first is None:
        return None
    i0, i1, k, j, side, value = first
    lim = shrunk[j, 0] if side == "below" else shrunk[j, 1]
    orig = lim - backoff if side == "below" else lim + backoff
    extra = f" ({orig:.1f} N m limit with a {backoff:g} N m backoff)" if backoff else ""
    reason = (f"static tau{j + 2} = {value:.1f} N m {side} {lim:.1f} N m{extra} "
              f"at s in [{fmt_s(grid[i0])}, {fmt_s(grid[i1])}]")
    return reason, float(grid[k])
