"""OMPL optimization objectives for planning in (q1, x, z): an estimate of the retimed duration, and path length.

``duration`` (``DurationObjective``): the cost of a straight edge a -> b in (q1 [rad], x, z [m]) is

    C(a, b) = integral_0^1 du / udot_max(u)  +  vertex_cost_s      [s]

the time to traverse it at the largest path speed udot_max (edge parameter u in [0, 1] per second)
that three local limits allow at the point u of the edge (plus a constant per edge: "Vertex cost"
below), with the same limits as the retimer (``torso_planner.retime``) and the load case of the phase
(``Workspace.load``: upper body + payload as one mass m at the TCP; docs/model.md):

1. joint speeds: |dq_i/du| udot <= v_i (i = 1, 2, 3), with dq1/du = dq1 and dq23/du = J(q)^-1 dp
   through the unique IK (J the TCP Jacobian of (q2, q3); |J^-1| grows as 1 / sin q3 toward the
   stretched singularity);
2. starting from and stopping at rest on the torque headroom: the TCP moves along the unit
   direction d of dp; accelerating or braking it at a needs m a (J^T d)_i on motor i on top of the
   static torque, so a <= a_max = min_i h_i / (m |(J^T d)_i|) with h_i the smaller of the two
   headrooms (both signs: starting and stopping), and the TCP speed is bounded by
   sqrt(2 a_max(u) ell(u)), ell the TCP distance to the nearer of the phase's start and goal (a
   constant ``stop_length_m`` when they are not given);
3. the q1 rotation's centripetal acceleration x q1dot^2 toward the axis: m x q1dot^2 |J_x,i| must fit
   the headroom on the side it loads (a real speed bound, it exists on straight edges).

The headroom of motor i is the retimer's: the limits shrunk by ``tau_backoff_nm`` (TOPP-RA's
back-off), the margin ``tau_margin_nm`` (controller headroom) and |J_i| ``force_margin_n`` (the
disturbance bound), minus the static torque -J^T F of the load case. Where the headroom is small the
cost grows (1 / sqrt(h)); where the path comes near the singularity the joint speeds make it grow.

Why it is a reasonable proxy: TOPP-RA's rest-to-rest profile is the largest speed below the speed
limits (term 1, and term 3 from the q1 motion: exact local bounds) that can still be reached from
rest and braked to rest with the torque headroom. That second part depends on the distance along
the path to its ends; term 2 uses the straight TCP distance instead (never longer, so the bound is
the tighter one), which keeps the cost a function of the edge alone, additive over edges as OMPL
needs. On a straight phase with a constant acceleration bound it gives exactly the bang-bang time
2 sqrt(D / a) (plus one vertex cost). Not modelled: the corners of the path (the retimer's spline
must slow down through them; the smoothing after planning rounds them), the lift's torque-rate limit
(its averaging window grows with the sharpest changes of the time-optimal law, a property of the
whole phase) and the tangential q1 acceleration (tau1 is not limited by the retimer either). It is an estimate, not a bound: ``benchmarks.bench_objective``
measures how well it ranks the retimed durations.

Vertex cost: every edge of positive length costs ``vertex_cost_s`` (``DEFAULT_VERTEX_COST_S``,
0.05 s) on top of its integral. Term 1 is a max-norm in joint space, under which many paths tie (any
zig-zag whose dominant joint moves monotonically costs the same as the straight one), and OMPL's
planners, its vertex reduction and the objective's shortcuts keep a vertex unless removing it is
strictly cheaper; without the constant the duration paths kept 65-150 vertices with 30-60 turns of
more than 2 deg (path length's: 5-20 and 1-2), which the lift's torque-rate limited retiming pays for
(its averaging window grows with every kink: in-bin lifts 3-7 s instead of 2 s, docs/scenes.md §8).
The constant makes every vertex cost something, so among paths of equal estimated time the one with
fewer vertices wins; it stands for the slow-down that a vertex costs the retimer (a corner's real
cost depends on its turn, which an edge-additive cost cannot see). Measured from 0 to 0.2 s with
``benchmarks.bench_objective --vertex-cost-s`` (docs/scenes.md §8): 0.005-0.01 s keep most of the
damage, 0.05-0.2 s are alike. The price: the time-optimal (TOPP-RA) gain of the many-vertex paths
(-11 to -16 % out of the bin) is gone; the lift's rate-limited retiming no longer loses +31 to +235 %.
So the constant follows the retiming the phase gets: 0.05 s with the torque-rate limit (the lift
task's default), ``TIME_OPTIMAL_VERTEX_COST_S`` (0) without it.

Quadrature: composite Simpson in t over u = (1 - cos(pi t)) / 2 with 2 ceil(D / (2 h)) (>= 4)
intervals (D = max(|dp|, (l2 + l3) |dq1|), the metric of ``torso_planner.plan.scene_joint_path``, h =
``QUADRATURE_STEP_M``): the substitution keeps the integrand finite at the phase's ends, where the
braking length vanishes like sqrt. Compiled with numba (``torso_planner.plan.duration_kernel``; a few
us per edge, see the benchmark);
``DurationModel.pace`` / ``motion_cost_batch`` are the numpy reference.

Admissible heuristic (``motionCostHeuristic`` and ``costToGo``): max_i |q_i(b) - q_i(a)| / v_i with
q from the IK at the two states (times ``HEURISTIC_SCALE`` for the quadrature error). Every path from a to b moves joint i by at least |dq_i| and term 1
alone makes the time at least |dq_i| / v_i, so it never exceeds the cost (and obeys the triangle
inequality: it is a weighted max-norm in joint space).

``length``: OMPL's ``PathLengthOptimizationObjective`` on (q1, x, z) (1 rad of q1 weighs like 1 m),
what the optimizing planners minimise when given no objective.
"""
from __future__ import annotations

