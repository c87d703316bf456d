"""Validity of states and edges in (q1, x, z) for one load case among the obstacles of a scene (``SceneCheck``).

A state (q1, x, z) is valid when q1 is in its range, (x, z) is valid in the load case's ``Workspace``
(margins included) and the robot's clearance to the scene is at least ``margin_m + vertex_extra_m``
(``torso_planner.world.clearance.SceneClearance``: l2, l3, chest and, when held, the payload box). An
edge (the straight segment between two states) is valid when both ends are, the TCP segment lies
exactly inside the workspace (``torso_planner.workspace.segments.SegmentChecker``) and every point of it
keeps ``margin_m`` from the obstacles, proved by conservative advancement
(``torso_planner.world.edge_check.CertifiedEdgeChecker``). ``torso_planner.plan.scene_plan`` plans with it.
"""
from __future__ import annotations

import math

import numpy as np

from torso_planner.workspace.workspace import Workspace
from torso_planner.errors import InvalidInputError
from torso_planner.validate import finite_scalar
from torso_planner.world import kernel
from torso_planner.world.clearance import DEFAULT_MARGIN_M, SceneClearance
from torso_planner.world.edge_check import CertifiedEdgeChecker

from torso_planner.plan.tcp_plan import WorkspaceValidity

DEFAULT_VERTEX_EXTRA_M = 0.005
"""Extra clearance asked of states (vertices) over edges [m]."""
DEFAULT_GRAZING_M = 1e-3
"""Grazing tolerance of the certified edges [m] (``SceneCheck``): an edge passing within it of the
margin is rejected, so accepted edges keep ``margin_m`` (certified) and rejected ones cost a few
clearance evaluations instead of 25 to 40."""
KNOWN_STATES = 100_000
"""End states remembered as valid by ``SceneCheck.valid_edge`` (the set is emptied when full)."""
KNOWN_EDGES = 100_000
"""Edge verdicts remembered by ``SceneCheck.valid_motion`` (emptied when full)."""
SAMPLE_SPACING = 0.005
"""Spacing (state-space units) of the *reported* sampled clearance along a path (not used to decide)."""


