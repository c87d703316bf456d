"""Certified collision check of a cubic joint spline: the path the retimer actually follows.

The lift pipeline maps a TCP path to joint waypoints (IK at 1 cm spacing) and retimes the cubic
spline through them (``toppra.SplineInterpolator``: scipy's not-a-knot ``CubicSpline`` in s). Between
its knots that spline leaves the straight TCP edges the planner certified, so its clearance must be
proved on its own (docs/scenes.md §5). On each piece [s_i, s_i+1] the derivative q'(s) is a
quadratic, so max |q_j'| over the piece is exact (ends and vertex). Per unit s, any robot point then
moves at most

    V = l2 |q2'| + l3 |q2' + q3'|                     (planar: elbow and TCP, every link point between)
      + rho_max |q1'|                                  (rotation about the vertical axis)
      + |offset_b - offset_a| (|w_q1| |q1'| + |w_xz| (l2 |q2'| + l3 |q2' + q3'|))   (a blended hold)

with rho_max = l2 + l3 for the links and the offsets and half sizes added for the chest and the
payload. Conservative advancement with these bounds (``torso_planner.world.kernel.certify_spline``) accepts the
spline only when every point keeps ``required_m``.
"""
from __future__ import annotations

import math

import numpy as np
from scipy.interpolate import CubicSpline

from torso_planner.errors import InvalidInputError
from torso_planner.validate import expect_type, finite_scalar, integer

from torso_planner.world import kernel
from torso_planner.world.clearance import SceneClearance
from torso_planner.world.edge_check import EdgeVerdict


def _max_abs_quadratic(a, b, c, width):
    """max |a h^2 + b h + c| over h in [0, width], elementwise."""
    f0, f1 = np.abs(c), np.abs((a * width + b) * width + c)
    with np.errstate(divide="ignore", invalid="ignore"):
        hv = np.where(a != 0.0, -b / (2.0 * a), -1.0)
    inside = (hv > 0.0) & (hv < width)
    fv = np.where(inside, np.abs((a * hv + b) * hv + c), 0.0)
    return np.maximum(np.maximum(f0, f1), fv)


def speed_bounds(clearance: SceneClearance, spline: CubicSpline) -> np.ndarray:
    """(M - 1, 4) speed bounds (l2, l3, chest, payload) [m per unit s] on each piece of ``spline``."""
    c = spline.c                         # (4, M-1, 3): c0 h^3 + c1 h^2 + c2 h + c3
    width = np.diff(spline.x)[:, None]
    dq = _max_abs_quadratic(3.0 * c[0], 2.0 * c[1], c[2], width)                     # (M-1, 3)
    c23 = c[:, :, 1] + c[:, :, 2]
    dq23 = _max_abs_quadratic(3.0 * c23[0], 2.0 * c23[1], c23[2], width[:, 0])
    m = clearance.model
    g = m.geometry
    l2, l3 = m.torso.l2_m, m.torso.l3_m
    planar = l2 * dq[:, 1] + l3 * dq23
    reach = l2 + l3
    v_links = planar + reach * dq[:, 0]
    v_chest = planar + math.hypot(reach + abs(g.chest_forward_m) + g.chest_half_depth_m,
                                  g.chest_half_width_m) * dq[:, 0]
    v_payload = np.zeros_like(v_links)
    if clearance.held:
        hold = m.hold(clearance.payload_offset_m)
        rho = math.hypot(reach + hold.max_forward_m() + g.payload_half_depth_m, g.payload_half_width_m)
        v_payload = planar + rho * dq[:, 0]
        if hold.blended:
            w = hold.w
            delta = math.dist(hold.offset_a, hold.offset_b)
            v_payload = v_payload + delta * (abs(w[0]) * dq[:, 0] + math.hypot(w[1], w[2]) * planar)
    return np.column_stack([v_links, v_links, v_chest, v_payload])


def certify_joint_spline(clearance: SceneClearance, s, q, required_m: float = 0.0, *, min_step: float = 1e-9,
                         max_evaluations: int = 1_000_000) -> EdgeVerdict:
    """Certify the not-a-knot cubic spline through joint waypoints ``q`` (M, 3) (q1, q2, q3) [rad] at
    ``s`` (M,) (strictly increasing): every point keeps ``required_m`` clearance [m].

    Returns an ``EdgeVerdict`` whose ``t_fail`` is the path parameter s of a violation (or of the
    step that became too small).
    """
    expect_type(clearance, SceneClearance, "clearance")
    s = np.asarray(s, float)
    q = np.asarray(q, float)
    if s.ndim != 1 or s.shape[0] < 2 or q.shape != (s.shape[0], 3):
        raise InvalidInputError("q", f"expected s (M,) with M >= 2 and q (M, 3), got {s.shape} and {q.shape}")
    if not (np.isfinite(s).all() and np.isfinite(q).all()) or not (np.diff(s) > 0).all():
        raise InvalidInputError("s", "must be finite and strictly increasing (and q finite)")
    required_m = finite_scalar(required_m, "required_m", nonnegative=True)
    min_step = finite_scalar(min_step, "min_step", positive=True)
    max_evaluations = integer(max_evaluations, "max_evaluations", lo=2)
    spline = CubicSpline(s, q, bc_type="not-a-knot")
    v = np.ascontiguousarray(speed_bounds(clearance, spline))
    code, n, t, c = kernel.certify_spline(np.ascontiguousarray(spline.x), np.ascontiguousarray(spline.c), v,
                                          required_m, min_step, max_evaluations, *clearance.kernel_args)
    if code == 1:
        return EdgeVerdict(True, True, n)
    if code == 0:
        return EdgeVerdict(False, True, n, t, c, f"clearance {c * 1e3:.1f} mm < required {required_m * 1e3:.1f} mm "
                           f"at s = {t:.4f}")
    why = (f"not certified: the step became too small at s = {t:.4f}" if code == -1
           else f"not certified within {max_evaluations} clearance evaluations")
    return EdgeVerdict(False, False, n, t, c, why)