import logging
import math
from dataclasses import dataclass, replace
from functools import cached_property

import numpy as np
from ompl import base as ob

from torso_planner.model.torque_shift import torque_shift_nm
from torso_planner.workspace.workspace import Workspace
from torso_planner.errors import InvalidInputError, UnknownNameError
from torso_planner.validate import finite_scalar

from torso_planner.plan.duration_kernel import NPARAMS, T_EPS, edge_cost, edge_heuristic

log = logging.getLogger(__name__)

OBJECTIVES = ("duration", "length")
"""Objective names of ``make_objective`` (None: the planner's default)."""
DEFAULT_STOP_LENGTH_M = 0.05
"""Braking length of term 2 when the phase's ends are not given [m] (a move of 8 L = 0.4 m, a typical
phase, then gets its bang-bang time)."""
QUADRATURE_STEP_M = 0.01
"""Largest Simpson step along an edge in the metric max(|dp|, (l2 + l3) |dq1|) [m]."""
HEADROOM_FLOOR_NM = 1e-3
"""Headroom used where the static torque leaves none (an invalid state: the cost becomes huge) [N m]."""
SIN_Q3_FLOOR = math.sin(math.radians(0.5))
"""sin q3 is clipped to this near the stretched singularity (states there are invalid anyway)."""
DEFAULT_VERTEX_COST_S = 0.05
"""Constant cost of every edge of a path [s] (``DurationModel.vertex_cost_s``; see the module docstring)."""
TIME_OPTIMAL_VERTEX_COST_S = 0.0
"""The vertex cost [s] when the phase is retimed time-optimally (no torque-rate limit): there a kink
costs little and the paths through more torque headroom are really faster (measured with
``benchmarks.bench_objective --retime topp``, BITstar, 6 seeds, paired against path length: in-bin
-15.8 % [-19.2, -12.6], place-shelf -6.3 % [-7.0, -5.4], under-table -1.4 % [-3.5, +0.6]; with 0.05 s
-0.9, +0.4 and -0.7 %). ``torso_planner.tasks.scene_lift`` picks it for tasks without a torque-rate limit."""


