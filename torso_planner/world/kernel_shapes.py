"""Compiled (numba) distance primitives of the clearance kernel: segments and prisms to boxes and cylinders.

The formulas of ``torso_planner.world.distance`` for one pair at a time, without allocation; the
entry points of ``torso_planner.world.kernel`` place the robot's solids and call these. Boxes (8,)
and cylinders (5,) are rows of the arrays packed by ``torso_planner.world.obstacles``.

numba compiles on first use and caches the machine code in ``__pycache__``. The entry points of
``kernel`` hold the code of these primitives; their cache is keyed by this file too
(``torso_planner.numba_cache``), so editing it recompiles them.
"""
from __future__ import annotations

import math

try:
    import numba
    _jit = numba.njit(cache=True, nogil=True, fastmath=False)
except ImportError:             # pragma: no cover - numba is a dependency
    numba = None

    def _jit(f):
        return f

GOLDEN_ITERATIONS = 60
_INVPHI = (math.sqrt(5.0) - 1.0) / 2.0


@_jit
def _g_at(t, ax, ay, az, dx, dy, dz, hx, hy, hz):
    """Half the derivative of the squared point-box distance along the segment at t."""
    u = ax + t * dx
    g = (u - min(max(u, -hx), hx)) * dx
    u = ay + t * dy
    g += (u - min(max(u, -hy), hy)) * dy
    u = az + t * dz
    g += (u - min(max(u, -hz), hz)) * dz
    return g


@_jit
def seg_aabb(ax, ay, az, bx, by, bz, hx, hy, hz):
    """Exact distance of segment a-b to the box [-h, h] (see torso_planner.world.distance).

    The derivative g of the squared distance is nondecreasing and piecewise linear with kinks at
    the (clipped) parameters where a coordinate crosses +-h; its zero lies between the largest
    candidate with g < 0 and the smallest with g >= 0 (adjacent kinks), where g is linear. No
    sorting and no allocation: the 8 candidates are visited in any order.
    """
    dx, dy, dz = bx - ax, by - ay, bz - az
    t_lo, g_lo, t_hi, g_hi = -1.0, 0.0, 2.0, 0.0
    for j in range(8):
        if j == 0:
            t = 0.0
        elif j == 1:
            t = 1.0
        else:
            i = (j - 2) // 2
            sgn = 1.0 if j % 2 == 0 else -1.0
            a_i = ax if i == 0 else (ay if i == 1 else az)
            d_i = dx if i == 0 else (dy if i == 1 else dz)
            h_i = hx if i == 0 else (hy if i == 1 else hz)
            if d_i == 0.0:
                continue
            t = min(max((sgn * h_i - a_i) / d_i, 0.0), 1.0)
        g = _g_at(t, ax, ay, az, dx, dy, dz, hx, hy, hz)
        if g < 0.0:
            if t > t_lo:
                t_lo, g_lo = t, g
        elif t < t_hi:
            t_hi, g_hi = t, g
    if t_hi > 1.0:
        t_star = 1.0
    elif t_lo < 0.0:
        t_star = t_hi
    else:
        t_star = t_lo - g_lo * (t_hi - t_lo) / (g_hi - g_lo)
    t_star = min(max(t_star, 0.0), 1.0)
    u = ax + t_star * dx
    e0 = u - min(max(u, -hx), hx)
    u = ay + t_star * dy
    e1 = u - min(max(u, -hy), hy)
    u = az + t_star * dz
    e2 = u - min(max(u, -hz), hz)
    return math.sqrt(e0 * e0 + e1 * e1 + e2 * e2)


@_jit
def seg_box(ax, ay, az, bx, by, bz, box):
    """Exact distance [m] of segment a-b to an oriented box (a row of the packed boxes)."""
    c, s = box[6], box[7]
    dax, day = ax - box[0], ay - box[1]
    dbx, dby = bx - box[0], by - box[1]
    return seg_aabb(c * dax + s * day, -s * dax + c * day, az - box[2],
                     c * dbx + s * dby, -s * dbx + c * dby, bz - box[2], box[3], box[4], box[5])


@_jit
def _pt_cyl(px, py, pz, cyl):
    rho = math.hypot(px - cyl[0], py - cyl[1])
    return math.hypot(max(rho - cyl[3], 0.0), max(abs(pz - cyl[2]) - cyl[4], 0.0))


