"""The compiled (numba) cost of one straight edge under the duration estimate, and its admissible heuristic.

The rules are those of ``torso_planner.plan.objectives`` (its module docstring: the three local limits,
the braking length, the quadrature and the heuristic); ``DurationModel.params`` builds the parameter
vector, ``DurationModel.pace`` / ``motion_cost_batch`` are the numpy reference.
"""
from __future__ import annotations

import math

try:
    import numba
    _jit = numba.njit(cache=True, nogil=True, fastmath=False)
except ImportError:             # pragma: no cover - numba is a dependency
    def _jit(f):
        return f

ELL_FLOOR_M = 1e-300
"""Smallest braking length [m] (no division by zero)."""
HEURISTIC_SCALE = 0.999
"""The heuristic is scaled by this so that it stays below the *computed* cost too (the quadrature
error is below 1e-3 relative; measured about 1e-4 against scipy's quad in the tests)."""
T_EPS = 1e-7
"""The quadrature's end nodes sit this far inside (0, 1) in t (the integrand's limit there is finite)."""

# parameter vector of the kernel (float64 (17,)):
#  0 l2, 1 l3 [m]; 2 mass [kg]; 3 F_x, 4 F_z load force [N]; 5 tau2_lo, 6 tau2_hi, 7 tau3_lo, 8 tau3_hi
#  (shrunk by back-off and margin) [N m]; 9 force margin [N]; 10-12 speed limits [rad/s]; 13 L [m];
#  14 quadrature step [m]; 15 headroom floor [N m]; 16 sin q3 floor; 17 1.0 when the phase's ends are
#  known (the braking length is the distance to the nearer one) else 0.0; 18-19 start (x, z), 20-21 goal (x, z) [m];
#  22 vertex cost [s] added to every edge of positive length
NPARAMS = 23
"""Length of the kernel's parameter vector (layout above)."""


@_jit
def _ik(x, z, l2, l3):
    c3 = (x * x + z * z - l2 * l2 - l3 * l3) / (2.0 * l2 * l3)
    c3 = min(1.0, max(-1.0, c3))
    q3 = math.acos(c3)
    q2 = math.atan2(x, z) - math.atan2(l3 * math.sin(q3), l2 + l3 * math.cos(q3))
    return q2, q3


@_jit
def _pace_parts(q1, x, z, d0, d1, d2, p):
    """(1 / udot_max from terms 1 and 3, a_max of term 2 [m/s^2]) at one point of an edge."""
    l2, l3, m = p[0], p[1], p[2]
    q2, q3 = _ik(x, z, l2, l3)
    c2, s2, c23, s23 = math.cos(q2), math.sin(q2), math.cos(q2 + q3), math.sin(q2 + q3)
    j00, j01 = l2 * c2 + l3 * c23, l3 * c23
    j10, j11 = -l2 * s2 - l3 * s23, -l3 * s23
    det = -l2 * l3 * max(math.sin(q3), p[16])
    dq2 = (j11 * d1 - j01 * d2) / det
    dq3 = (-j10 * d1 + j00 * d2) / det
    pace = max(abs(d0) / p[10], abs(dq2) / p[11], abs(dq3) / p[12])
    # static torques, disturbance shift and headrooms (both signs) of motors 2 and 3
    t2 = -(j00 * p[3] + j10 * p[4])
    t3 = -(j01 * p[3] + j11 * p[4])
    n2 = math.sqrt(j00 * j00 + j10 * j10) * p[9]
    n3 = math.sqrt(j01 * j01 + j11 * j11) * p[9]
    hp2 = max(p[6] - n2 - t2, p[15])
    hm2 = max(t2 - p[5] - n2, p[15])
    hp3 = max(p[8] - n3 - t3, p[15])
    hm3 = max(t3 - p[7] - n3, p[15])
    dp = math.sqrt(d1 * d1 + d2 * d2)
    a_max = math.inf
    if dp > 0.0:
        c2_ = abs(j00 * d1 + j10 * d2) / dp
        c3_ = abs(j01 * d1 + j11 * d2) / dp
        if c2_ > 0.0:
            a_max = min(a_max, min(hp2, hm2) / (m * c2_))
        if c3_ > 0.0:
            a_max = min(a_max, min(hp3, hm3) / (m * c3_))
    if d0 != 0.0:
        k = m * x * d0 * d0
        e2 = -k * j00
        e3 = -k * j01
        r = 0.0
        if e2 != 0.0:
            r = max(r, abs(e2) / (hp2 if e2 > 0.0 else hm2))
        if e3 != 0.0:
            r = max(r, abs(e3) / (hp3 if e3 > 0.0 else hm3))
        pace = max(pace, math.sqrt(r))
    return pace, a_max


@_jit
def _stop_length(a1, a2, u, d1, d2, p):
    """Braking length of term 2 at the TCP (a1 + u d1, a2 + u d2) [m]: the distance to the phase's
    nearer end, or L. The offsets from the ends are formed before adding u d, so that an edge that
    starts (or ends) at an end gets u |d| without cancellation."""
    if p[17] > 0.0:
        e1 = math.hypot((a1 - p[18]) + u * d1, (a2 - p[19]) + u * d2)
        e2 = math.hypot((a1 - p[20]) + u * d1, (a2 - p[21]) + u * d2)
        return min(e1, e2)
    return p[13]


@_jit
def edge_cost(a0, a1, a2, b0, b1, b2, p):
    """Cost [s] of the straight edge a -> b (module docstring): composite Simpson in t over
    u = (1 - cos(pi t)) / 2, which keeps the integrand finite where the braking length vanishes
    (at the phase's start and goal)."""
    d0, d1, d2 = b0 - a0, b1 - a1, b2 - a2
    dp = math.sqrt(d1 * d1 + d2 * d2)
    metric = max(dp, (p[0] + p[1]) * abs(d0))
    if metric <= 0.0:
        return 0.0
    n = 2 * max(2, int(math.ceil(metric / (2.0 * p[14]))))
    h = 1.0 / n
    acc = 0.0
    for k in range(n + 1):
        t = min(max(k * h, T_EPS), 1.0 - T_EPS)
        u = 0.5 * (1.0 - math.cos(math.pi * t))
        du = 0.5 * math.pi * math.sin(math.pi * t)
        x, z = a1 + u * d1, a2 + u * d2
        pace, a_max = _pace_parts(a0 + u * d0, x, z, d0, d1, d2, p)
        if dp > 0.0 and a_max < math.inf:
            ell = max(_stop_length(a1, a2, u, d1, d2, p), ELL_FLOOR_M)
            pace = max(pace, dp / math.sqrt(2.0 * a_max * ell))
        w = 1.0 if (k == 0 or k == n) else (4.0 if k % 2 == 1 else 2.0)
        acc += w * pace * du
    return acc * h / 3.0 + p[22]


@_jit
def edge_heuristic(a0, a1, a2, b0, b1, b2, p):
    """max_i |dq_i| / v_i between the IK of the two states [s] (a lower bound on every path's cost)."""
    qa2, qa3 = _ik(a1, a2, p[0], p[1])
    qb2, qb3 = _ik(b1, b2, p[0], p[1])
    return HEURISTIC_SCALE * max(abs(b0 - a0) / p[10], abs(qb2 - qa2) / p[11], abs(qb3 - qa3) / p[12])