@dataclass(frozen=True)
class DurationModel:
    """The limits of the duration estimate for one load case (see the module docstring).

    Attributes:
        l2_m, l3_m: link lengths [m].
        mass_kg: the mass moving with the TCP (upper body + payload) [kg].
        force_n: (2,) static load force (F_x, F_z) at the TCP [N] (``Load.force_vector``).
        tau_lo_nm, tau_hi_nm: (2,) motor limits of tau2, tau3 already shrunk by back-off and margin [N m].
        force_margin_n: disturbance bound at the TCP; motor i loses |J_i| times it [N].
        speed_limits_rad_s: (3,) joint speed limits (q1, q2, q3) as the retimer applies them [rad/s].
        stop_length_m: braking length L of term 2 when the phase's ends are not given [m].
        start_xz, goal_xz: (x, z) TCP of the phase's start and goal [m] (both or neither): the braking
            length is then the distance to the nearer of them (module docstring).
        vertex_cost_s: a constant added to the cost of every edge of positive length [s] (>= 0; module
            docstring, "Vertex cost").
    """

    l2_m: float
    l3_m: float
    mass_kg: float
    force_n: tuple[float, float]
    tau_lo_nm: tuple[float, float]
    tau_hi_nm: tuple[float, float]
    force_margin_n: float
    speed_limits_rad_s: tuple[float, float, float]
    stop_length_m: float = DEFAULT_STOP_LENGTH_M
    start_xz: tuple[float, float] | None = None
    goal_xz: tuple[float, float] | None = None
    vertex_cost_s: float = DEFAULT_VERTEX_COST_S

    def __post_init__(self):
        object.__setattr__(self, "vertex_cost_s", finite_scalar(self.vertex_cost_s, "vertex_cost_s", nonnegative=True))
        if (self.start_xz is None) != (self.goal_xz is None):
            raise InvalidInputError("goal_xz", "give both start_xz and goal_xz, or neither")
        for nm in ("start_xz", "goal_xz"):
            v = getattr(self, nm)
            if v is not None:
                arr = np.asarray(v, dtype=float)
                if arr.shape != (2,) or not np.isfinite(arr).all():
                    raise InvalidInputError(nm, f"expected a finite (x, z) [m], got {v!r}")
                object.__setattr__(self, nm, (float(arr[0]), float(arr[1])))

    def between(self, start, goal) -> "DurationModel":
        """This model for the phase from ``start`` to ``goal`` ((3,) (q1, x, z) or (2,) (x, z) each)."""
        s, g = np.asarray(start, float), np.asarray(goal, float)
        return replace(self, start_xz=tuple(s[-2:]), goal_xz=tuple(g[-2:]))

    @classmethod
    def from_workspace(cls, ws: Workspace, *, stop_length_m: float = DEFAULT_STOP_LENGTH_M,
                       tau_backoff_nm: float = 0.2, speed_backoff: float = 0.995,
                       vertex_cost_s: float | None = None) -> "DurationModel":
        """The model of ``ws``'s torso, load case and margins, with the retimer's back-offs
        (``torso_planner.retime.retime`` defaults: 0.2 N m, speeds times 0.995); ``vertex_cost_s`` None:
        ``DEFAULT_VERTEX_COST_S``."""
        if not isinstance(ws, Workspace):
            raise InvalidInputError("ws", f"expected a Workspace, got {type(ws).__name__}")
        t = ws.torso
        shrink = finite_scalar(tau_backoff_nm, "tau_backoff_nm", nonnegative=True) + ws.margins.tau_margin_nm
        sb = finite_scalar(speed_backoff, "speed_backoff", positive=True)
        (a0, a1), (b0, b1) = ws.tau_limits_nm
        f = ws.load.force_vector
        return cls(t.l2_m, t.l3_m, float(ws.load.mass_kg), (float(f[0]), float(f[1])),
                   (a0 + shrink, b0 + shrink), (a1 - shrink, b1 - shrink), float(ws.margins.force_margin_n),
                   tuple(float(v) * sb for v in t.speed_limits_rad_s),
                   finite_scalar(stop_length_m, "stop_length_m", positive=True),
                   vertex_cost_s=DEFAULT_VERTEX_COST_S if vertex_cost_s is None else vertex_cost_s)

    @cached_property
    def params(self) -> np.ndarray:
        """The kernel's parameter vector (17,) (layout in the source; computed once, read-only)."""
        p = np.empty(NPARAMS)
        p[0], p[1], p[2] = self.l2_m, self.l3_m, self.mass_kg
        p[3:5] = self.force_n
        p[5], p[6], p[7], p[8] = self.tau_lo_nm[0], self.tau_hi_nm[0], self.tau_lo_nm[1], self.tau_hi_nm[1]
        p[9] = self.force_margin_n
        p[10:13] = self.speed_limits_rad_s
        p[13], p[14], p[15], p[16] = self.stop_length_m, QUADRATURE_STEP_M, HEADROOM_FLOOR_NM, SIN_Q3_FLOOR
        p[17] = 0.0 if self.start_xz is None else 1.0
        p[18:22] = (*self.start_xz, *self.goal_xz) if self.start_xz is not None else 0.0
        p[22] = self.vertex_cost_s
        p.setflags(write=False)
        return p

    # ----------------------------------------------------------------- numpy reference (batch)
    def pace(self, states, delta) -> np.ndarray:
        """1 / udot_max [s per unit u] at (N, 3) ``states`` of an edge with increment ``delta`` (3,)
        (b - a in (q1, x, z)); (N,). The integrand of the cost, in numpy (the reference)."""
        s = np.atleast_2d(np.asarray(states, dtype=float))
        d = np.asarray(delta, dtype=float)
        l2, l3, m = self.l2_m, self.l3_m, self.mass_kg
        x, z = s[:, 1], s[:, 2]
        c3 = np.clip((x * x + z * z - l2 * l2 - l3 * l3) / (2 * l2 * l3), -1.0, 1.0)
        q3 = np.arccos(c3)
        q2 = np.arctan2(x, z) - np.arctan2(l3 * np.sin(q3), l2 + l3 * np.cos(q3))
        c2, s2, c23, s23 = np.cos(q2), np.sin(q2), np.cos(q2 + q3), np.sin(q2 + q3)
        j = np.empty((s.shape[0], 2, 2))                       # rows x, z; columns q2, q3
        j[:, 0, 0], j[:, 0, 1] = l2 * c2 + l3 * c23, l3 * c23
        j[:, 1, 0], j[:, 1, 1] = -l2 * s2 - l3 * s23, -l3 * s23
        det = -l2 * l3 * np.maximum(np.sin(q3), SIN_Q3_FLOOR)
        dq2 = (j[:, 1, 1] * d[1] - j[:, 0, 1] * d[2]) / det
        dq3 = (-j[:, 1, 0] * d[1] + j[:, 0, 0] * d[2]) / det
        v1, v2, v3 = self.speed_limits_rad_s
        pace = np.maximum.reduce([np.full(s.shape[0], abs(d[0]) / v1), np.abs(dq2) / v2, np.abs(dq3) / v3])
        tau_s = -np.einsum("nki,k->ni", j, np.asarray(self.force_n))          # (N, 2) static torques
        shift = torque_shift_nm(np.linalg.norm(j, axis=1), self.force_margin_n)   # |J_i| f_ext (headroom in the limits)
        hp = np.maximum(np.asarray(self.tau_hi_nm) - shift - tau_s, HEADROOM_FLOOR_NM)
        hm = np.maximum(tau_s - np.asarray(self.tau_lo_nm) - shift, HEADROOM_FLOOR_NM)
        dp = math.hypot(d[1], d[2])
        if dp > 0.0:
            cj = np.abs(j[:, 0, :] * d[1] + j[:, 1, :] * d[2]) / dp           # |(J^T d)_i|
            with np.errstate(divide="ignore"):
                a_max = np.min(np.where(cj > 0, np.minimum(hp, hm) / (m * np.maximum(cj, 1e-300)), np.inf), axis=1)
            if self.start_xz is None:
                ell = np.full(s.shape[0], self.stop_length_m)
            else:
                ell = np.minimum(np.hypot(x - self.start_xz[0], z - self.start_xz[1]),
                                 np.hypot(x - self.goal_xz[0], z - self.goal_xz[1]))
            with np.errstate(divide="ignore"):
                pace = np.maximum(pace, dp / np.sqrt(2.0 * a_max * ell))
        if d[0] != 0.0:
            dtau = -m * x[:, None] * d[0] ** 2 * j[:, 0, :]                   # torque per udot^2
            h = np.where(dtau > 0, hp, hm)
            pace = np.maximum(pace, np.sqrt(np.max(np.abs(dtau) / h, axis=1)))
        return pace

    def motion_cost_batch(self, a, b, *, samples: int = 2001) -> np.ndarray:
        """Cost [s] of (N, 3) edges a -> b: the kernel's rule (Simpson in t, u = (1 - cos pi t) / 2) on
        ``samples`` (odd) points each, in numpy."""
        a, b = np.atleast_2d(np.asarray(a, float)), np.atleast_2d(np.asarray(b, float))
        t = np.clip(np.linspace(0.0, 1.0, samples), T_EPS, 1.0 - T_EPS)
        u = 0.5 * (1.0 - np.cos(np.pi * t))
        du = 0.5 * np.pi * np.sin(np.pi * t)
        w = np.ones(samples)
        w[1:-1:2], w[2:-1:2] = 4.0, 2.0
        w /= 3.0 * (samples - 1)
        L = self.l2_m + self.l3_m
        return np.array([w @ (self.pace(a_[None] + u[:, None] * (b_ - a_)[None], b_ - a_) * du)
                         + (self.vertex_cost_s if max(math.hypot(*(b_ - a_)[1:]), L * abs(b_[0] - a_[0])) > 0 else 0.0)
                         for a_, b_ in zip(a, b)])

    # ----------------------------------------------------------------- compiled (per edge)
    def motion_cost(self, a, b) -> float:
        """Cost [s] of the edge a -> b ((3,) each), compiled kernel."""
        return float(edge_cost(float(a[0]), float(a[1]), float(a[2]), float(b[0]), float(b[1]), float(b[2]),
                               self.params))

    def heuristic(self, a, b) -> float:
        """Admissible lower bound [s] on the cost of any path a -> b."""
        return float(edge_heuristic(float(a[0]), float(a[1]), float(a[2]), float(b[0]), float(b[1]),
                                    float(b[2]), self.params))