@_jit
def seg_cyl(ax, ay, az, bx, by, bz, cyl):
    """Certified lower bound of the segment-cylinder distance (golden section, see torso_planner.world.distance)."""
    dx, dy, dz = bx - ax, by - ay, bz - az
    lo, hi = 0.0, 1.0
    x1 = hi - _INVPHI * (hi - lo)
    x2 = lo + _INVPHI * (hi - lo)
    f1 = _pt_cyl(ax + x1 * dx, ay + x1 * dy, az + x1 * dz, cyl)
    f2 = _pt_cyl(ax + x2 * dx, ay + x2 * dy, az + x2 * dz, cyl)
    for _ in range(GOLDEN_ITERATIONS):
        if f1 < f2:
            hi = x2
            x2, f2 = x1, f1
            x1 = hi - _INVPHI * (hi - lo)
            f1 = _pt_cyl(ax + x1 * dx, ay + x1 * dy, az + x1 * dz, cyl)
        else:
            lo = x1
            x1, f1 = x2, f2
            x2 = lo + _INVPHI * (hi - lo)
            f2 = _pt_cyl(ax + x2 * dx, ay + x2 * dy, az + x2 * dz, cyl)
    fa = _pt_cyl(ax + lo * dx, ay + lo * dy, az + lo * dz, cyl)
    fb = _pt_cyl(ax + hi * dx, ay + hi * dy, az + hi * dz, cyl)
    bound = 0.5 * (fa + fb - math.sqrt(dx * dx + dy * dy + dz * dz) * (hi - lo))
    return max(min(bound, min(fa, fb)), 0.0)


@_jit
def _pt_rect(px, py, cx, cy, hx, hy, c, s):
    dx, dy = px - cx, py - cy
    lx = c * dx + s * dy
    ly = -s * dx + c * dy
    return math.hypot(max(abs(lx) - hx, 0.0), max(abs(ly) - hy, 0.0))


@_jit
def _corners(cx, cy, hx, hy, c, s):
    """The 4 corners of a rectangle as two 4-tuples (xs, ys)."""
    ax, ay, bx, by = c * hx, s * hx, -s * hy, c * hy
    return ((cx + ax + bx, cx - ax + bx, cx - ax - bx, cx + ax - bx),
            (cy + ay + by, cy - ay + by, cy - ay - by, cy + ay - by))


@_jit
def _separated(pax, pay, pbx, pby, ux, uy):
    amin, amax, bmin, bmax = math.inf, -math.inf, math.inf, -math.inf
    for k in range(4):
        pa = pax[k] * ux + pay[k] * uy
        pb = pbx[k] * ux + pby[k] * uy
        amin, amax = min(amin, pa), max(amax, pa)
        bmin, bmax = min(bmin, pb), max(bmax, pb)
    return bmin - amax > 0.0 or amin - bmax > 0.0


@_jit
def _rect_rect(cax, cay, hax, hay, ca, sa, cbx, cby, hbx, hby, cb, sb):
    """Exact distance of two rectangles in the plane (SAT for overlap, else corner distances)."""
    pax, pay = _corners(cax, cay, hax, hay, ca, sa)
    pbx, pby = _corners(cbx, cby, hbx, hby, cb, sb)
    if not (_separated(pax, pay, pbx, pby, ca, sa) or _separated(pax, pay, pbx, pby, -sa, ca)
            or _separated(pax, pay, pbx, pby, cb, sb) or _separated(pax, pay, pbx, pby, -sb, cb)):
        return 0.0
    d = math.inf
    for k in range(4):
        d = min(d, _pt_rect(pax[k], pay[k], cbx, cby, hbx, hby, cb, sb))
        d = min(d, _pt_rect(pbx[k], pby[k], cax, cay, hax, hay, ca, sa))
    return d


@_jit
def prism_box(cx, cy, cz, hx, hy, hz, c, s, box):
    """Distance [m] of a vertical-axis prism (centre c, half sizes h, yaw cos/sin c, s) to an oriented box."""
    dxy = _rect_rect(cx, cy, hx, hy, c, s, box[0], box[1], box[3], box[4], box[6], box[7])
    dz = max(abs(cz - box[2]) - (hz + box[5]), 0.0)
    return math.hypot(dxy, dz)


@_jit
def prism_cyl(cx, cy, cz, hx, hy, hz, c, s, cyl):
    """Distance [m] of a vertical-axis prism (as ``prism_box``) to a vertical cylinder."""
    dxy = max(_pt_rect(cyl[0], cyl[1], cx, cy, hx, hy, c, s) - cyl[3], 0.0)
    dz = max(abs(cz - cyl[2]) - (hz + cyl[4]), 0.0)
    return math.hypot(dxy, dz)
