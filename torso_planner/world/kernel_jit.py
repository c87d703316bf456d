"""Compiled (numba) per-state clearance: the formulas of ``torso_planner.world.distance`` for one state at a time.

The code of ``torso_planner.world.kernel``, which is the name to use: that module imports this one
(and numba, about 0.3 s) on the first use of a kernel, so importing a module that may need the
kernels costs nothing until a scene is checked.

This is the backend of the OMPL validity callback and of the certified edge check: one call does
the kinematics, places the four robot solids and takes the minimum clearance over all obstacles
and, with the payload held, over the payload-self pairs (payload box to the l2 and l3 capsules and
to the chest block, each counted as its distance less the self margin, docs/scenes.md §2), with no
numpy temporaries. ``torso_planner.world.distance`` (numpy, batch) is the reference it is tested against,
coal the independent check.

Parameter vector ``params`` (26,), built by ``RobotCollisionModel.kernel_params``:
 0 hip height, 1 l2, 2 l3, 3 r2, 4 r3 [m]; 5 chest forward, 6 chest up, 7-9 chest half sizes
 (forward, lateral, up); 10 payload forward, 11 payload up, 12-14 payload half sizes [m];
 15 held (1.0) or not (0.0); 16 blended hold (1.0, ``torso_planner.world.payload``) or fixed (0.0); 17-18 the
 blend's second offset (forward, up); 19-21 its first state (q1, x, z); 22-24 its progress
 direction w; 25 the self margin [m] (``RobotCollisionModel.self_margin_m``).
Obstacles: ``boxes`` (M, 8) and ``cylinders`` (K, 5) as packed by ``torso_planner.world.obstacles``; the floor is
obstacle index M + K. Returns (clearance [m], part index 0-3, obstacle index); a payload-self pair
is part 3 (payload) with "obstacle" index M + K + 1 + k, k = 0 (link l2), 1 (link l3), 2 (chest)
(``RobotParts.SELF_PAIRS``).

The distance primitives (segment or prism to box or cylinder) are ``torso_planner.world.kernel_shapes``.

numba compiles on first use (a few seconds) and caches the machine code in ``__pycache__``. The
entry points' machine code includes the primitives', so their cache is keyed by the content of both
files (``torso_planner.numba_cache``): editing either recompiles them.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from torso_planner.numba_cache import key_cache
from torso_planner.world import kernel_shapes
from torso_planner.world.kernel_shapes import prism_box, prism_cyl, seg_aabb, seg_box, seg_cyl

try:
    import numba      # a dependency; without it the kernels run as plain Python
    _jit = numba.njit(cache=key_cache(numba, __name__, [Path(__file__), Path(kernel_shapes.__file__)]),
                      nogil=True, fastmath=False)
except ImportError:             # pragma: no cover - numba is a dependency
    numba = None

    def _jit(f):
        return f


@_jit
def _tcp_ik(x, z, l2, l3):
    """(ok, q2, elbow x, elbow z relative to the hip) on the branch q3 >= 0."""
    r2 = x * x + z * z
    c3 = (r2 - l2 * l2 - l3 * l3) / (2.0 * l2 * l3)
    if c3 > 1.0 or c3 < -1.0 or r2 <= 0.0:
        return False, 0.0, 0.0, 0.0
    q3 = math.acos(c3)
    q2 = math.atan2(x, z) - math.atan2(l3 * math.sin(q3), l2 + l3 * math.cos(q3))
    return True, q2, l2 * math.sin(q2), l2 * math.cos(q2)


@_jit
def clearance_joint(q1, q2, q3, params, boxes, cyls):
    """Minimum clearance over the robot's solids and all obstacles at joint state (q1, q2, q3) [rad].

    Returns (clearance [m], part index, obstacle index).
    """
    hh, l2, l3 = params[0], params[1], params[2]
    c1, s1 = math.cos(q1), math.sin(q1)
    ex = l2 * math.sin(q2)
    ez = hh + l2 * math.cos(q2)
    tx = ex + l3 * math.sin(q2 + q3)
    tz = ez + l3 * math.cos(q2 + q3)
    return _clearance(q1, c1, s1, ex, ez, tx, tz, params, boxes, cyls)


@_jit
def clearance_tcp(q1, x, z, params, boxes, cyls):
    """As ``clearance_joint`` for a TCP state (q1 [rad], x, z [m] from the hip axis); IK on q3 >= 0.

    Returns (-inf, -1, -1) when (x, z) is out of the links' reach.
    """
    hh = params[0]
    ok, q2, ex, ez = _tcp_ik(x, z, params[1], params[2])
    if not ok:
        return -math.inf, -1, -1
    return _clearance(q1, math.cos(q1), math.sin(q1), ex, hh + ez, x, hh + z, params, boxes, cyls)


@_jit
def part_clearances_tcp(q1, x, z, params, boxes, cyls):
    """Per-part minimum clearance (l2, l3, chest, payload, payload-links, payload-chest) at a TCP
    state [m]: the four parts to the obstacles, then the payload-self pairs (to the nearer link
    capsule, to the chest block; less the self margin); payload entries +inf when not held; all
    -inf when (x, z) is out of reach. (The certified edge check weighs them by speed bounds.)"""
    hh = params[0]
    ok, q2, ex, ez = _tcp_ik(x, z, params[1], params[2])
    if not ok:
        return -math.inf, -math.inf, -math.inf, -math.inf, -math.inf, -math.inf
    return _parts(q1, ex, hh + ez, x, hh + z, params, boxes, cyls)


@_jit
def _parts(q1, ex, ez, tx, tz, params, boxes, cyls):
    c1, s1 = math.cos(q1), math.sin(q1)
    d0 = _part(0, q1, c1, s1, ex, ez, tx, tz, params, boxes, cyls)[0]
    d1 = _part(1, q1, c1, s1, ex, ez, tx, tz, params, boxes, cyls)[0]
    d2 = _part(2, q1, c1, s1, ex, ez, tx, tz, params, boxes, cyls)[0]
    d3, sl, sc = math.inf, math.inf, math.inf
    if params[15] > 0.5:
        d3 = _part(3, q1, c1, s1, ex, ez, tx, tz, params, boxes, cyls)[0]
        a, b, c = _self_pairs(q1, ex, ez, tx, tz, params)
        sl = min(a, b) - params[25]
        sc = c - params[25]
    return d0, d1, d2, d3, sl, sc


@_jit
def _payload_offset(q1, tx, tz, params):
    """(forward, up) of the held payload from the TCP [m]: fixed, or blended by the progress lambda(state)."""
    off_f, off_u = params[10], params[11]
    if params[16] > 0.5:
        lam = ((q1 - params[19]) * params[22] + (tx - params[20]) * params[23]
               + (tz - params[0] - params[21]) * params[24])
        lam = min(max(lam, 0.0), 1.0)
        off_f += lam * (params[17] - off_f)
        off_u += lam * (params[18] - off_u)
    return off_f, off_u


@_jit
def _self_pairs(q1, ex, ez, tx, tz, params):
    """Distances [m] of the held payload box to the l2 capsule, the l3 capsule and the chest block
    (``torso_planner.world.distance.self_table``): in the sagittal plane (forward from the q1 axis, height), where
    payload and chest are axis-aligned boxes (both turn with q1) and the links are segments."""
    off_f, off_u = _payload_offset(q1, tx, tz, params)
    px, pz = tx + off_f, tz + off_u
    hx, hy, hz = params[12], params[13], params[14]
    d2 = seg_aabb(-px, 0.0, params[0] - pz, ex - px, 0.0, ez - pz, hx, hy, hz) - params[3]
    d3 = seg_aabb(ex - px, 0.0, ez - pz, tx - px, 0.0, tz - pz, hx, hy, hz) - params[4]
    gx = max(abs(params[5] - off_f) - (params[7] + hx), 0.0)
    gz = max(abs(params[6] - off_u) - (params[9] + hz), 0.0)
    return d2, d3, math.hypot(gx, gz)


@_jit
def _part(p, q1, c1, s1, ex, ez, tx, tz, params, boxes, cyls):
    """(clearance, obstacle index) of robot part p (0 l2, 1 l3, 2 chest, 3 payload) to all obstacles.

    Sagittal coordinates (forward, z) map to the base frame as (f cos q1, f sin q1, z).
    """
    nb, nc = boxes.shape[0], cyls.shape[0]
    best, obst = math.inf, -1
    if p < 2:
        if p == 0:
            ax, ay, az = 0.0, 0.0, params[0]
            bx, by, bz = ex * c1, ex * s1, ez
        else:
            ax, ay, az = ex * c1, ex * s1, ez
            bx, by, bz = tx * c1, tx * s1, tz
        r = params[3 + p]
        for j in range(nb):
            d = seg_box(ax, ay, az, bx, by, bz, boxes[j]) - r
            if d < best:
                best, obst = d, j
        for k in range(nc):
            d = seg_cyl(ax, ay, az, bx, by, bz, cyls[k]) - r
            if d < best:
                best, obst = d, nb + k
        d = min(az, bz) - r
    else:
        h0 = 7 if p == 2 else 12
        hx, hy, hz = params[h0], params[h0 + 1], params[h0 + 2]
        if p == 2:
            off_f, off_u = params[5], params[6]
        else:                                    # a blended hold: offset by the progress lambda(state)
            off_f, off_u = _payload_offset(q1, tx, tz, params)
        fx = tx + off_f
        cx, cy, cz = fx * c1, fx * s1, tz + off_u
        for j in range(nb):
            d = prism_box(cx, cy, cz, hx, hy, hz, c1, s1, boxes[j])
            if d < best:
                best, obst = d, j
        for k in range(nc):
            d = prism_cyl(cx, cy, cz, hx, hy, hz, c1, s1, cyls[k])
            if d < best:
                best, obst = d, nb + k
        d = max(cz - hz, 0.0)
    if d < best:
        best, obst = d, nb + nc
    return best, obst


@_jit
def _clearance(q1, c1, s1, ex, ez, tx, tz, params, boxes, cyls):
    best, part, obst = math.inf, -1, -1
    nparts = 4 if params[15] > 0.5 else 3
    for p in range(nparts):
        d, o = _part(p, q1, c1, s1, ex, ez, tx, tz, params, boxes, cyls)
        if d < best:
            best, part, obst = d, p, o
    if nparts == 4:
        a, b, c = _self_pairs(q1, ex, ez, tx, tz, params)
        base = boxes.shape[0] + cyls.shape[0] + 1
        m = params[25]
        if a - m < best:
            best, part, obst = a - m, 3, base
        if b - m < best:
            best, part, obst = b - m, 3, base + 1
        if c - m < best:
            best, part, obst = c - m, 3, base + 2
    return best, part, obst


@_jit
def clearance_joint_batch(q, params, boxes, cyls):
    """``clearance_joint`` over (N, 3) joint states -> (N,) clearances [m]."""
    n = q.shape[0]
    out = np.empty(n)
    for i in range(n):
        out[i] = clearance_joint(q[i, 0], q[i, 1], q[i, 2], params, boxes, cyls)[0]
    return out


@_jit
def clearance_tcp_batch(s, params, boxes, cyls):
    """``clearance_tcp`` over (N, 3) TCP states -> (N,) clearances [m] (-inf out of reach)."""
    n = s.shape[0]
    out = np.empty(n)
    for i in range(n):
        out[i] = clearance_tcp(s[i, 0], s[i, 1], s[i, 2], params, boxes, cyls)[0]
    return out


@_jit
def certify_edge(a0, a1, a2, b0, b1, b2, v0, v1, v2, v3, required, min_step, max_evaluations,
                 params, boxes, cyls):
    """Conservative advancement of the TCP edge a -> b (``torso_planner.world.edge_check``) with part speed bounds
    v0..v3 [m per unit t]. Returns (code, evaluations, t, clearance): code 1 certified valid,
    0 a state below ``required`` at t (with its clearance), -1 step below ``min_step``, -2 too many
    evaluations.

    The payload-self pairs get their own bounds (``self_speed_bounds``): the self distances do not
    change with q1 (payload, chest and links all turn with it), so only the motion in the sagittal
    plane counts."""
    lo, hi, n = 0.0, 1.0, 0
    d0, d1, d2 = b0 - a0, b1 - a1, b2 - a2
    vsl, vsc = self_speed_bounds(a0, a1, a2, b0, b1, b2, params)
    while True:
        for side in range(2):
            t = lo if side == 0 else hi
            cl = part_clearances_tcp(a0 + t * d0, a1 + t * d1, a2 + t * d2, params, boxes, cyls)
            n += 1
            cmin = min(min(min(cl[0], cl[1]), min(cl[2], cl[3])), min(cl[4], cl[5]))
            if cmin < required:
                return 0, n, t, cmin
            step = _step(cl, (v0, v1, v2, v3, vsl, vsc), required)
            if step == math.inf:
                return 1, n, t, cmin
            if side == 0:
                lo = t + step
            else:
                hi = t - step
            if lo >= hi:
                return 1, n, t, cmin
            if step < min_step:
                return -1, n, t, cmin
            if n >= max_evaluations:
                return -2, n, t, cmin


@_jit
def _step(c, v, required):
    """Advancement min_k (c_k - required) / v_k over the parts with a speed bound v_k > 0 [unit t or s]:
    ``c``, ``v`` the 6 clearances and bounds (l2, l3, chest, payload, payload-links, payload-chest);
    the payload entries count only when held (c_k < inf). +inf when nothing bounds the step."""
    step = math.inf
    for k in range(6):
        if v[k] > 0.0 and (k < 3 or c[k] < math.inf):
            step = min(step, (c[k] - required) / v[k])
    return step


@_jit
def self_speed_bounds(a0, a1, a2, b0, b1, b2, params):
    """Bounds on how fast the payload-self distances change along the TCP edge a -> b [m per unit t]:
    (payload to the links, payload to the chest); (0, 0) when nothing is held.

    Payload, chest and links all turn with q1, so their mutual distances depend on the sagittal
    configuration only: the q1 rotation does not count. In the sagittal plane a link point moves at
    most |dp| / sin(q3)_min (the elbow; the TCP moves |dp|, ``torso_planner.world.edge_check``), the payload at most
    |dp| plus the blended hold's offset speed |offset_b - offset_a| |(b - a) . w| (``torso_planner.world.payload``);
    the chest translates with the TCP, so relative to it the payload moves by the offset speed
    alone. A distance between two moving solids changes at most by the sum of their speeds."""
    if params[15] <= 0.5:
        return 0.0, 0.0
    off = 0.0
    if params[16] > 0.5:
        delta = math.hypot(params[17] - params[10], params[18] - params[11])
        off = delta * abs((b0 - a0) * params[22] + (b1 - a1) * params[23] + (b2 - a2) * params[24])
    l2, l3 = params[1], params[2]
    dx, dz = b1 - a1, b2 - a2
    dp = math.hypot(dx, dz)
    if dp == 0.0:
        return off, off
    dd = dx * dx + dz * dz
    t = min(max(-(a1 * dx + a2 * dz) / dd, 0.0), 1.0)
    s3 = math.inf
    for r in (math.hypot(a1 + t * dx, a2 + t * dz), max(math.hypot(a1, a2), math.hypot(b1, b2))):
        s3 = min(s3, math.sin(math.acos(min(max((r * r - l2 * l2 - l3 * l3) / (2.0 * l2 * l3), -1.0), 1.0))))
    v_links = math.inf if s3 <= 0.0 else dp / s3
    return v_links + dp + off, off


@_jit
def part_clearances_joint(q1, q2, q3, params, boxes, cyls):
    """Per-part minimum clearance at a joint state [m], as ``part_clearances_tcp`` (l2, l3, chest,
    payload, payload-links, payload-chest; the payload entries +inf when not held)."""
    hh, l2, l3 = params[0], params[1], params[2]
    ex = l2 * math.sin(q2)
    ez = hh + l2 * math.cos(q2)
    tx = ex + l3 * math.sin(q2 + q3)
    tz = ez + l3 * math.cos(q2 + q3)
    return _parts(q1, ex, ez, tx, tz, params, boxes, cyls)


@_jit
def certify_spline(x, c, v, required, min_step, max_evaluations, params, boxes, cyls):
    """Conservative advancement along a piecewise-cubic joint path (``torso_planner.world.spline_check``).

    ``x`` (M,) breakpoints, ``c`` (4, M - 1, 3) coefficients (scipy's PPoly layout: highest power
    first, local variable s - x[i]), ``v`` (M - 1, 4) speed bounds of the parts per unit s on each
    piece. Returns (code, evaluations, s, clearance) with the codes of ``certify_edge``. The
    payload-self pairs step with the sum of the two solids' bounds.
    """
    n = 0
    for i in range(x.shape[0] - 1):
        width = x[i + 1] - x[i]
        lo, hi = 0.0, width
        done = False
        while not done:
            for side in range(2):
                h = lo if side == 0 else hi
                q1 = ((c[0, i, 0] * h + c[1, i, 0]) * h + c[2, i, 0]) * h + c[3, i, 0]
                q2 = ((c[0, i, 1] * h + c[1, i, 1]) * h + c[2, i, 1]) * h + c[3, i, 1]
                q3 = ((c[0, i, 2] * h + c[1, i, 2]) * h + c[2, i, 2]) * h + c[3, i, 2]
                cl = part_clearances_joint(q1, q2, q3, params, boxes, cyls)
                n += 1
                cmin = min(min(min(cl[0], cl[1]), min(cl[2], cl[3])), min(cl[4], cl[5]))
                if cmin < required:
                    return 0, n, x[i] + h, cmin
                # payload-self pairs: both solids move; their speed bounds add (the q1 rotation,
                # common to both, is counted, which is conservative)
                step = _step(cl, (v[i, 0], v[i, 1], v[i, 2], v[i, 3], max(v[i, 0], v[i, 1]) + v[i, 3],
                                 v[i, 2] + v[i, 3]), required)
                if side == 0:
                    lo = h + step
                else:
                    hi = h - step
                if lo >= hi:
                    done = True
                    break
                if step < min_step * max(width, 1e-300):
                    return -1, n, x[i] + h, cmin
                if n >= max_evaluations:
                    return -2, n, x[i] + h, cmin
    return 1, n, x[x.shape[0] - 1], math.inf