class DurationObjective(ob.OptimizationObjective):
    """OMPL objective: the sum over edges of ``edge_cost`` [s] (module docstring).

    Args:
        si: the OMPL ``SpaceInformation`` of the (q1, x, z) space.
        model: the ``DurationModel`` of the phase's load case.
        start, goal: (3,) the phase's start and goal states: the braking length of term 2 becomes the
            distance to the nearer of them, and ``costToGo`` uses the goal (None: the model as given).

    Keeps no reference to ``si`` (docs/implementation-notes.md). Counts its ``motionCost`` calls.
    ``costToGo`` is defined but ompl 2.0.1's planners do not call it (they ask
    ``hasCostToGoHeuristic``, and ``setCostToGoHeuristic`` is not bound); ``motionCostHeuristic`` is
    used by BIT* and the informed samplers.
    """

    def __init__(self, si, model: DurationModel, start=None, goal=None):
        super().__init__(si)
        if not isinstance(model, DurationModel):
            raise InvalidInputError("model", f"expected a DurationModel, got {type(model).__name__}")
        if (start is None) != (goal is None):
            raise InvalidInputError("goal", "give both start and goal, or neither")
        self.model = model if start is None else model.between(start, goal)
        self._p = self.model.params
        self._goal = None if goal is None else tuple(float(v) for v in goal)
        self.n_motion_costs = 0

    def stateCost(self, s):  # noqa: N802 (OMPL name)
        return ob.Cost(0.0)

    def motionCost(self, s1, s2):  # noqa: N802
        self.n_motion_costs += 1
        return ob.Cost(edge_cost(s1[0], s1[1], s1[2], s2[0], s2[1], s2[2], self._p))

    def motionCostHeuristic(self, s1, s2):  # noqa: N802
        return ob.Cost(edge_heuristic(s1[0], s1[1], s1[2], s2[0], s2[1], s2[2], self._p))

    def costToGo(self, s, goal):  # noqa: N802
        g = self._goal
        if g is None:
            return ob.Cost(0.0)
        return ob.Cost(edge_heuristic(s[0], s[1], s[2], g[0], g[1], g[2], self._p))


