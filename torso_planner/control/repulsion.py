"""Per-boundary repulsion and its combination (paper Sec. II-E, eq. 18-23).

For a configuration q = (q2, q3) with TCP p = p(q) and for every boundary i of the workspace
(the six Table II arcs, the two tau2 lines, the tau3 semicircles), all taken from a
``torso_planner.Workspace`` (``Margins.none()`` by default, i.e. the paper's boundaries):

* ``d_i(F)``: Cartesian distance from p to the primitive (``Arc.distance``, ``Line``), signed
  positive on the valid side. The sign is decided in joint space at q (the joint inequality of
  the arc, the torque inequality of the tau2 / tau3 limit with the load F), so a crossed boundary
  gives a negative distance even where the Cartesian picture folds (q3 < 0).
* ``n_i``: unit normal into the valid side, ``-outward_normal(p)`` (kinematic arcs and tau3
  semicircles: radial, towards or away from the circle centre as the side requires; tau2 lines:
  perpendicular into the belt). Precisely, n_i is the unit vector from the nearest point of
  the primitive to p (the gradient of the exact distance; equal to +-``outward_normal`` wherever
  the nearest point is inside the arc's span, and pointing away from the arc's end point
  otherwise), taken as is when the constraint holds and reversed when it is violated. So n_i
  always points away from the boundary for a valid point and back across it for a violated one,
  also where the point lies on the primitive's locally invalid side of its circle. This matters for the thin tau3 wedge (two semicircles about 0.07 m apart at
  470 N / 140 N m, closer than d_start): without the flip the far semicircle of the wedge
  would push a valid point into the wedge. It also gives the right direction when the folded
  configuration q3 < 0 lies inside the q3 = 0 circle.
* One dynamic boundary per one-sided torque limit: ``tau2_min``, ``tau2_max`` (one line each),
  ``tau3_min``, ``tau3_max`` (the *pair* of semicircles of that limit, eq. 11-15). Reason: the
  invalid set of tau3 >= tau3_min is the wedge between its two semicircles, so a point that
  violates it is at depth min(distance to either semicircle), not at the distance to one chosen
  semicircle. Treating the semicircles as separate boundaries made a point just outside the
  (moved) wedge on one side count as ~0.2 m deep behind the far semicircle: F(-0.19 m) = 426 N
  spikes and the 230 N m chattering of experiment 1 (measured before this change). d_i is the
  distance to the nearer semicircle, n_i the distance gradient from the nearest point of the pair.
* Dynamic boundaries only (implicit-load fix, eq. 18-19): the worst-case repulsion
  ``F_rep,max,i = f_max n_i`` adds the load ``-F_rep,max,i``, so the boundary is recomputed for
  ``F_new,i = F - F_rep,max,i`` with the same torque bounds (same primitives as a
  ``Margins.none()`` workspace of F_new,i, built with ``torso_planner.workspace.boundaries``), and
  ``d_i = min(d_i(F), d_i(F_new,i))``; the direction stays ``n_i(F)``.
* Magnitudes (eq. 20, 24): kinematic boundaries use the cubic also beyond d = 0 (potential.py);
  torque boundaries saturate at f_max for d <= 0. Reason: eq. (18) assumes |F_rep| <= f_max; a
  larger force near a torque boundary would move that boundary further than accounted for (the
  implicit problem again: repulsion from a tau boundary raises the same torque). Torque limits
  are not physical stops, the actuators still have +-230 N m. For the damping design the
  stiffness of a crossed torque boundary is taken at d = 0 (K(0)), not 0.
* eq. 21: ``n = sum_i F_rep,i / |sum_i F_rep,i|``; eq. 22-23: ``F_rep = F(d_min) n``, evaluated as
  max_i F_i(d_i) (equal to F(d_min) for one F since F is decreasing; with two branches it keeps
  F_rep continuous where the binding boundary switches between a kinematic and a torque one).

With margins (``margins=`` a ``torso_planner.Margins``), the tau3 semicircles come from the
workspace's shifted bounds (headroom + l3 rho of the load disc) and the tau2 lines from the bounds
with headroom only (the |p| rho disc shift of tau2 is not a line; it is not represented here).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from torso_planner.model.load import Load
from torso_planner.model.margins import Margins
from torso_planner.model.torso import Torso
from torso_planner.workspace.workspace import Workspace
from torso_planner.validate import as_points, expect_type
from torso_planner.workspace.geometry import Arc, Line
from torso_planner.workspace.boundaries import tau2_lines, tau3_semicircles
from torso_planner.errors import InvalidInputError

from torso_planner.control.potential import CubicPotential

KINEMATIC, TAU2, TAU3 = "kinematic", "tau2", "tau3"


class _FastArc:
    """Scalar (plain-float) twin of ``Arc.distance`` / ``Arc.outward_normal`` for the 1 kHz loop.

    Same arithmetic as ``torso_planner.workspace.geometry.Arc`` (span test, end-point distance, radial normal);
    ``tests/test_control.py`` checks it against the primitive on random points.
    """

    __slots__ = ("name", "cx", "cz", "r", "s0", "c0", "s1", "c1", "full", "wide", "e0", "e1", "u0", "u1", "sign")

    def __init__(self, arc: Arc):
        self._set(arc.name, arc.center[0], arc.center[1], arc.radius_m, arc.theta_start_rad, arc.theta_end_rad,
                  arc.span_rad, arc.valid_inside)

    @classmethod
    def raw(cls, name: str, cx: float, cz: float, r: float, a: float, b: float, valid_inside: bool) -> "_FastArc":
        """The arc from plain floats (no ``Arc`` validation): used for the 1 kHz implicit-load boundaries."""
        self = cls.__new__(cls)
        self._set(name, cx, cz, r, a, b, b - a, valid_inside)
        return self

    def _set(self, name, cx, cz, r, a, b, span, valid_inside):
        self.name = name
        self.cx, self.cz, self.r = cx, cz, r
        self.s0, self.c0, self.s1, self.c1 = math.sin(a), math.cos(a), math.sin(b), math.cos(b)
        self.full, self.wide = span >= 2.0 * math.pi, span > math.pi
        self.u0, self.u1 = (self.s0, self.c0), (self.s1, self.c1)
        self.e0 = (self.cx + self.r * self.s0, self.cz + self.r * self.c0)
        self.e1 = (self.cx + self.r * self.s1, self.cz + self.r * self.c1)
        self.sign = 1.0 if valid_inside else -1.0   # valid inside: invalid side is away from the centre

    def distance_normal(self, x: float, z: float) -> tuple[float, float, float]:
        """(distance [m], outward normal x, outward normal z) at the point (x, z)."""
        vx, vz = x - self.cx, z - self.cz
        rho = math.hypot(vx, vz)
        if self.full:
            inside = True
        else:
            after, before = self.c0 * vx - self.s0 * vz >= 0.0, self.s1 * vz - self.c1 * vx >= 0.0
            inside = (after or before) if self.wide else (after and before)
        if inside:
            dist = abs(rho - self.r)
            ux, uz = (vx / rho, vz / rho) if rho > 0.0 else self.u0
        else:
            d0 = math.hypot(x - self.e0[0], z - self.e0[1])
            d1 = math.hypot(x - self.e1[0], z - self.e1[1])
            dist = min(d0, d1)
            ux, uz = self.u0 if d0 <= d1 else self.u1
        return dist, self.sign * ux, self.sign * uz

    def away(self, x: float, z: float) -> tuple[float, float] | None:
        """Unit vector from the nearest point of the arc to (x, z) (the distance gradient), or None on the arc."""
        vx, vz = x - self.cx, z - self.cz
        rho = math.hypot(vx, vz)
        dist, ox, oz = self.distance_normal(x, z)
        if dist <= 0.0:
            return None
        d0 = math.hypot(x - self.e0[0], z - self.e0[1])
        d1 = math.hypot(x - self.e1[0], z - self.e1[1])
        if dist < min(d0, d1) and rho > 0.0:          # nearest point inside the span: radial
            s = 1.0 if rho > self.r else -1.0
            return s * vx / rho, s * vz / rho
        e = self.e0 if d0 <= d1 else self.e1           # nearest point is an end of the arc
        return (x - e[0]) / dist, (z - e[1]) / dist


class _FastLine:
    """Scalar twin of ``Line.distance`` / ``Line.outward_normal``."""

    __slots__ = ("name", "nx", "nz", "off")

    def __init__(self, line: Line):
        self.name, (self.nx, self.nz), self.off = line.name, line.normal, line.offset_m

    def away(self, x: float, z: float) -> tuple[float, float] | None:
        sd = self.off - self.nx * x - self.nz * z
        return None if sd == 0.0 else ((-self.nx, -self.nz) if sd > 0.0 else (self.nx, self.nz))

    def distance_normal(self, x: float, z: float) -> tuple[float, float, float]:
        return abs(self.off - self.nx * x - self.nz * z), self.nx, self.nz


@dataclass(frozen=True)
class BoundaryTerm:
    """One boundary's contribution at one configuration.

    Attributes:
        name: primitive name (``"arc3 q2+q3=135deg"``, ``"tau2_min"``, ``"tau3_min+"``).
        kind: ``"kinematic"``, ``"tau2"`` or ``"tau3"``.
        distance_m: d_i used for the force (eq. 19 for dynamic boundaries), signed, > 0 inside [m].
        distance_f_m: d_i(F) [m].
        distance_new_m: d_i(F_new,i) [m]; NaN for kinematic boundaries; +inf where the boundary
            does not exist for F_new,i (eq. 10) and the constraint holds.
        normal: (2,) unit normal into the valid side, n_i(F).
        force_n: (2,) F_rep,i = F(d_i) n_i [N] (eq. 20).
    """

    name: str
    kind: str
    distance_m: float
    distance_f_m: float
    distance_new_m: float
    normal: tuple[float, float]
    force_n: tuple[float, float]


@dataclass(frozen=True)
class Repulsion:
    """The combined repulsion at one configuration (eq. 21-23).

    Attributes:
        force_n: (2,) F_rep [N] in (x, z).
        direction: (2,) n (eq. 21); zeros where no boundary is within d_start or the sum vanishes.
        d_min_m: eq. 22 [m] (signed).
        stiffness_n_m: K(d_min), the potential stiffness along n [N/m] (0 when inactive).
        binding: name of the boundary attaining d_min.
        terms: every boundary's ``BoundaryTerm``.
    """

    force_n: np.ndarray
    direction: np.ndarray
    d_min_m: float
    stiffness_n_m: float
    binding: str
    terms: tuple[BoundaryTerm, ...]

    @property
    def active(self) -> bool:
        """True when a repulsive force acts (some boundary within d_start and a defined direction)."""
        return bool(np.any(self.direction != 0.0))


def load_from_vector(force_n) -> Load:
    """The ``Load`` with force vector (F_x, F_z) [N] (inverse of eq. 4: alpha = atan2(-F_z, F_x))."""
    fx, fz = float(force_n[0]), float(force_n[1])
    return Load(force_n=math.hypot(fx, fz), alpha_deg=math.degrees(math.atan2(-fz, fx)))


class RepulsionField:
    """Distances, normals and repulsive forces from every workspace boundary (eq. 18-23).

    Args:
        torso: the robot model.
        load: the (static) load case the boundaries are computed for, F of eq. (4).
        potential: eq. (24) parameters.
        tau_limits_nm: ((tau2_min, tau2_max), (tau3_min, tau3_max)) [N m]; default the torso's.
        margins: ``torso_planner.Margins`` for the boundaries; default ``Margins.none()`` (paper).
        implicit_load_fix: apply eq. (18)-(19) (default True); False uses d_i(F) only.
    """

    def __init__(self, torso: Torso, load: Load, potential: CubicPotential | None = None,
                 tau_limits_nm=None, margins: Margins | None = None, implicit_load_fix: bool = True):
        self.potential = CubicPotential() if potential is None else potential
        expect_type(self.potential, CubicPotential, "potential")
        self.workspace = Workspace(torso, load, tau_limits_nm, Margins.none() if margins is None else margins)
        self.torso, self.load = torso, load
        self.implicit_load_fix = bool(implicit_load_fix)
        ws = self.workspace
        self._force = load.force_vector
        self._t2, self._t3 = ws.tau2_bounds_nm, ws.tau3_bounds_nm
        (a0, a1), (b0, b1), (s0, s1) = torso.q2_range_rad, torso.q3_range_rad, torso.q23_range_rad
        slack = {"arc1": lambda q2, q3: q2 - a0, "arc2": lambda q2, q3: b1 - q3,
                 "arc3": lambda q2, q3: s1 - q2 - q3, "arc4": lambda q2, q3: a1 - q2,
                 "arc5": lambda q2, q3: q3 - b0, "arc6": lambda q2, q3: q2 + q3 - s0}
        self._kin = [(_FastArc(arc), slack[arc.name.split(" ")[0]]) for arc in ws.kinematic_arcs]
        # one dynamic boundary per one-sided torque limit (see the module docstring)
        self._dyn = [(TAU2, ln.name, (_FastLine(ln),)) for ln in ws.tau2_lines]
        for label in ("tau3_min", "tau3_max"):
            arcs = tuple(_FastArc(arc) for arc in ws.tau3_arcs if arc.name.startswith(label))
            if arcs:
                self._dyn.append((TAU3, label, arcs))
        self._tau2_new = {}
        for ln in ws.tau2_lines:                             # constant normal: F_new precomputed
            new = self._new_fast(ln.name, -np.asarray(ln.normal))
            self._tau2_new[ln.name] = new

    # ------------------------------------------------------------ helpers
    def _holds(self, name: str, jac: np.ndarray, force) -> bool:
        """Torque inequality of a tau2 / tau3 limit at the configuration with Jacobian ``jac`` for load ``force``."""
        t2, t3 = -(jac.T @ np.asarray(force))                          # eq. (5)
        if name == "tau2_min":
            return t2 >= self._t2[0]
        if name == "tau2_max":
            return t2 <= self._t2[1]
        if name.startswith("tau3_min"):
            return t3 >= self._t3[0]
        return t3 <= self._t3[1]

    @staticmethod
    def _nearest(prims, x: float, z: float):
        """(distance [m], outward normal x, z, primitive) of the nearest primitive of one boundary."""
        best = None
        for prim in prims:
            dist, nx, nz = prim.distance_normal(x, z)
            if best is None or dist < best[0]:
                best = (dist, nx, nz, prim)
        return best

    @staticmethod
    def _normal(prim, x: float, z: float, holds: bool, nx: float, nz: float) -> np.ndarray:
        """n_i: away from the boundary if the constraint holds, back across it if violated."""
        away = prim.away(x, z)
        if away is None:                                   # on the boundary: into the valid side
            return np.array([-nx, -nz])
        s = 1.0 if holds else -1.0
        return np.array([s * away[0], s * away[1]])

    def new_boundary(self, name: str, normal) -> tuple[Line | Arc, ...]:
        """The boundary ``name`` recomputed for F_new,i = F - f_max n_i (eq. 18); () if it vanishes (eq. 10).

        ``name``: ``"tau2_min"``, ``"tau2_max"``, ``"tau3_min"`` or ``"tau3_max"``. The same
        primitives as in a ``Margins.none()`` workspace of F_new,i with this field's torque bounds
        (``torso_planner.workspace.boundaries.tau2_lines`` / ``tau3_semicircles``): one line, or the two
        semicircles of the tau3 limit.
        """
        new_load = load_from_vector(self._force - self.potential.f_max_n * np.asarray(normal, dtype=float))
        if name.startswith("tau2"):
            return tuple(b for b in tau2_lines(new_load, self._t2) if b.name == name)
        return tuple(a for a in tau3_semicircles(self.torso, new_load, self._t3) if a.name.startswith(name))

    def _new_fast(self, name: str, normal) -> tuple:
        """``new_boundary`` as scalar twins, built without ``Arc`` validation (called every step for tau3)."""
        f_new = self._force - self.potential.f_max_n * np.asarray(normal, dtype=float)
        if name.startswith("tau2"):
            return tuple(_FastLine(b) for b in tau2_lines(load_from_vector(f_new), self._t2) if b.name == name)
        fmag = math.hypot(f_new[0], f_new[1])
        lim = self._t3[0] if name == "tau3_min" else self._t3[1]
        if fmag == 0.0 or not -1.0 <= -lim / (fmag * self.torso.l3_m) <= 1.0:
            return ()                                                   # eq. (10): vanished
        alpha, w = math.atan2(-f_new[1], f_new[0]), math.acos(-lim / (fmag * self.torso.l3_m))
        l2, l3 = self.torso.l2_m, self.torso.l3_m
        inside_plus = name == "tau3_min"                                # as tau3_semicircles
        return tuple(_FastArc.raw(f"{name}{tag}", l3 * math.sin(c), l3 * math.cos(c), l2, c - math.pi, c, inside)
                     for c, inside, tag in ((alpha + w, inside_plus, "+"), (alpha - w, not inside_plus, "-")))

    def _new_distance(self, name: str, x: float, z: float, normal: np.ndarray, jac: np.ndarray) -> float:
        """d_i(F_new,i) [m], signed in joint space like d_i(F)."""
        new = self._tau2_new[name] if name.startswith("tau2") else self._new_fast(name, normal)
        holds = self._holds(name, jac, self._force - self.potential.f_max_n * normal)
        if not new:                                                     # vanished for F_new (eq. 10)
            return math.inf if holds else math.nan
        d = self._nearest(new, x, z)[0]
        return d if holds else -d

    # ----------------------------------------------------------- evaluation
    def evaluate(self, q) -> Repulsion:
        """The repulsion at one configuration ``q`` = (q2, q3) [rad], shape (2,)."""
        arr, single = as_points(q, "q")
        if not single:
            raise InvalidInputError("q", f"expected one (q2, q3) configuration, got shape {arr.shape}; use forces_n for a stack")
        q2, q3 = float(arr[0, 0]), float(arr[0, 1])
        p = self.torso.fk(arr[0])
        jac = self.torso.jacobian(arr[0])
        pot = self.potential
        terms: list[BoundaryTerm] = []

        def add(name, kind, d_f, normal, d_new):
            d = d_f if math.isnan(d_new) else min(d_f, d_new)             # eq. (19)
            f = self._magnitude(kind, d)[0] * normal                        # eq. (20)
            terms.append(BoundaryTerm(name, kind, float(d), float(d_f), float(d_new),
                                      (float(normal[0]), float(normal[1])), (float(f[0]), float(f[1]))))

        x, z = float(p[0]), float(p[1])
        for arc, slack in self._kin:
            dist, nx, nz = arc.distance_normal(x, z)
            holds = slack(q2, q3) >= 0.0
            add(arc.name, KINEMATIC, dist if holds else -dist, self._normal(arc, x, z, holds, nx, nz), math.nan)
        for kind, name, prims in self._dyn:
            dist, nx, nz, prim = self._nearest(prims, x, z)
            holds = self._holds(name, jac, self._force)
            d_f = dist if holds else -dist
            normal = self._normal(prim, x, z, holds, nx, nz)
            d_new = self._new_distance(name, x, z, normal, jac) if self.implicit_load_fix else math.nan
            add(name, kind, d_f, normal, d_new)

        total = np.sum([t.force_n for t in terms], axis=0)
        mags = [self._magnitude(t.kind, t.distance_m)[0] for t in terms]
        k_min = int(np.argmin([t.distance_m for t in terms]))
        k_max = int(np.argmax(mags))
        d_min = terms[k_min].distance_m
        norm = float(np.hypot(*total))
        if norm > 1e-12 * pot.f_max_n:
            direction = total / norm                                  # eq. (21)
            force = mags[k_max] * direction                           # eq. (22)-(23): F(d_min) = max_i F_i(d_i)
            stiff = self._magnitude(terms[k_max].kind, terms[k_max].distance_m)[1]
        else:
            direction, force, stiff = np.zeros(2), np.zeros(2), 0.0
        return Repulsion(force, direction, float(d_min), stiff, terms[k_min].name, tuple(terms))

    def _magnitude(self, kind: str, d_m: float) -> tuple[float, float]:
        """(F_rep(d) [N], K(d) [N/m]): eq. (24); torque boundaries take max(d, 0), so their force saturates
        at f_max and the damping design's stiffness is K(0) beyond the boundary (module docstring)."""
        return self.potential.force_stiffness(d_m if kind == KINEMATIC else max(d_m, 0.0))

    def forces_n(self, q) -> np.ndarray:
        """F_rep (eq. 23) for a stack of configurations: (2,) -> (2,), (N, 2) -> (N, 2) [N]."""
        arr, single = as_points(q, "q")
        out = np.array([self.evaluate(row).force_n for row in arr])
        return out[0] if single else out
