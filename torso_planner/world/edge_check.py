"""Certified collision check of a straight edge in TCP state space (conservative advancement).

An edge is the straight segment s(t) = a + t (b - a), t in [0, 1], between TCP states
(q1 [rad], x [m], z [m]) -- what OMPL's ``RealVectorStateSpace`` interpolates. It is accepted only
when the clearance of the robot to the obstacles is at least ``required_m`` *at every t*, proved
as follows (docs/scenes.md §4):

1. Speed bound. Per unit of t, every point of a robot part moves at most
   ``V = v_planar + rho_max |dq1|``: the planar (sagittal) velocity plus the rotation about the
   vertical axis (orthogonal parts of the same velocity; the sum bounds its norm).
   * chest and payload boxes translate with the TCP in the plane: v_planar = |dp|, dp = (dx, dz);
   * points of the links move at most as fast as the elbow or the TCP (they are convex
     combinations of the ends); the elbow's speed is l2 |dq2/dt| <= |dp| / sin q3 (the first row of
     J^-1 has norm 1 / (l2 sin q3)), so v_planar = |dp| / sin(q3)_min, where sin(q3)_min over the edge
     comes from the range of |p| along the segment (q3 is a decreasing function of |p| and sin is
     concave on [0, pi], so the minimum is at an end of the q3 range);
   * rho_max: the largest horizontal distance of a point of the part from the q1 axis over the edge
     (|x| is largest at an end of the segment; chest and payload add their offsets and half sizes);
   * a payload held by a blended hold (``torso_planner.world.payload``) also moves relative to the chest, by at
     most |offset_b - offset_a| |(b - a) . w| per unit t.
2. Advancement. If part k has clearance c_k(t) at t, it keeps at least ``required_m`` for
   |t' - t| <= (c_k(t) - required_m) / V_k (distances to fixed obstacles are 1-Lipschitz in the
   motion of the part). From both ends, step by min_k of that until the two fronts meet.

No sample decides alone: every step is justified by the bound. The edge is always advanced from its
lexicographically smaller end first, so a -> b and b -> a get the same verdict (a planner may check
an edge in one direction and a re-check in the other). A state found with clearance below
``required_m`` rejects the edge (the clearance is exact, so the edge really violates it); an edge
whose steps become shorter than ``min_step`` (it grazes the required clearance) or that needs more
than ``max_evaluations`` is rejected as *not certified*.

Grazing tolerance (``grazing_m``). A front that runs into the required clearance surface never
crosses it: each step is (c - required) / V, so when the clearance falls at a rate k V (k < 1) the
gap shrinks by the factor 1 - k per evaluation, and the edge is only given up when the step reaches
``min_step``: 25 to 40 evaluations for every edge that enters an obstacle, most of a planner's
edge-checking time (measured: under-table lift, RRTConnect). With ``grazing_m > 0`` the edge is given
up as soon as a step is shorter than ``grazing_m / max_k V_k``, i.e. once some part's clearance is
within ``grazing_m`` of ``required_m`` (every part k then has (c_k - required) / V_k below that
step, so c_k - required < grazing_m V_k / max V <= grazing_m for the part that set it). This only
rejects more edges (those passing within ``grazing_m`` of the required clearance), never accepts
one more: an accepted edge is certified exactly as before.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace


from torso_planner.errors import InvalidInputError
from torso_planner.validate import as_points, expect_type, finite_scalar, integer

from torso_planner.world import kernel
from torso_planner.world.clearance import SceneClearance

MIN_STEP = 1e-9
"""Smallest advancement (in t) before an edge is called not certified."""
MAX_EVALUATIONS = 10_000
"""Clearance evaluations allowed per edge before it is called not certified."""
GRAZING_M = 0.0
"""Default grazing tolerance [m] (0: give up only at ``min_step``; see the module docstring)."""


@dataclass(frozen=True)
class EdgeVerdict:
    """Outcome of a certified edge check.

    Attributes:
        valid: the whole edge keeps ``required_m`` clearance (proved).
        certified: False when the edge was rejected because the proof did not close (grazing,
            singular or too many evaluations), True when it was accepted or a violating state was found.
        evaluations: clearance evaluations used.
        t_fail: t of the first violating (or uncertifiable) state, None when valid.
        clearance_m: clearance at ``t_fail`` [m] (None when valid).
        reason: empty when valid.
    """

    valid: bool
    certified: bool
    evaluations: int
    t_fail: float | None = None
    clearance_m: float | None = None
    reason: str = ""


def _state(value, name: str) -> tuple[float, float, float]:
    if isinstance(value, tuple) and len(value) == 3 and all(type(v) is float for v in value):
        if all(math.isfinite(v) for v in value):
            return value                                   # the planner's fast path
    arr, single = as_points(value, name, width=3)
    if not single:
        raise InvalidInputError(name, f"expected one state (q1, x, z), got shape {arr.shape}")
    return (float(arr[0, 0]), float(arr[0, 1]), float(arr[0, 2]))


class CertifiedEdgeChecker:
    """Conservative-advancement collision check of straight TCP-state edges for one ``SceneClearance``.

    Args:
        clearance: the robot model, obstacles and grasp state.
        required_m: clearance every point of an accepted edge keeps [m] (>= 0).
        min_step, max_evaluations: when to give up (see the module docstring).
        grazing_m: grazing tolerance [m] (>= 0): an edge whose clearance comes within this of
            ``required_m`` is given up as not certified (module docstring; 0: only at ``min_step``).
    """

    def __init__(self, clearance: SceneClearance, required_m: float = 0.0, *, min_step: float = MIN_STEP,
                 max_evaluations: int = MAX_EVALUATIONS, grazing_m: float = GRAZING_M):
        expect_type(clearance, SceneClearance, "clearance")
        self.clr = clearance
        self.required_m = finite_scalar(required_m, "required_m", nonnegative=True)
        self.min_step = finite_scalar(min_step, "min_step", positive=True)
        self.max_evaluations = integer(max_evaluations, "max_evaluations", lo=2)
        self.grazing_m = finite_scalar(grazing_m, "grazing_m", nonnegative=True)
        m = clearance.model
        g = m.geometry
        self._l2, self._l3 = m.torso.l2_m, m.torso.l3_m
        self._inv_2l2l3 = 1.0 / (2.0 * self._l2 * self._l3)
        self._l2l3_sq = self._l2 * self._l2 + self._l3 * self._l3
        held = clearance.held
        self._bodies = [(g.chest_forward_m, g.chest_half_depth_m, g.chest_half_width_m)]
        self._hold = m.hold(clearance.payload_offset_m) if held else None
        if held:
            self._bodies.append((self._hold.max_forward_m(), g.payload_half_depth_m, g.payload_half_width_m))
        # plain floats of the speed bounds (the hot path of the OMPL motion validator):
        # rho of each body is hypot(x_max + c_fwd, half width), c_fwd = |forward| + half depth
        self._rho_terms = tuple((abs(fwd) + hd, hw * hw) for fwd, hd, hw in self._bodies)
        self._blend = None
        if held and self._hold.blended:                  # the offset speed |offset_b - offset_a| |(b - a) . w|
            w = self._hold.w
            self._blend = (math.dist(self._hold.offset_a, self._hold.offset_b), float(w[0]), float(w[1]), float(w[2]))
        self._kernel_args = clearance.kernel_args
        self._held = held
        self.n_evaluations = 0

    # ------------------------------------------------------------------ bounds
    def _sin_q3_min(self, ax, az, bx, bz) -> float:
        """Lower bound of sin q3 along the TCP segment (x, z) a -> b."""
        dx, dz = bx - ax, bz - az
        dd = dx * dx + dz * dz
        t = 0.0 if dd == 0.0 else min(max(-(ax * dx + az * dz) / dd, 0.0), 1.0)
        px, pz = ax + t * dx, az + t * dz
        r2_min = px * px + pz * pz
        r2_max = max(ax * ax + az * az, bx * bx + bz * bz)
        k, c = self._inv_2l2l3, self._l2l3_sq
        # sin q3 = sqrt(1 - cos^2 q3), cos q3 = (r^2 - l2^2 - l3^2) / (2 l2 l3) clipped to [-1, 1]
        c_hi = min(max((r2_max - c) * k, -1.0), 1.0)
        c_lo = min(max((r2_min - c) * k, -1.0), 1.0)
        return math.sqrt(max(0.0, 1.0 - max(c_hi * c_hi, c_lo * c_lo)))

    def speed_bounds(self, a, b) -> tuple[float, float, float, float]:
        """Speed bounds (l2, l3, chest, payload) [m per unit t] of any point of each part along a -> b.

        Infinite for the links when the segment reaches the stretched singularity q3 = 0 (or pi).
        """
        a0, a1, a2 = a[0], a[1], a[2]
        b0, b1, b2 = b[0], b[1], b[2]
        dq1 = abs(b0 - a0)
        dx, dz = b1 - a1, b2 - a2
        dp = math.sqrt(dx * dx + dz * dz)
        s3 = self._sin_q3_min(a1, a2, b1, b2)
        x_max = max(abs(a1), abs(b1))
        v_links = math.inf if s3 <= 0.0 and dp > 0.0 else (dp / s3 if dp > 0.0 else 0.0)
        v_links += max(self._l2, x_max) * dq1
        (f0, w0), *rest = self._rho_terms
        u = x_max + f0
        v_chest = dp + math.sqrt(u * u + w0) * dq1
        if not rest:
            return (v_links, v_links, v_chest, 0.0)
        f1, w1 = rest[0]
        u = x_max + f1
        v_pay = dp + math.sqrt(u * u + w1) * dq1
        if self._blend is not None:                      # the arms move a blended payload
            delta, w_0, w_1, w_2 = self._blend
            v_pay += delta * abs((b0 - a0) * w_0 + dx * w_1 + dz * w_2)
        return (v_links, v_links, v_chest, v_pay)

    def _certify(self, a, b):
        """The kernel's (code, evaluations, t, clearance) for a canonical edge a <= b (tuples of floats);
        code 2: the singularity (no speed bound)."""
        v = self.speed_bounds(a, b)
        vmax = max(v)
        if vmax == math.inf:
            return 2, 0, 0.0, math.nan
        step = self.min_step
        if self.grazing_m > 0.0 and vmax > 0.0:
            if self._held:                  # the payload-self pairs' rates too (the kernel bounds them itself)
                vmax = max(vmax, *kernel.self_speed_bounds(a[0], a[1], a[2], b[0], b[1], b[2], self._kernel_args[0]))
            step = max(step, self.grazing_m / vmax)
        out = kernel.certify_edge(a[0], a[1], a[2], b[0], b[1], b[2], v[0], v[1], v[2], v[3], self.required_m, step,
                                  self.max_evaluations, *self._kernel_args)
        self.n_evaluations += out[1]
        return out

    # ------------------------------------------------------------------ check
    def check(self, a, b) -> EdgeVerdict:
        """Certify the edge a -> b ((3,) TCP states (q1, x, z)); see the module docstring."""
        a, b = (_state(v, n) for v, n in ((a, "a"), (b, "b")))
        if b < a:                     # one verdict per edge, whichever way it is asked (t_fail measured from a)
            v = self.check(b, a)
            return v if v.t_fail is None else replace(v, t_fail=1.0 - v.t_fail)
        code, n, t, c = self._certify(a, b)
        if code == 2:
            return EdgeVerdict(False, False, 0, 0.0, None, "the edge passes the stretched singularity "
                               "(q3 = 0): no speed bound for the links")
        if code == 1:
            return EdgeVerdict(True, True, n)
        if code == 0:
            return EdgeVerdict(False, True, n, t, c, f"clearance {c * 1e3:.1f} mm < required "
                               f"{self.required_m * 1e3:.1f} mm at t = {t:.4f}")
        why = (f"not certified: the step fell below {self.min_step:.0e} at t = {t:.4f} (clearance {c * 1e3:.3f} mm "
               f"grazes the required {self.required_m * 1e3:.1f} mm)" if code == -1 else
               f"not certified within {self.max_evaluations} clearance evaluations")
        if code == -1 and self.grazing_m > 0.0:
            why = (f"not certified: the clearance came within the grazing tolerance {self.grazing_m * 1e3:g} mm of "
                   f"the required {self.required_m * 1e3:.1f} mm at t = {t:.4f} (clearance {c * 1e3:.3f} mm)")
        return EdgeVerdict(False, False, n, t, c, why)

    def valid(self, a, b) -> bool:
        """``check(a, b).valid`` (the OMPL motion validator's answer), without building the verdict."""
        a, b = _state(a, "a"), _state(b, "b")
        if b < a:
            a, b = b, a
        return self._certify(a, b)[0] == 1

    def valid_ordered(self, a: tuple, b: tuple) -> bool:
        """``valid(a, b)`` for tuples of 3 finite Python floats with a <= b (the caller's promise, not
        checked: the planner's hot path, ``torso_planner.plan.scene_plan.SceneCheck``)."""
        return self._certify(a, b)[0] == 1