def check_objective_name(name) -> str | None:
    """``name`` if it is None or in ``OBJECTIVES``; UnknownNameError (listing the choices) otherwise."""
    if name is None or (isinstance(name, str) and name in OBJECTIVES):
        return name
    raise UnknownNameError("objective", str(name), OBJECTIVES)


def make_objective(name: str | None, si, ws: Workspace, start=None, goal=None, **model_kw):
    """The OMPL objective ``name`` ("duration", "length") for ``ws``'s load case and the phase from
    ``start`` to ``goal`` ((3,) each, or None), or None for None.

    ``model_kw`` go to ``DurationModel.from_workspace`` (``stop_length_m``, back-offs, ``vertex_cost_s``)."""
    check_objective_name(name)
    if name is None:
        return None
    if name == "length":
        return ob.PathLengthOptimizationObjective(si)
    return DurationObjective(si, DurationModel.from_workspace(ws, **model_kw), start, goal)


def path_cost(model: DurationModel, path, *, ends: bool = True) -> float:
    """The duration estimate [s] of a (K, 3) path: the sum of its edges' costs; with ``ends`` (default)
    the phase's ends are the path's first and last states (as ``plan_in_scene`` plans it)."""
    pts = np.asarray(path, dtype=float)
    if pts.ndim != 2 or pts.shape[1] != 3 or pts.shape[0] < 1:
        raise InvalidInputError("path", f"expected (K, 3) states (q1, x, z), got shape {pts.shape}")
    if ends:
        model = model.between(pts[0], pts[-1])
    p = model.params
    return float(sum(edge_cost(*map(float, a), *map(float, b), p) for a, b in zip(pts[:-1], pts[1:])))


__all__ = ["OBJECTIVES", "DurationModel", "DurationObjective", "make_objective", "check_objective_name",
           "path_cost", "edge_cost", "edge_heuristic"]
