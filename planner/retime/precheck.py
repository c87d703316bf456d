"""Before TOPP-RA: where along the path do the static torques already leave the limits?"""
from __future__ import annotations

import numpy as np

from .inputs import fmt_s


def static_precheck(grid, tau_static, shrunk, backoff):
    """First (by s) stretch of the grid where a static torque leaves the shrunk limits, or None."""
    first = None
    for j in range(2):
        t = tau_static[:, j]
        for side, bad in (("below", t < shrunk[j, 0]), ("above", t > shrunk[j, 1])):
            if not bad.any():
                continue
            i0 = int(np.flatnonzero(bad)[0])
            i1 = i0
            while i1 + 1 < bad.size and bad[i1 + 1]:
                i1 += 1
            k = i0 + int(np.argmax(np.abs(t[i0:i1 + 1])))
            if first is None or i0 < first[0]:
                first = (i0, i1, k, j, side)
    if first is None:
        return None
    i0, i1, k, j, side = first
    lim = shrunk[j, 0] if side == "below" else shrunk[j, 1]
    orig = lim - backoff if side == "below" else lim + backoff
    extra = f" ({orig:.1f} N m limit with a {backoff:g} N m backoff)" if backoff else ""
    reason = (f"static tau{j + 2} = {tau_static[k, j]:.1f} N m {side} {lim:.1f} N m{extra} "
              f"at s in [{fmt_s(grid[i0])}, {fmt_s(grid[i1])}]")
    return reason, float(grid[k])
