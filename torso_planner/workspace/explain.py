"""Why one point is (in)valid: the binding constraint in natural units (deg, N m, m)."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from torso_planner.errors import InvalidInputError
from torso_planner.validate import as_points


@dataclass(frozen=True)
class Verdict:
    """Why one point is (in)valid: the binding constraint and its amount, in natural units.

    Attributes:
        valid: ``Workspace.valid`` of the point.
        constraint: the binding constraint's name (``Workspace.names``).
        clearance_m: its ``constraint_table`` value [m] (the row minimum).
        message: e.g. "tau2 = -302.6 N m below -220.0 N m (limit -230 N m) at F = 862 N ...".
    """

    valid: bool
    constraint: str
    clearance_m: float
    message: str


def explain(ws, point) -> Verdict:
    """The Verdict of one TCP point (2,) [m] in Workspace ``ws``; the binding constraint writes the message."""
    arr, single = as_points(point)
    if not single:
        raise InvalidInputError("point", f"expected one (x, z) point, got shape {arr.shape}")
    p = arr[0]
    ok = ws.valid(p)
    table = ws.constraint_table(arr)[0]
    k = int(np.argmin(table))
    name = ws.names[k]
    q, reach = ws.torso.ik(p)
    if not reach:
        msg = f"TCP ({p[0]:.3f}, {p[1]:.3f}) m is out of reach (|p| = {np.hypot(*p):.3f} m)"
        return Verdict(False, name, float(table[k]), msg)
    tau = ws.torques(p)
    load_txt = ws.load.describe()
    if name in ws.tau2.names:
        msg = ws.tau2.message(name, float(tau[0]), float(np.hypot(*p)), load_txt)
    elif name in ws.tau3.names:
        msg = ws.tau3.message(name, float(tau[1]), load_txt)
    elif ws.q3_min is not None and name in ws.q3_min.names:
        msg = ws.q3_min.message(q)
    else:
        msg = ws.kinematic.message(name, float(table[k]), q)
    return Verdict(bool(ok), name, float(table[k]), msg)
