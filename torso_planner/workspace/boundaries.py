"""The analytic workspace boundaries of the paper as geometric primitives.

* ``kinematic_arcs``: the six arcs of Table II (joint limits through the tendon coupling),
  clipped to the span that actually bounds the workspace.
* ``tau2_lines``: the belt of eq. (8), tau2 / F_load = -x sin(alpha) - z cos(alpha).
* ``tau3_semicircles``: the semicircles of eq. (9)-(15) / Table III (radius l2, centres
  l3 u(alpha +- arccos(-tau3_lim / (F_load l3)))), present only where eq. (10) holds.

All take explicit torque limits so that margins can shift them (see ``workspace.py``).
"""
from __future__ import annotations

import math

from torso_planner.workspace.geometry import Arc, Line
from torso_planner.model.load import Load
from torso_planner.model.torso import Torso


def _deg(v: float) -> str:
    return f"{math.degrees(v):.4g}deg"


def kinematic_arcs(torso: Torso) -> tuple[Arc, ...]:
    """The six boundary arcs of Table II, numbered as in the paper (Fig. 3).

    1: q2 = q2_min, 2: q3 = q3_max, 3: q2 + q3 = max, 4: q2 = q2_max, 5: q3 = q3_min, 6: q2 + q3 = min.
    An arc whose joint-space edge is empty for unusual limits is left out.
    """
    l2, l3 = torso.l2_m, torso.l3_m
    (a0, a1), (b0, b1), (s0, s1) = torso.q2_range_rad, torso.q3_range_rad, torso.q23_range_rad
    arcs: list[Arc] = []

    def q2_edge(num, a, valid_inside):
        lo, hi = max(b0, s0 - a), min(b1, s1 - a)          # q3 range along q2 = a
        if hi > lo:
            arcs.append(Arc(f"arc{num} q2={_deg(a)}", (l2 * math.sin(a), l2 * math.cos(a)), l3,
                            a + lo, a + hi, valid_inside))

    def q3_edge(num, b, valid_inside):
        lo, hi = max(a0, s0 - b), min(a1, s1 - b)          # q2 range along q3 = b
        beta = math.atan2(l3 * math.sin(b), l2 + l3 * math.cos(b))
        if hi > lo:
            arcs.append(Arc(f"arc{num} q3={_deg(b)}", (0.0, 0.0), float(torso.radius_at_q3(b)),
                            lo + beta, hi + beta, valid_inside))

    def q23_edge(num, s, valid_inside):
        lo, hi = max(a0, s - b1), min(a1, s - b0)          # q2 range along q2 + q3 = s
        if hi > lo:
            arcs.append(Arc(f"arc{num} q2+q3={_deg(s)}", (l3 * math.sin(s), l3 * math.cos(s)), l2,
                            lo, hi, valid_inside))

    # Valid sides (first-order analysis of eq. 2): raising q2 at fixed q3 moves the TCP out of
    # the circle about the elbow; raising q2 + q3 at fixed q2 moves it into the circle about l3 u(s).
    q2_edge(1, a0, valid_inside=False)
    q3_edge(2, b1, valid_inside=False)
    q23_edge(3, s1, valid_inside=False)
    q2_edge(4, a1, valid_inside=True)
    q3_edge(5, b0, valid_inside=True)
    q23_edge(6, s0, valid_inside=True)
    return tuple(arcs)


def tau2_lines(load: Load, tau2_limits_nm: tuple[float, float]) -> tuple[Line, ...]:
    """The tau2 belt (eq. 8): up to two lines. Empty when F_load = 0 (no tau2 from the load)."""
    f = load.force_n
    if f == 0.0:
        return ()
    a = load.alpha_rad
    n = (math.sin(a), math.cos(a))                  # tau2 = -F n . p
    lo, hi = tau2_limits_nm
    return (Line("tau2_min", n, -lo / f),            # tau2 >= lo  <=>  n . p <= -lo / F
            Line("tau2_max", (-n[0], -n[1]), hi / f))  # tau2 <= hi  <=>  -n . p <= hi / F


def tau3_centres_angles(load: Load, tau3_lim_nm: float, l3_m: float) -> tuple[float, float] | None:
    """Angles alpha -+ arccos(-tau3_lim / (F l3)) of the two centres for one limit (Table III), or None (eq. 10)."""
    f = load.force_n
    if f == 0.0:
        return None
    k = -tau3_lim_nm / (f * l3_m)
    if not -1.0 <= k <= 1.0:
        return None
    w = math.acos(k)
    return load.alpha_rad - w, load.alpha_rad + w


def tau3_semicircles(torso: Torso, load: Load, tau3_limits_nm: tuple[float, float]) -> tuple[Arc, ...]:
    """The tau3 semicircles (eq. 11-15, Table III): up to four, radius l2, centres l3 u(s).

    tau3 = -F l3 cos(q2 + q3 - alpha) (eq. 5). For tau3_min the invalid set is the wedge
    |q2 + q3 - alpha| < arccos(-tau3_min / (F l3)); for tau3_max the valid set is the wedge
    |q2 + q3 - alpha| <= arccos(-tau3_max / (F l3)). Each semicircle is the locus q2 + q3 = s for
    q3 in [0, pi], i.e. circle angles q2 in [s - pi, s].
    """
    l2, l3 = torso.l2_m, torso.l3_m
    lo, hi = tau3_limits_nm
    out = []
    for label, lim, inside_plus in (("tau3_min", lo, True), ("tau3_max", hi, False)):
        angles = tau3_centres_angles(load, lim, l3)
        if angles is None:
            continue
        for s, inside, tag in ((angles[1], inside_plus, "+"), (angles[0], not inside_plus, "-")):
            out.append(Arc(f"{label}{tag}", (l3 * math.sin(s), l3 * math.cos(s)), l2, s - math.pi, s, inside))
    return tuple(out)