class SceneCheck:
    """State and edge validity for one load case (``ws``) and one grasp state (``clearance``).

    Args:
        ws: the workspace of the load case (torque limits, margins).
        clearance: robot model, obstacles, held or not (and the payload offset).
        margin_m: clearance kept along every edge [m] (>= 0).
        vertex_extra_m: extra clearance asked of states [m] (> 0).
        grazing_m: an edge whose certified clearance comes within this of ``margin_m`` is rejected
            as not certified (``torso_planner.world.edge_check``: it ends the slow convergence of the advancement on
            edges that enter an obstacle; it never accepts an edge) [m] (>= 0).
    """

    def __init__(self, ws: Workspace, clearance: SceneClearance, *, margin_m: float = DEFAULT_MARGIN_M,
                 vertex_extra_m: float = DEFAULT_VERTEX_EXTRA_M, grazing_m: float = DEFAULT_GRAZING_M):
        if not isinstance(ws, Workspace):
            raise InvalidInputError("ws", f"expected a Workspace, got {type(ws).__name__}")
        if not isinstance(clearance, SceneClearance):
            raise InvalidInputError("clearance", f"expected a SceneClearance, got {type(clearance).__name__}")
        self.ws = ws
        self.clearance = clearance
        self.margin_m = finite_scalar(margin_m, "margin_m", nonnegative=True)
        self.vertex_extra_m = finite_scalar(vertex_extra_m, "vertex_extra_m", positive=True)
        self.state_margin_m = self.margin_m + self.vertex_extra_m
        self.workspace_validity = WorkspaceValidity(ws, with_q1=True)
        self.segments = self.workspace_validity.segments
        self.edges = CertifiedEdgeChecker(clearance, self.margin_m, grazing_m=grazing_m)
        self._valid_xz = ws.valid_xz
        self._q1_within = ws.torso.q1_within
        self._args = clearance.kernel_args
        self._known: set = set()
        self._edge_verdicts: dict = {}

    # ------------------------------------------------------------------- fast paths (plain floats)
    def valid_state(self, q1: float, x: float, z: float) -> bool:
        if not (self._q1_within(q1) and self._valid_xz(x, z)):
            return False
        return kernel.clearance_tcp(q1, x, z, *self._args)[0] >= self.state_margin_m

    def valid_edge(self, a, b) -> bool:
        """Ends valid, the TCP segment exact in the workspace, the collision clearance certified
        (the same verdict for a -> b and b -> a).

        End states found valid are remembered (exact float tuples, at most ``KNOWN_STATES`` of them):
        a tree planner checks many edges out of the same vertex, and RRTConnect's start tree leaves
        the test of the new state to the motion validator (measured under the table: 80 % of its
        motion checks end there).
        """
        a = (float(a[0]), float(a[1]), float(a[2]))
        b = (float(b[0]), float(b[1]), float(b[2]))
        known = self._known
        for s in (a, b):
            if s not in known:
                if not self.valid_state(s[0], s[1], s[2]):
                    return False
                if len(known) >= KNOWN_STATES:
                    known.clear()
                known.add(s)
        return self.valid_motion(a, b)

    def valid_motion(self, a, b) -> bool:
        """The edge test without the end states: q1 range, certified collision clearance, exact
        workspace segment; asked in a canonical direction so that both directions agree.

        Verdicts are remembered per edge (exact float tuples, at most ``KNOWN_EDGES``): the re-check of
        a post-processed path asks again for edges the planner or the simplifier already had decided
        by this same test (measured: a fifth of a phase's time went to such repeats)."""
        a = (float(a[0]), float(a[1]), float(a[2]))
        b = (float(b[0]), float(b[1]), float(b[2]))
        if b < a:
            a, b = b, a
        key = a + b
        verdict = self._edge_verdicts.get(key)
        if verdict is None:
            # collision first: it rejects far more edges than the workspace segment (under the table 45 %
            # of the motion checks past the end states against < 1 %), so a rejection skips the segment test
            verdict = (self._q1_within(a[0]) and self._q1_within(b[0]) and self.edges.valid_ordered(a, b)
                       and self.segments.valid_xz_segment(a[1], a[2], b[1], b[2]))
            if len(self._edge_verdicts) >= KNOWN_EDGES:
                self._edge_verdicts.clear()
            self._edge_verdicts[key] = verdict
        return verdict

    def valid_path(self, pts: np.ndarray) -> bool:
        pts = np.asarray(pts, float)
        return pts.shape[0] >= 2 and all(self.valid_edge(pts[i], pts[i + 1]) for i in range(pts.shape[0] - 1))

    # ------------------------------------------------------------------- explanations
    def state_problem(self, s) -> str | None:
        """None when the state is valid, else '<constraint or obstacle>: <amount>'."""
        q1, x, z = (float(v) for v in s)
        problem = self.workspace_validity.state_problem((q1, x, z))      # q1 range, then the workspace
        if problem is not None:
            return problem
        c = self.clearance.contact((q1, x, z), tcp=True)
        if c.clearance_m < self.state_margin_m:
            if c.self_pair:                  # the payload against the robot's own solid: its own margin
                return (f"collision: {c.part} is {c.distance_m * 1e3:.1f} mm from the robot's {c.obstacle} "
                        f"(required {(self.state_margin_m + c.self_margin_m) * 1e3:.1f} mm: "
                        f"{self.state_margin_m * 1e3:.1f} mm + the {c.self_margin_m * 1e3:g} mm self margin)")
            return (f"collision: {c.part} is {c.clearance_m * 1e3:.1f} mm from obstacle {c.obstacle!r} "
                    f"(required {self.state_margin_m * 1e3:.1f} mm)")
        return None

    def nearest_valid_state(self, q1: float, xz, *, radius_m: float = 0.4, step_m: float = 0.005):
        """The valid state (q1, x, z) nearest in (x, z) to ``xz`` on a ``step_m`` grid within ``radius_m``
        (``xz`` itself when valid), or None. Used for goals that the held payload makes invalid."""
        x0, z0 = float(xz[0]), float(xz[1])
        if self.valid_state(q1, x0, z0):
            return np.array([q1, x0, z0])
        n = int(math.ceil(radius_m / step_m))
        g = np.arange(-n, n + 1) * step_m
        gx, gz = np.meshgrid(g, g, indexing="ij")
        d = np.hypot(gx, gz).ravel()
        order = np.argsort(d, kind="stable")
        pts = np.column_stack([gx.ravel()[order] + x0, gz.ravel()[order] + z0])[d[order] <= radius_m]
        ok = self.ws.valid(pts) & (np.hypot(pts[:, 0], pts[:, 1]) < self.ws.torso.l2_m + self.ws.torso.l3_m)
        if not self._q1_within(q1):
            return None
        for x, z in pts[ok]:
            if kernel.clearance_tcp(q1, x, z, *self._args)[0] >= self.state_margin_m:
                return np.array([q1, x, z])
        return None

    def collision_clearance(self, s) -> float:
        """Collision clearance of one state (q1, x, z) [m] (-inf out of the links' reach)."""
        return float(kernel.clearance_tcp(float(s[0]), float(s[1]), float(s[2]), *self._args)[0])

    def sampled_clearance(self, pts: np.ndarray) -> float:
        """Smallest collision clearance sampled along a path [m] (for reports only; edges are certified)."""
        pts = np.asarray(pts, float)
        dense = [pts[:1]]
        for a, b in zip(pts[:-1], pts[1:]):
            n = max(2, int(math.ceil(np.linalg.norm(b - a) / SAMPLE_SPACING)) + 1)
            dense.append(a + np.linspace(0.0, 1.0, n)[1:, None] * (b - a))
        return float(self.clearance.clearance(np.vstack(dense), tcp=True).min())

